//! A table of path lengths from one cell to every cell of a map, stored in
//! 16 bits a cell when its lengths fit (on any map of fewer than 65,535
//! places, a warehouse's 55,760 among them), else in 32: the shared tables
//! of a thousand robots on a warehouse are most of their memory.

/// Path lengths by cell, `u32::MAX` where no path leads (as
/// `plan::distances` gives them).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Lengths {
    /// Every length below `u16::MAX`; `u16::MAX` is no path.
    Short(Vec<u16>),
    /// As searched.
    Long(Vec<u32>),
}

impl Lengths {
    /// `d` (`u32::MAX`: no path), in 16 bits when every length fits.
    pub fn new(d: Vec<u32>) -> Lengths {
        if d.iter().all(|&x| x == u32::MAX || x < u32::from(u16::MAX)) {
            Lengths::Short(d.into_iter().map(|x| u16::try_from(x).unwrap_or(u16::MAX)).collect())
        } else {
            Lengths::Long(d)
        }
    }

    /// The length to cell `p`; `u32::MAX` when no path leads there or `p`
    /// is off the table.
    pub fn at(&self, p: usize) -> u32 {
        match self {
            Lengths::Short(d) => d.get(p).map_or(u32::MAX, |&x| if x == u16::MAX { u32::MAX } else { u32::from(x) }),
            Lengths::Long(d) => d.get(p).copied().unwrap_or(u32::MAX),
        }
    }

    /// Lowers each of `near` (by cell) to this table's length there: the
    /// length to the nearest of several cells, one table at a time.
    pub fn min_into(&self, near: &mut [u32]) {
        match self {
            Lengths::Short(d) => {
                for (n, &x) in near.iter_mut().zip(d) {
                    if x != u16::MAX {
                        *n = (*n).min(u32::from(x));
                    }
                }
            }
            Lengths::Long(d) => near.iter_mut().zip(d).for_each(|(n, &x)| *n = (*n).min(x)),
        }
    }

    /// Its cells.
    pub fn len(&self) -> usize {
        match self {
            Lengths::Short(d) => d.len(),
            Lengths::Long(d) => d.len(),
        }
    }

    /// Whether it has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bytes its lengths take.
    pub fn bytes(&self) -> usize {
        match self {
            Lengths::Short(d) => 2 * d.len(),
            Lengths::Long(d) => 4 * d.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_lengths_read_as_they_were_searched() {
        let d = vec![0, 3, u32::MAX, 65_534];
        let l = Lengths::new(d.clone());
        assert!(matches!(l, Lengths::Short(_)));
        assert_eq!((0..4).map(|p| l.at(p)).collect::<Vec<_>>(), d);
        let mut near = vec![1, 1, 1, u32::MAX];
        l.min_into(&mut near);
        assert_eq!(near, vec![0, 1, 1, 65_534]);
        assert_eq!((l.at(4), l.len(), l.bytes()), (u32::MAX, 4, 8));
        // a length of u16::MAX itself would read as no path: 32 bits
        let long = vec![0, 65_535, u32::MAX];
        let l = Lengths::new(long.clone());
        assert!(matches!(l, Lengths::Long(_)));
        assert_eq!((0..3).map(|p| l.at(p)).collect::<Vec<_>>(), long);
        assert_eq!((l.at(1), l.bytes()), (65_535, 12));
    }
}
