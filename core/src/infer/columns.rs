//! A probability table given column by column: a background column and the
//! columns that differ from it. A or B of a map's places is this shape (a
//! position sensor's column is one cell and its neighbours, a move's one
//! cell, a result modality "null" but where a robot stands on a goal), so a
//! model of a warehouse is built and held in what it says, never in the
//! dense `outcomes x states` array (38,756 places: 12 GB per B).

use std::sync::Arc;

use super::error::Error;
use super::maths::{entropy, SUM_TOLERANCE};
use super::tensor::Tensor;

/// `T[row, col] = base[row]`, but in the listed columns, where the rows
/// their pattern gives take its values. Columns that differ alike share a
/// pattern: a result modality over two robots' places has two (success and
/// failure) for the millions of place pairs where one stands on a goal.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    /// `[rows, dims...]`, as [`Tensor::shape`]; a column is the row-major
    /// flattening of the other axes.
    pub shape: Vec<usize>,
    /// The background column, one value per row.
    pub base: Vec<f64>,
    /// The ways a column differs from `base`: the rows where it differs
    /// and its values there, in ascending order of row.
    pub patterns: Vec<Vec<(usize, f64)>>,
    /// The columns that differ, in ascending order of column, each with the
    /// index of its pattern.
    pub listed: Vec<(u64, u32)>,
}

/// A or B as a model is given: dense (a model file, a small model) or by
/// columns (a map's model), shared: a model whose modalities are given the
/// same columns compiles them once.
#[derive(Clone, Debug, PartialEq)]
pub enum Table {
    /// Every entry.
    Dense(Tensor),
    /// A background column and the columns that differ.
    Columns(Arc<Columns>),
}

impl From<Tensor> for Table {
    fn from(t: Tensor) -> Table {
        Table::Dense(t)
    }
}

impl From<Columns> for Table {
    fn from(c: Columns) -> Table {
        Table::Columns(Arc::new(c))
    }
}

impl Table {
    /// The size of each axis.
    pub fn shape(&self) -> &[usize] {
        match self {
            Table::Dense(t) => &t.shape,
            Table::Columns(c) => &c.shape,
        }
    }

    /// Number of columns: the product of the axes after the first.
    pub fn columns(&self) -> usize {
        self.shape().iter().skip(1).product()
    }

    /// The entry at row `row` and (flattened) column `col`.
    pub fn at(&self, row: usize, col: usize) -> f64 {
        match self {
            Table::Dense(t) => t.at(row, col),
            Table::Columns(c) => c.at(row, col),
        }
    }

    /// Every entry (to write a model file of a small model).
    pub fn to_tensor(&self) -> Tensor {
        match self {
            Table::Dense(t) => t.clone(),
            Table::Columns(c) => c.to_tensor(),
        }
    }
}

/// The most frequent value of a row, the earliest one on ties.
fn row_mode(row: &[f64]) -> f64 {
    let mut count: std::collections::HashMap<u64, (usize, usize)> = std::collections::HashMap::new();
    for (i, &x) in row.iter().enumerate() {
        count.entry(x.to_bits()).or_insert((0, i)).0 += 1;
    }
    let mut best = (0usize, usize::MAX);
    for &(c, first) in count.values() {
        if c > best.0 || (c == best.0 && first < best.1) {
            best = (c, first);
        }
    }
    row.get(best.1).copied().unwrap_or(0.0)
}

impl Columns {
    /// A table of `shape` whose every column is given by `column` (its
    /// entries added up per row, in the order given; rows it leaves out
    /// are 0): B of a map's moves, a position sensor. One pattern a column.
    pub fn by_column(shape: Vec<usize>, column: impl Fn(usize) -> Vec<(usize, f64)>) -> Columns {
        let rows = shape.first().copied().unwrap_or(0);
        let cols: usize = shape.iter().skip(1).product();
        let mut patterns = Vec::with_capacity(cols);
        for c in 0..cols {
            let mut entries: Vec<(usize, f64)> = Vec::new();
            for (r, x) in column(c) {
                match entries.iter_mut().find(|(q, _)| *q == r) {
                    Some((_, sum)) => *sum += x,
                    None => entries.push((r, 0.0 + x)),
                }
            }
            entries.sort_by_key(|&(r, _)| r);
            patterns.push(entries);
        }
        let listed = (0..cols as u64).map(|c| (c, c as u32)).collect();
        Columns { shape, base: vec![0.0; rows], patterns, listed }
    }

    /// Number of rows (the first axis).
    pub fn rows(&self) -> usize {
        self.shape.first().copied().unwrap_or(0)
    }

