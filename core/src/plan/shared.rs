//! Path lengths from a cell to every cell, shared by every robot of a
//! process: the robots of a team plan on one map towards the same goals and
//! from each other's cells, so that one robot's table of its own cell is
//! its peers' table of it. A robot's own cache (`robot::navigate::PlanCache`)
//! holds handles to these; a table is found once per map.
//!
//! Pure: a table is `super::distances` of the map and the cell, whoever
//! asks first, so sharing changes no decision.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::{Arc, Mutex, PoisonError};

use super::Lengths;
use crate::world::Map;

/// Bytes of path lengths kept at most, over all tables (128 MB): 1,200
/// tables of a warehouse of 55,760 places (16 bits a length,
/// [`Lengths`]), every cell of a 32x32 map 64 times over. Past it the
/// tables start over (robots keep the handles they hold).
const SHARED_BYTES: usize = 1 << 27;

/// A map as its blocked cells say ([`Map::blocked_bits`]), for the
/// tables' keys.
pub fn map_key(grid: &Map, blocked: &[u64]) -> u64 {
    // DefaultHasher::new has fixed keys: the same map, the same key
    let mut h = std::collections::hash_map::DefaultHasher::new();
    grid.cells().hash(&mut h);
    blocked.hash(&mut h);
    h.finish()
}

/// The tables by map and cell.
#[derive(Debug, Default)]
pub struct SharedDistances {
    tables: Mutex<Tables>,
}

#[derive(Debug, Default)]
struct Tables {
    by: HashMap<(u64, usize), Arc<Lengths>>,
    /// The connected parts of each map (`super::components`).
    parts: HashMap<u64, Arc<Vec<u32>>>,
    /// Bytes of the tables in `by` and `parts`.
    held: usize,
    /// How many times the tables started over.
    generation: u64,
}

impl Tables {
    /// Counts `bytes` more held, starting over first (a new generation)
    /// when they would pass [`SHARED_BYTES`].
    fn make_room(&mut self, bytes: usize) {
        if self.held + bytes > SHARED_BYTES {
            *self = Tables { generation: self.generation + 1, ..Tables::default() };
        }
        self.held += bytes;
    }
}

impl SharedDistances {
    /// Path lengths from the free cell `cell` to every cell of `grid`
    /// (whose key is `key`, [`map_key`]): `super::distances(grid, [cell])`.
    pub fn table(&self, grid: &Map, key: u64, cell: usize) -> Arc<Lengths> {
        // a robot that panicked while holding the lock left the tables as
        // they were: each is whole or absent
        if let Some(t) = self.tables.lock().unwrap_or_else(PoisonError::into_inner).by.get(&(key, cell)) {
            return t.clone();
        }
        // searched outside the lock: another robot may search the same
        // table meanwhile, and both get the same lengths
        let table = Arc::new(Lengths::new(super::distances(grid, &[cell])));
        let mut t = self.tables.lock().unwrap_or_else(PoisonError::into_inner);
        t.make_room(table.bytes());
        t.by.entry((key, cell)).or_insert(table).clone()
    }

    /// The connected part of every cell of `grid` (whose key is `key`):
    /// `super::components(grid)`, found once per map as the tables are.
    pub fn parts(&self, grid: &Map, key: u64) -> Arc<Vec<u32>> {
        if let Some(p) = self.tables.lock().unwrap_or_else(PoisonError::into_inner).parts.get(&key) {
            return p.clone();
        }
        let parts = Arc::new(super::components(grid));
        let mut t = self.tables.lock().unwrap_or_else(PoisonError::into_inner);
        t.make_room(4 * parts.len());
        t.parts.entry(key).or_insert(parts).clone()
    }

    /// How many times the tables started over: a robot holding handles of
    /// an earlier generation lets them go (the robot's `PlanCache`), so that the
    /// tables dropped here are not kept alive by the robots.
    pub fn generation(&self) -> u64 {
        self.tables.lock().unwrap_or_else(PoisonError::into_inner).generation
    }

    /// How many tables it holds.
    pub fn len(&self) -> usize {
        self.tables.lock().unwrap_or_else(PoisonError::into_inner).by.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_is_searched_once_per_map_and_is_the_search() {
        let mut grid = Map::from_rows(&["....", "....", "...."]).unwrap();
        let shared = SharedDistances::default();
        let key = map_key(&grid, &grid.blocked_bits());
        let a = shared.table(&grid, key, 5);
        let b = shared.table(&grid, key, 5);
        assert!(Arc::ptr_eq(&a, &b), "the second robot gets the first one's table");
        assert_eq!(*a, Lengths::new(crate::plan::distances(&grid, &[5])));
        grid.set_blocked(6, true);
        let other = map_key(&grid, &grid.blocked_bits());
        assert_ne!(key, other);
        let c = shared.table(&grid, other, 5);
        assert_eq!(*c, Lengths::new(crate::plan::distances(&grid, &[5])), "another map, another table");
        assert_ne!(*a, *c);
        assert_eq!(shared.len(), 2);
        let parts = shared.parts(&grid, other);
        assert!(Arc::ptr_eq(&parts, &shared.parts(&grid, other)));
        assert_eq!(*parts, crate::plan::components(&grid));
    }
}
