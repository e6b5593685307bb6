//! A of one modality, compiled as a background column plus the columns that
//! differ from it. Position sensors on a grid are near-diagonal (every column
//! is the background plus one or a few entries) and a team result modality is
//! "null" everywhere but at a few joint goal cells, so predicting outcomes
//! costs the entries that matter, never the dense `outcomes x states` product.
//!
//! Index conventions: `A[o, s_1, ..., s_k]` with `o` the outcome and `s_j` the
//! state of the modality's j-th factor; a joint column `c` is the row-major
//! flattening of `(s_1, ..., s_k)`.

use super::belief::{Accumulator, Belief};
use super::columns::Columns;
use super::maths::ln_clip;
#[cfg(test)]
use super::tensor::Tensor;

const NOT_EXCEPTIONAL: u32 = u32::MAX;

/// Up to this many joint columns, a column's exceptional id is found in a
/// table of one entry per column (16 MB at most); above, by binary search.
const DIRECT_LOOKUP_MAX: usize = 1 << 22;

/// Scratch memory for predicted outcomes `q(o)`, reused across steps.
#[derive(Debug, Default)]
pub(crate) struct Prediction {
    sparse: Accumulator,
    dense: Vec<f64>,
}

impl Prediction {
    /// The outcomes it has room for.
    pub(crate) fn len(&self) -> usize {
        self.sparse.len().max(self.dense.len())
    }
}

/// `A[o, c] = base[o] + delta(o, c)`, `delta` non-zero only on exceptional
/// columns, each one of a few patterns of deltas.
#[derive(Clone, Debug)]
pub(crate) struct Likelihood {
    outcomes: usize,
    dims: Vec<usize>,
    strides: Vec<usize>,
    base: Vec<f64>,
    base_is_zero: bool,
    base_entropy: f64,
    /// Joint column index of each exceptional column, ascending (64 bits:
    /// a modality over two robots on a map of 70,000 places has 4.9e9).
    exc_col: Vec<u64>,
    /// The pattern of each exceptional column.
    exc_pat: Vec<u32>,
    /// Compressed deltas: pattern `p` owns `pat_ptr[p]..pat_ptr[p+1]`.
    pat_ptr: Vec<u32>,
    pat_row: Vec<u32>,
    pat_delta: Vec<f64>,
    /// `H(A[:, c]) - H(base)` per pattern.
    pat_dentropy: Vec<f64>,
    /// Exceptional column id of each joint column (or `NOT_EXCEPTIONAL`);
    /// empty above `DIRECT_LOOKUP_MAX` columns.
    exc_of_col: Vec<u32>,
}

impl Likelihood {
    /// Compiles a validated tensor `[outcomes, dims...]`.
    #[cfg(test)]
    pub(crate) fn from_tensor(t: &Tensor) -> Likelihood {
        Likelihood::from_columns(&Columns::from_tensor(t))
    }

    /// Compiles a validated table given by columns: its background is the
    /// base, its listed columns the exceptional ones (those whose pattern
    /// differs from the background at all).
    pub(crate) fn from_columns(t: &Columns) -> Likelihood {
        let outcomes = t.rows();
        let dims: Vec<usize> = t.shape[1..].to_vec();
        let columns = t.columns();
        let mut strides = vec![1; dims.len()];
        for k in (0..dims.len().saturating_sub(1)).rev() {
            strides[k] = strides[k + 1] * dims[k + 1];
        }
        let base = t.base.clone();
        let base_is_zero = t.base_is_zero();
        let base_entropy = t.entropy_of(None, base_is_zero);
        let mut l = Likelihood {
            outcomes,
            base_is_zero,
            base,
            base_entropy,
            exc_col: Vec::new(),
            exc_pat: Vec::new(),
            pat_ptr: vec![0],
            pat_row: Vec::new(),
            pat_delta: Vec::new(),
            pat_dentropy: Vec::new(),
            exc_of_col: if columns <= DIRECT_LOOKUP_MAX { vec![NOT_EXCEPTIONAL; columns] } else { Vec::new() },
            dims,
            strides,
        };
        // the compiled pattern of each given one (None: no delta at all)
        let mut compiled: Vec<Option<u32>> = Vec::with_capacity(t.patterns.len());
        for (p, entries) in t.patterns.iter().enumerate() {
            let differs: Vec<(usize, f64)> = entries.iter().copied().filter(|&(o, x)| x != l.base[o]).collect();
            if differs.is_empty() {
                compiled.push(None);
                continue;
            }
            compiled.push(Some(l.pat_dentropy.len() as u32));
            for (o, x) in differs {
                l.pat_row.push(o as u32);
                l.pat_delta.push(x - l.base[o]);
            }
            l.pat_ptr.push(l.pat_row.len() as u32);
            l.pat_dentropy.push(t.entropy_of(Some(p), base_is_zero) - base_entropy);
        }
        for &(c, p) in &t.listed {
            let Some(Some(cp)) = compiled.get(p as usize).copied() else { continue };
            if let Some(e) = l.exc_of_col.get_mut(c as usize) {
                *e = l.exc_col.len() as u32;
            }
            l.exc_col.push(c);
            l.exc_pat.push(cp);
        }
        l
    }

