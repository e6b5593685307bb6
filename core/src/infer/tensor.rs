//! A dense tensor as the model file writes it: a shape and row-major data.

use serde::{Deserialize, Serialize};

/// A dense, row-major tensor, `{"shape": [d0, d1, ...], "data": [...]}` in
/// the model file. For A the first axis is the outcome and the others the
/// states of the modality's factors; for B it is `[next, current]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tensor {
    /// Size of each axis.
    pub shape: Vec<usize>,
    /// The entries, last axis fastest.
    pub data: Vec<f64>,
}

impl Tensor {
    /// A tensor of the given shape filled with `value`.
    pub fn filled(shape: Vec<usize>, value: f64) -> Self {
        let n = shape.iter().product();
        Tensor { shape, data: vec![value; n] }
    }

    /// The identity matrix of size `n` (a B that keeps every state).
    pub fn identity(n: usize) -> Self {
        let mut t = Tensor::filled(vec![n, n], 0.0);
        for i in 0..n {
            t.data[i * n + i] = 1.0;
        }
        t
    }

    /// Number of columns when the first axis is the row: the product of the
    /// other axes.
    pub fn columns(&self) -> usize {
        self.shape.iter().skip(1).product()
    }

    /// Entry at row `row` and (flattened) column `col`.
    #[inline]
    pub fn at(&self, row: usize, col: usize) -> f64 {
        self.data[row * self.columns() + col]
    }

    /// Sets the entry at row `row` and (flattened) column `col`.
    #[inline]
    pub fn set(&mut self, row: usize, col: usize, value: f64) {
        let cols = self.columns();
        self.data[row * cols + col] = value;
    }
}
