//! A belief over the states of one factor, stored sparse when few states
//! carry mass (a robot that knows roughly where it is on a 1024-cell grid)
//! and dense otherwise, so that a rollout costs what the belief holds.

use std::hash::Hasher;

/// A belief is kept sparse while at most one state in this many is non-zero.
const SPARSE_RATIO: usize = 4;

/// Probability mass over the `n` states of one factor.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Belief {
    /// Every state's probability.
    Dense(Vec<f64>),
    /// Only the non-zero states, `idx` sorted ascending.
    Sparse { n: usize, idx: Vec<u32>, val: Vec<f64> },
}

impl Belief {
    /// From a full vector, sparse when most entries are zero.
    pub(crate) fn from_dense(p: &[f64]) -> Belief {
        let nnz = p.iter().filter(|&&x| x != 0.0).count();
        if nnz * SPARSE_RATIO <= p.len() {
            let idx: Vec<u32> = (0..p.len()).filter(|&i| p[i] != 0.0).map(|i| i as u32).collect();
            let val = idx.iter().map(|&i| p[i as usize]).collect();
            Belief::Sparse { n: p.len(), idx, val }
        } else {
            Belief::Dense(p.to_vec())
        }
    }

    /// From the entries `(state, probability)` of a vector over `n`
    /// states, ascending by state: what [`Belief::from_dense`] makes of
    /// that vector (zeros left out, sparse or dense by the same rule).
    pub(crate) fn from_entries(n: usize, entries: impl IntoIterator<Item = (usize, f64)>) -> Belief {
        let (mut idx, mut val) = (Vec::new(), Vec::new());
        for (i, x) in entries.into_iter().filter(|&(_, x)| x != 0.0) {
            idx.push(i as u32);
            val.push(x);
        }
        if idx.len() * SPARSE_RATIO <= n {
            Belief::Sparse { n, idx, val }
        } else {
            let mut p = vec![0.0; n];
            idx.iter().zip(&val).for_each(|(&i, &x)| p[i as usize] = x);
            Belief::Dense(p)
        }
    }

    /// Number of states (those without mass too).
    pub(crate) fn len(&self) -> usize {
        match self {
            Belief::Dense(p) => p.len(),
            Belief::Sparse { n, .. } => *n,
        }
    }

    /// Number of entries a walk over the belief visits.
    pub(crate) fn nnz(&self) -> usize {
        match self {
            Belief::Dense(p) => p.len(),
            Belief::Sparse { idx, .. } => idx.len(),
        }
    }

    /// Probability of state `i`.
    #[inline]
    pub(crate) fn get(&self, i: usize) -> f64 {
        match self {
            Belief::Dense(p) => p[i],
            Belief::Sparse { idx, val, .. } => match idx.binary_search(&(i as u32)) {
                Ok(k) => val[k],
                Err(_) => 0.0,
            },
        }
    }

    /// Total mass (1 for a normalised belief).
    pub(crate) fn total(&self) -> f64 {
        match self {
            Belief::Dense(p) => p.iter().sum(),
            Belief::Sparse { val, .. } => val.iter().sum(),
        }
    }

    /// Calls `f(state, probability)` for every state with non-zero mass.
    #[inline]
    pub(crate) fn for_each(&self, mut f: impl FnMut(usize, f64)) {
        match self {
            Belief::Dense(p) => {
                for (i, &x) in p.iter().enumerate() {
                    if x != 0.0 {
                        f(i, x);
                    }
                }
            }
            Belief::Sparse { idx, val, .. } => {
                for (&i, &x) in idx.iter().zip(val) {
                    f(i as usize, x);
                }
            }
        }
    }

    /// A hash of the belief's exact bits (`bit_equal` beliefs share it).
    pub(crate) fn fingerprint(&self) -> u64 {
        let mut h = rustc_hash::FxHasher::default();
        match self {
            Belief::Dense(p) => {
                h.write_u8(0);
                p.iter().for_each(|x| h.write_u64(x.to_bits()));
            }
            Belief::Sparse { idx, val, .. } => {
                h.write_u8(1);
                idx.iter().for_each(|&i| h.write_u32(i));
                val.iter().for_each(|x| h.write_u64(x.to_bits()));
            }
        }
        h.finish()
    }