    /// The exceptional column id of joint column `c`, if it is one: a
    /// table lookup up to [`DIRECT_LOOKUP_MAX`] columns, a binary search in
    /// the (ascending) exceptional columns above (a result modality over
    /// two robots on a warehouse has 1.5e9 columns).
    #[inline]
    fn exceptional_of(&self, c: usize) -> Option<usize> {
        if self.exc_of_col.is_empty() {
            return self.exc_col.binary_search(&(c as u64)).ok();
        }
        let e = self.exc_of_col[c];
        (e != NOT_EXCEPTIONAL).then_some(e as usize)
    }

    /// The state of factor `k` (of the modality's) in exceptional column `e`.
    #[inline]
    fn coord(&self, e: usize, k: usize) -> usize {
        (self.exc_col[e] as usize / self.strides[k]) % self.dims[k]
    }

    /// The deltas of pattern `p`: (row, delta) pairs.
    #[inline]
    fn deltas(&self, p: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (lo, hi) = (self.pat_ptr[p] as usize, self.pat_ptr[p + 1] as usize);
        self.pat_row[lo..hi].iter().zip(&self.pat_delta[lo..hi]).map(|(&o, &d)| (o as usize, d))
    }

    /// Number of outcomes.
    pub(crate) fn outcomes(&self) -> usize {
        self.outcomes
    }

    /// Calls `f(e, w)` for every exceptional column `e` with joint belief
    /// weight `w = prod_j b_j(s_j) > 0`, walking whichever is smaller: the
    /// product of the beliefs' supports or the list of exceptional columns.
    fn for_each_exceptional(&self, beliefs: &[&Belief], mut f: impl FnMut(usize, f64)) {
        let n_exc = self.exc_col.len();
        if n_exc == 0 {
            return;
        }
        let support: usize = beliefs.iter().map(|b| b.nnz()).product();
        if beliefs.len() == 1 {
            if support <= n_exc {
                beliefs[0].for_each(|s, w| {
                    if let Some(e) = self.exceptional_of(s) {
                        f(e, w);
                    }
                });
            } else {
                for (e, &c) in self.exc_col.iter().enumerate() {
                    let w = beliefs[0].get(c as usize);
                    if w != 0.0 {
                        f(e, w);
                    }
                }
            }
        } else if support <= n_exc {
            self.walk_support(beliefs, 0, 0, 1.0, &mut f);
        } else {
            for e in 0..n_exc {
                let mut w = 1.0;
                for (k, b) in beliefs.iter().enumerate() {
                    w *= b.get(self.coord(e, k));
                    if w == 0.0 {
                        break;
                    }
                }
                if w != 0.0 {
                    f(e, w);
                }
            }
        }
    }

    fn walk_support(&self, beliefs: &[&Belief], k: usize, col: usize, w: f64, f: &mut impl FnMut(usize, f64)) {
        if k == beliefs.len() {
            if let Some(e) = self.exceptional_of(col) {
                f(e, w);
            }
            return;
        }
        beliefs[k].for_each(|s, x| self.walk_support(beliefs, k + 1, col + s * self.strides[k], w * x, f));
    }

