//! A peer's latest intentions by step, as a robot's driver keeps them
//! until it hands each to its Robot: a few of them, in a vector sorted by
//! step. (A `BTreeMap` of three entries is a node of eleven: a team of
//! 1000 robots in one process keeps 10^6 of these, 192 MB as maps.)

use std::sync::Arc;

use iibt_proto::messages as wire;

/// An intention of a step, `None` once handed over (or too late).
type Slot = Option<Arc<wire::Intention>>;

/// Intentions by step, ascending, each step once.
#[derive(Debug, Default)]
pub(crate) struct Kept(Vec<(u64, Slot)>);

impl Kept {
    /// Whether it holds step `tick`'s.
    pub(crate) fn contains(&self, tick: u64) -> bool {
        self.0.binary_search_by_key(&tick, |e| e.0).is_ok()
    }

    /// Keeps `w` for step `tick` (replacing one of that step), then drops
    /// the oldest until at most `most` are left.
    pub(crate) fn insert(&mut self, tick: u64, w: Slot, most: usize) {
        match self.0.binary_search_by_key(&tick, |e| e.0) {
            Ok(k) => self.0[k].1 = w,
            Err(k) => self.0.insert(k, (tick, w)),
        }
        let over = self.0.len().saturating_sub(most);
        self.0.drain(..over);
    }

    /// The latest step it holds one of.
    pub(crate) fn last_step(&self) -> Option<u64> {
        self.0.last().map(|e| e.0)
    }

    /// Each step with its slot, ascending.
    pub(crate) fn iter_mut(&mut self) -> impl Iterator<Item = (u64, &mut Slot)> {
        self.0.iter_mut().map(|(t, s)| (*t, s))
    }

    /// Whether it holds none.
    #[cfg(test)]
    pub(crate) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_latest_steps_stay_in_order() {
        let mut k = Kept::default();
        for t in [5, 2, 7, 3] {
            k.insert(t, None, 3);
        }
        assert_eq!(k.iter_mut().map(|(t, _)| t).collect::<Vec<_>>(), [3, 5, 7]);
        assert!(k.contains(5) && !k.contains(2));
        assert_eq!(k.last_step(), Some(7));
        k.insert(5, None, 3);
        assert_eq!(k.iter_mut().count(), 3, "a step once");
        k.insert(1, None, 3);
        assert_eq!(k.iter_mut().map(|(t, _)| t).collect::<Vec<_>>(), [3, 5, 7], "the oldest goes first");
    }
}