    /// Number of columns: the product of the other axes.
    pub fn columns(&self) -> usize {
        self.shape.iter().skip(1).product()
    }

    /// A dense tensor as columns: each row's most frequent value as the
    /// background (the earliest on ties), and every column that differs,
    /// each its own pattern.
    pub fn from_tensor(t: &Tensor) -> Columns {
        let rows = t.shape.first().copied().unwrap_or(0);
        let cols = t.columns();
        let base: Vec<f64> = (0..rows).map(|o| row_mode(&t.data[o * cols..(o + 1) * cols])).collect();
        let (mut patterns, mut listed) = (Vec::new(), Vec::new());
        for c in 0..cols {
            let differs: Vec<(usize, f64)> =
                (0..rows).map(|o| (o, t.data[o * cols + c])).filter(|&(o, x)| x != base[o]).collect();
            if !differs.is_empty() {
                listed.push((c as u64, patterns.len() as u32));
                patterns.push(differs);
            }
        }
        Columns { shape: t.shape.clone(), base, patterns, listed }
    }

    /// The pattern of column `col`, if it is listed.
    pub(crate) fn pattern_of(&self, col: usize) -> Option<usize> {
        let k = self.listed.binary_search_by_key(&(col as u64), |&(c, _)| c).ok()?;
        Some(self.listed[k].1 as usize)
    }

    /// `T[row, col]`.
    pub fn at(&self, row: usize, col: usize) -> f64 {
        let base = self.base.get(row).copied().unwrap_or(0.0);
        match self.pattern_of(col).and_then(|p| self.patterns.get(p)) {
            Some(entries) => entries.binary_search_by_key(&row, |&(r, _)| r).map_or(base, |i| entries[i].1),
            None => base,
        }
    }

    /// Calls `f(row, value)` for every row of column `col` whose value is
    /// not zero, in ascending order of row.
    pub fn for_each_in_column(&self, col: usize, f: impl FnMut(usize, f64)) {
        self.walk_pattern(self.pattern_of(col), self.base_is_zero(), f);
    }

    /// Whether the background column is all zeros (then a column's
    /// non-zero values are its pattern's).
    pub(crate) fn base_is_zero(&self) -> bool {
        self.base.iter().all(|&x| x == 0.0)
    }

    /// The non-zero values of a column of pattern `p` (of the background
    /// when `None`), told whether the background is all zeros (a walk over
    /// every column asks once, not once a column: the background of a
    /// position sensor has a row per place).
    pub(crate) fn walk_pattern(&self, p: Option<usize>, base_is_zero: bool, mut f: impl FnMut(usize, f64)) {
        let entries: &[(usize, f64)] = p.and_then(|p| self.patterns.get(p)).map_or(&[], Vec::as_slice);
        if base_is_zero {
            for &(r, x) in entries {
                if x != 0.0 {
                    f(r, x);
                }
            }
            return;
        }
        let mut given = entries.iter().peekable();
        for (r, &b) in self.base.iter().enumerate() {
            let x = match given.peek() {
                Some(&&(g, x)) if g == r => {
                    given.next();
                    x
                }
                _ => b,
            };
            if x != 0.0 {
                f(r, x);
            }
        }
    }

    /// The Shannon entropy of a column of pattern `p` (of the background
    /// when `None`), summed in the order of the rows as over the dense
    /// column.
    pub(crate) fn entropy_of(&self, p: Option<usize>, base_is_zero: bool) -> f64 {
        let mut values = Vec::new();
        self.walk_pattern(p, base_is_zero, |_, x| values.push(x));
        entropy(&values)
    }

    /// Every entry.
    pub fn to_tensor(&self) -> Tensor {
        let cols = self.columns();
        let mut t = Tensor::filled(self.shape.clone(), 0.0);
        for (o, &b) in self.base.iter().enumerate() {
            t.data[o * cols..(o + 1) * cols].iter_mut().for_each(|x| *x = b);
        }
        for &(c, p) in &self.listed {
            for &(o, x) in &self.patterns[p as usize] {
                t.data[o * cols + c as usize] = x;
            }
        }
        t
    }