    /// Risk and ambiguity of one predicted step, Algorithm 2 lines 4-6:
    /// `q(o) = sum_s A(o, s) b'(s)` with `b'` the outer product of the
    /// factor beliefs, `risk = KL(q || softmax(C)) = sum_o q(o) (ln q(o) - ln_p(o))`
    /// and `ambiguity = sum_s b'(s) H(A(:, s))` (Shannon entropy: the SPM/pymdp
    /// sign of the paper's `- sum b'(s) H(A(:,s))`). Returns
    /// `risk + ambiguity`, or `risk` alone when `with_ambiguity` is false.
    pub(crate) fn step_cost(
        &self,
        beliefs: &[&Belief],
        ln_p: &[f64],
        with_ambiguity: bool,
        scratch: &mut Prediction,
    ) -> f64 {
        let mass: f64 = beliefs.iter().map(|b| b.total()).product();
        let mut ambiguity = self.base_entropy * mass;
        let mut risk = 0.0;
        if self.base_is_zero {
            // q is zero but where an exceptional column adds to it.
            let acc = &mut scratch.sparse;
            acc.reserve(self.outcomes);
            self.for_each_exceptional(beliefs, |e, w| {
                let p = self.exc_pat[e] as usize;
                ambiguity += w * self.pat_dentropy[p];
                for (o, d) in self.deltas(p) {
                    acc.add(o, w * d);
                }
            });
            acc.drain(|o, x| {
                if x != 0.0 {
                    risk += x * (ln_clip(x) - ln_p[o]);
                }
            });
        } else {
            let q = &mut scratch.dense;
            q.clear();
            q.extend(self.base.iter().map(|&x| x * mass));
            self.for_each_exceptional(beliefs, |e, w| {
                let p = self.exc_pat[e] as usize;
                ambiguity += w * self.pat_dentropy[p];
                for (o, d) in self.deltas(p) {
                    q[o] += w * d;
                }
            });
            risk = q.iter().zip(ln_p).map(|(&x, &lp)| if x == 0.0 { 0.0 } else { x * (ln_clip(x) - lp) }).sum();
        }
        if with_ambiguity {
            risk + ambiguity
        } else {
            risk
        }
    }

    /// `A(o, c)` for exceptional column `e`.
    fn exceptional_entry(&self, e: usize, o: usize) -> f64 {
        let p = self.exc_pat[e] as usize;
        let (lo, hi) = (self.pat_ptr[p] as usize, self.pat_ptr[p + 1] as usize);
        match self.pat_row[lo..hi].binary_search(&(o as u32)) {
            Ok(k) => self.base[o] + self.pat_delta[lo + k],
            Err(_) => self.base[o],
        }
    }

    /// `A(o, c)` of one joint column `c`: the value [`Likelihood::row`]
    /// holds there, without the row (exact Bayes over a sparse prior).
    #[inline]
    pub(crate) fn entry(&self, o: usize, c: usize) -> f64 {
        match self.exceptional_of(c) {
            Some(e) => self.exceptional_entry(e, o),
            None => self.base[o],
        }
    }

    /// `A(o, s)` over the states of a one-factor modality's factor: the
    /// likelihood of outcome `o` (exact Bayes, `infer_states`).
    pub(crate) fn row(&self, o: usize) -> Vec<f64> {
        let mut out = vec![self.base[o]; self.dims.iter().product()];
        for (e, &c) in self.exc_col.iter().enumerate() {
            out[c as usize] = self.exceptional_entry(e, o);
        }
        out
    }

    /// `E_b[ln A(o, s)] = sum_s b(s) ln A(o, s)`: the accuracy of observation
    /// `o` under the outer product of the beliefs (the sum inside F,
    /// Algorithm 2 line 8).
    pub(crate) fn expected_ln_row(&self, o: usize, beliefs: &[&Belief]) -> f64 {
        let mass: f64 = beliefs.iter().map(|b| b.total()).product();
        let ln_base = ln_clip(self.base[o]);
        let mut sum = ln_base * mass;
        self.for_each_exceptional(beliefs, |e, w| {
            sum += w * (ln_clip(self.exceptional_entry(e, o)) - ln_base);
        });
        sum
    }