    /// Whether two beliefs are the same, bit for bit (so that every cost
    /// computed from one is the cost of the other).
    pub(crate) fn bit_equal(&self, other: &Belief) -> bool {
        let same =
            |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        match (self, other) {
            (Belief::Dense(a), Belief::Dense(b)) => same(a, b),
            (Belief::Sparse { n, idx, val }, Belief::Sparse { n: m, idx: jdx, val: wal }) => {
                n == m && idx == jdx && same(val, wal)
            }
            _ => false,
        }
    }

    /// The full vector.
    pub(crate) fn to_dense(&self) -> Vec<f64> {
        match self {
            Belief::Dense(p) => p.clone(),
            Belief::Sparse { n, idx, val } => {
                let mut p = vec![0.0; *n];
                for (&i, &x) in idx.iter().zip(val) {
                    p[i as usize] = x;
                }
                p
            }
        }
    }
}

/// Reusable accumulator for building beliefs without clearing `n` entries
/// each time: only the touched entries are reset.
#[derive(Debug, Default)]
pub(crate) struct Accumulator {
    acc: Vec<f64>,
    mark: Vec<bool>,
    touched: Vec<u32>,
}

impl Accumulator {
    /// The states it has room for.
    pub(crate) fn len(&self) -> usize {
        self.acc.len()
    }

    /// Makes room for beliefs over `n` states.
    pub(crate) fn reserve(&mut self, n: usize) {
        if self.acc.len() < n {
            self.acc.resize(n, 0.0);
            self.mark.resize(n, false);
        }
    }

    /// Adds `x` to entry `i`.
    #[inline]
    pub(crate) fn add(&mut self, i: usize, x: f64) {
        if !self.mark[i] {
            self.mark[i] = true;
            self.touched.push(i as u32);
        }
        self.acc[i] += x;
    }

    /// Calls `f(i, x)` for every touched entry and resets the accumulator.
    pub(crate) fn drain(&mut self, mut f: impl FnMut(usize, f64)) {
        for &i in &self.touched {
            let i = i as usize;
            f(i, self.acc[i]);
            self.acc[i] = 0.0;
            self.mark[i] = false;
        }
        self.touched.clear();
    }

    /// Takes the accumulated vector over `n` states out as a belief and
    /// resets the accumulator.
    pub(crate) fn take(&mut self, n: usize) -> Belief {
        let out = if self.touched.len() * SPARSE_RATIO <= n {
            self.touched.sort_unstable();
            let val = self.touched.iter().map(|&i| self.acc[i as usize]).collect();
            Belief::Sparse { n, idx: self.touched.clone(), val }
        } else {
            Belief::Dense(self.acc[..n].to_vec())
        };
        for &i in &self.touched {
            self.acc[i as usize] = 0.0;
            self.mark[i as usize] = false;
        }
        self.touched.clear();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_and_dense_agree() {
        let mut p = vec![0.0; 16];
        p[3] = 0.25;
        p[9] = 0.75;
        let b = Belief::from_dense(&p);
        assert!(matches!(b, Belief::Sparse { .. }));
        assert_eq!(b.get(9), 0.75);
        assert_eq!(b.get(4), 0.0);
        assert_eq!(b.to_dense(), p);
        assert_eq!(b.total(), 1.0);
        let d = Belief::from_dense(&[0.5, 0.5]);
        assert!(matches!(d, Belief::Dense(_)));
        assert_eq!(d.nnz(), 2);
    }

    #[test]
    fn accumulator_resets_what_it_touched() {
        let mut acc = Accumulator::default();
        acc.reserve(8);
        acc.add(5, 0.5);
        acc.add(1, 0.25);
        acc.add(5, 0.25);
        let b = acc.take(8);
        assert_eq!(b.to_dense(), vec![0.0, 0.25, 0.0, 0.0, 0.0, 0.75, 0.0, 0.0]);
        acc.add(2, 1.0);
        assert_eq!(acc.take(8).to_dense(), vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }
}