    /// Checks the table against `expected` (its shape), and that every
    /// column is a probability distribution. Errors name `path` as the
    /// model file would (`modalities[1].A`).
    pub(crate) fn check(&self, expected: &[usize], path: &str, what: &str) -> Result<(), Error> {
        if self.shape != expected {
            return Err(Error::invalid(
                format!("{path}.shape"),
                format!("is {:?}, expected {expected:?} ({what})", self.shape),
            ));
        }
        let rows = self.rows();
        if self.base.len() != rows {
            return Err(Error::invalid(
                format!("{path}.base"),
                format!("has {} entries, expected {rows} (one per row)", self.base.len()),
            ));
        }
        let bad = |x: f64| !x.is_finite() || x < 0.0;
        if let Some(i) = self.base.iter().position(|&x| bad(x)) {
            return Err(Error::invalid(
                format!("{path}.base[{i}]"),
                format!("{} is not a probability, expected a finite number >= 0", self.base[i]),
            ));
        }
        let base_sum: f64 = self.base.iter().sum();
        let sums_to_one = |sum: f64, col: String| -> Result<(), Error> {
            if (sum - 1.0).abs() > SUM_TOLERANCE {
                return Err(Error::invalid(
                    path,
                    format!("column {col} sums to {sum}, expected 1 within {SUM_TOLERANCE:e}"),
                ));
            }
            Ok(())
        };
        let mut sums = Vec::with_capacity(self.patterns.len());
        for (k, entries) in self.patterns.iter().enumerate() {
            let mut sum = base_sum;
            let mut last_row = None;
            for &(r, x) in entries {
                if r >= rows || last_row.is_some_and(|l| l >= r) {
                    return Err(Error::invalid(
                        format!("{path}.patterns[{k}]"),
                        format!("row {r}: expected rows in ascending order below {rows}"),
                    ));
                }
                if bad(x) {
                    return Err(Error::invalid(
                        format!("{path}.patterns[{k}]"),
                        format!("{x} is not a probability, expected a finite number >= 0"),
                    ));
                }
                last_row = Some(r);
                sum += x - self.base[r];
            }
            sums.push(sum);
        }
        let cols = self.columns() as u64;
        if (self.listed.len() as u64) < cols {
            sums_to_one(base_sum, "(the background)".into())?;
        }
        let mut last_col = None;
        let mut checked = vec![false; sums.len()];
        for (k, &(c, p)) in self.listed.iter().enumerate() {
            if c >= cols || last_col.is_some_and(|l| l >= c) {
                return Err(Error::invalid(
                    format!("{path}.listed[{k}]"),
                    format!("column {c}: expected columns in ascending order below {cols}"),
                ));
            }
            last_col = Some(c);
            let Some(&sum) = sums.get(p as usize) else {
                return Err(Error::invalid(
                    format!("{path}.listed[{k}]"),
                    format!("pattern {p}: expected one of the {} patterns", sums.len()),
                ));
            };
            if !checked[p as usize] {
                sums_to_one(sum, c.to_string())?;
                checked[p as usize] = true;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_the_dense_tensor() {
        let t = Tensor { shape: vec![3, 2, 2], data: vec![0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.5, 1.0] };
        let c = Columns::from_tensor(&t);
        assert_eq!(c.base, vec![0.0, 0.0, 1.0]);
        assert_eq!(c.patterns, vec![vec![(0, 1.0), (2, 0.0)], vec![(1, 0.5), (2, 0.5)]]);
        assert_eq!(c.listed, vec![(1, 0), (2, 1)]);
        assert_eq!(c.to_tensor(), t);
        for o in 0..3 {
            for col in 0..4 {
                assert_eq!(c.at(o, col), t.at(o, col));
            }
        }
        let mut seen = Vec::new();
        c.for_each_in_column(2, |r, x| seen.push((r, x)));
        assert_eq!(seen, vec![(1, 0.5), (2, 0.5)]);
        assert!(c.check(&[3, 2, 2], "A", "").is_ok());
        let b = Columns::by_column(vec![2, 2], |c| vec![(1 - c, 0.5), (1 - c, 0.5)]);
        assert_eq!(b.to_tensor().data, vec![0.0, 1.0, 1.0, 0.0]);
    }

    #[test]
    fn a_column_that_does_not_sum_to_one_is_named() {
        let c =
            Columns { shape: vec![2, 3], base: vec![1.0, 0.0], patterns: vec![vec![(1, 0.5)]], listed: vec![(2, 0)] };
        let e = c.check(&[2, 3], "modalities[0].A", "").unwrap_err().to_string();
        assert!(e.contains("modalities[0].A") && e.contains("column 2 sums to 1.5"), "{e}");
        let c = Columns {
            shape: vec![2, 3],
            base: vec![1.0, 0.0],
            patterns: vec![vec![(0, 0.0), (1, 1.0)]],
            listed: vec![(2, 0), (1, 0)],
        };
        let e = c.check(&[2, 3], "A", "").unwrap_err().to_string();
        assert!(e.contains("A.listed[1]") && e.contains("ascending"), "{e}");
    }
}
