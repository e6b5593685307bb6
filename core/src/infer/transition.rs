//! B of one action, compiled to compressed columns: a move on a grid is one
//! entry per column, so `b' = B_a b` costs what b holds, not `n x n`.

use super::belief::{Accumulator, Belief};
use super::columns::Columns;
use super::tensor::Tensor;

/// `B_a[next, current]` stored column by column, zeros dropped.
#[derive(Clone, Debug)]
pub(crate) struct Transition {
    n: usize,
    col_ptr: Vec<u32>,
    row: Vec<u32>,
    val: Vec<f64>,
}

impl Transition {
    /// Compiles a validated `[n, n]` tensor.
    pub(crate) fn from_tensor(t: &Tensor) -> Transition {
        let n = t.shape[0];
        let mut col_ptr = Vec::with_capacity(n + 1);
        let (mut row, mut val) = (Vec::new(), Vec::new());
        col_ptr.push(0);
        for j in 0..n {
            for i in 0..n {
                let x = t.data[i * n + j];
                if x != 0.0 {
                    row.push(i as u32);
                    val.push(x);
                }
            }
            col_ptr.push(row.len() as u32);
        }
        Transition { n, col_ptr, row, val }
    }

    /// Compiles a validated `[n, n]` table given by columns.
    pub(crate) fn from_columns(t: &Columns) -> Transition {
        let n = t.rows();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let (mut row, mut val) = (Vec::new(), Vec::new());
        col_ptr.push(0);
        let base_is_zero = t.base_is_zero();
        for j in 0..n {
            t.walk_pattern(t.pattern_of(j), base_is_zero, |i, x| {
                row.push(i as u32);
                val.push(x);
            });
            col_ptr.push(row.len() as u32);
        }
        Transition { n, col_ptr, row, val }
    }

    /// `b' = B_a b`: one step of the rollout in Algorithm 2 (line 3,
    /// "next-belief"), `b'(s') = sum_s B_a(s', s) b(s)`.
    pub(crate) fn apply(&self, b: &Belief, acc: &mut Accumulator) -> Belief {
        acc.reserve(self.n);
        b.for_each(|j, bj| {
            let (lo, hi) = (self.col_ptr[j] as usize, self.col_ptr[j + 1] as usize);
            for k in lo..hi {
                acc.add(self.row[k] as usize, self.val[k] * bj);
            }
        });
        acc.take(self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_matches_dense_product() {
        // B = [[0.9, 0.2], [0.1, 0.8]] as [next, current]
        let t = Tensor { shape: vec![2, 2], data: vec![0.9, 0.2, 0.1, 0.8] };
        let b = Belief::from_dense(&[0.5, 0.5]);
        let mut acc = Accumulator::default();
        let out = Transition::from_tensor(&t).apply(&b, &mut acc).to_dense();
        assert!((out[0] - 0.55).abs() < 1e-12 && (out[1] - 0.45).abs() < 1e-12);
        let by_columns = Transition::from_columns(&Columns::from_tensor(&t)).apply(&b, &mut acc).to_dense();
        assert_eq!(by_columns, out);
    }
}