    /// `E_{q without factor j}[ln A(o, s)]` as a vector over the states of
    /// the modality's j-th factor: the message a modality sends to one factor
    /// in mean-field state inference (pymdp's `spm_dot(ln A[o], qs, [j])`).
    pub(crate) fn ln_row_message(&self, o: usize, beliefs: &[&Belief], j: usize) -> Vec<f64> {
        let others: f64 = beliefs.iter().enumerate().filter(|&(k, _)| k != j).map(|(_, b)| b.total()).product();
        let ln_base = ln_clip(self.base[o]);
        let mut out = vec![ln_base * others; self.dims[j]];
        for e in 0..self.exc_col.len() {
            let mut w = 1.0;
            for (i, b) in beliefs.iter().enumerate() {
                if i != j {
                    w *= b.get(self.coord(e, i));
                }
            }
            if w != 0.0 {
                out[self.coord(e, j)] += w * (ln_clip(self.exceptional_entry(e, o)) - ln_base);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::infer::maths::{entropy, log_softmax};

    fn dense_cost(t: &Tensor, b: &[Vec<f64>], c: &[f64]) -> f64 {
        let outcomes = t.shape[0];
        let cols = t.columns();
        let mut joint = vec![1.0; 1];
        for f in b {
            joint = joint.iter().flat_map(|&x| f.iter().map(move |&y| x * y)).collect();
        }
        let lp = log_softmax(c);
        let mut q = vec![0.0; outcomes];
        let mut amb = 0.0;
        for (s, &w) in joint.iter().enumerate().take(cols) {
            let col: Vec<f64> = (0..outcomes).map(|o| t.at(o, s)).collect();
            amb += w * entropy(&col);
            for (qo, &x) in q.iter_mut().zip(&col) {
                *qo += x * w;
            }
        }
        amb + q.iter().zip(&lp).map(|(&x, &l)| if x == 0.0 { 0.0 } else { x * (ln_clip(x) - l) }).sum::<f64>()
    }

    #[test]
    fn structured_cost_equals_dense_cost() {
        // A 3 x 2 x 3 result-like modality: mostly "null", a few exceptions.
        let mut t = Tensor::filled(vec![3, 2, 3], 0.0);
        for c in 0..6 {
            t.set(2, c, 1.0);
        }
        t.set(0, 1, 0.8);
        t.set(2, 1, 0.2);
        t.set(1, 5, 1.0);
        t.set(2, 5, 0.0);
        let l = Likelihood::from_tensor(&t);
        assert_eq!(l.exc_col, vec![1, 5]);
        let b = vec![vec![0.3, 0.7], vec![0.2, 0.5, 0.3]];
        let c = vec![1.0, -1.0, 0.0];
        let beliefs: Vec<Belief> = b.iter().map(|p| Belief::from_dense(p)).collect();
        let refs: Vec<&Belief> = beliefs.iter().collect();
        let got = l.step_cost(&refs, &log_softmax(&c), true, &mut Prediction::default());
        assert!((got - dense_cost(&t, &b, &c)).abs() < 1e-12, "{got}");
    }

    #[test]
    fn near_diagonal_columns_are_all_exceptional() {
        let mut t = Tensor::filled(vec![4, 4], 0.1);
        for i in 0..4 {
            t.set(i, i, 0.7);
        }
        let l = Likelihood::from_tensor(&t);
        assert_eq!(l.base, vec![0.1; 4]);
        assert_eq!(l.exc_col.len(), 4);
        assert_eq!(l.pat_row.len(), 4);
        let b = Belief::from_dense(&[0.0, 1.0, 0.0, 0.0]);
        assert!((l.expected_ln_row(1, &[&b]) - 0.7f64.ln()).abs() < 1e-12);
        let m = l.ln_row_message(0, &[&b], 0);
        assert!((m[0] - 0.7f64.ln()).abs() < 1e-12 && (m[2] - 0.1f64.ln()).abs() < 1e-12);
    }
}
