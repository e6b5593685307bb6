//! A probability table given column by column: a background column and the
//! columns that differ from it. A or B of a map's places is this shape (a
//! position sensor's column is one cell and its neighbours, a move's one
//! cell, a result modality "null" but where a robot stands on a goal), so a
//! model of a warehouse is built and held in what it says, never in the
//! dense `outcomes x states` array (38,756 places: 12 GB per B).

use super::error::Error;
use super::maths::entropy;
use super::model::SUM_TOLERANCE;
use super::tensor::Tensor;

/// `T[row, col] = base[row]`, but in the listed columns, where the rows
/// they give take their own values.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    /// `[rows, dims...]`, as [`Tensor::shape`]; a column is the row-major
    /// flattening of the other axes.
    pub shape: Vec<usize>,
    /// The background column, one value per row.
    pub base: Vec<f64>,
    /// The columns that differ, in ascending order of column: each with
    /// the rows where it differs from `base` and its values there, in
    /// ascending order of row.
    pub listed: Vec<(usize, Vec<(usize, f64)>)>,
}

/// A or B as a model is given: dense (a model file, a small model) or by
/// columns (a map's model).
#[derive(Clone, Debug, PartialEq)]
pub enum Table {
    /// Every entry.
    Dense(Tensor),
    /// A background column and the columns that differ.
    Columns(Columns),
}

impl From<Tensor> for Table {
    fn from(t: Tensor) -> Table {
        Table::Dense(t)
    }
}

impl From<Columns> for Table {
    fn from(c: Columns) -> Table {
        Table::Columns(c)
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
    /// Number of rows (the first axis).
    pub fn rows(&self) -> usize {
        self.shape.first().copied().unwrap_or(0)
    }

    /// Number of columns: the product of the other axes.
    pub fn columns(&self) -> usize {
        self.shape.iter().skip(1).product()
    }

    /// A dense tensor as columns: each row's most frequent value as the
    /// background (the earliest on ties), and every column that differs.
    pub fn from_tensor(t: &Tensor) -> Columns {
        let rows = t.shape.first().copied().unwrap_or(0);
        let cols = t.columns();
        let base: Vec<f64> = (0..rows).map(|o| row_mode(&t.data[o * cols..(o + 1) * cols])).collect();
        let mut listed = Vec::new();
        for c in 0..cols {
            let differs: Vec<(usize, f64)> =
                (0..rows).map(|o| (o, t.data[o * cols + c])).filter(|&(o, x)| x != base[o]).collect();
            if !differs.is_empty() {
                listed.push((c, differs));
            }
        }
        Columns { shape: t.shape.clone(), base, listed }
    }

    /// The listed column `col`'s index in `listed`, if it is listed.
    fn find(&self, col: usize) -> Option<usize> {
        self.listed.binary_search_by_key(&col, |(c, _)| *c).ok()
    }

    /// `T[row, col]`.
    pub fn at(&self, row: usize, col: usize) -> f64 {
        let base = self.base.get(row).copied().unwrap_or(0.0);
        match self.find(col) {
            Some(k) => {
                let entries = &self.listed[k].1;
                entries.binary_search_by_key(&row, |&(r, _)| r).map_or(base, |i| entries[i].1)
            }
            None => base,
        }
    }

    /// Calls `f(row, value)` for every row of column `col` whose value is
    /// not zero, in ascending order of row.
    pub fn for_each_in_column(&self, col: usize, mut f: impl FnMut(usize, f64)) {
        let entries: &[(usize, f64)] = match self.find(col) {
            Some(k) => &self.listed[k].1,
            None => &[],
        };
        let mut given = entries.iter().peekable();
        let base_is_zero = self.base.iter().all(|&x| x == 0.0);
        if base_is_zero {
            for &(r, x) in entries {
                if x != 0.0 {
                    f(r, x);
                }
            }
            return;
        }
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

    /// The Shannon entropy of column `col` (of the background column when
    /// `col` is `None`), summed in the order of the rows as over the dense
    /// column.
    pub(crate) fn entropy_of(&self, col: Option<usize>) -> f64 {
        match col {
            None => entropy(&self.base),
            Some(c) => {
                let mut values = Vec::new();
                self.for_each_in_column(c, |_, x| values.push(x));
                entropy(&values)
            }
        }
    }

    /// Every entry.
    pub fn to_tensor(&self) -> Tensor {
        let cols = self.columns();
        let mut t = Tensor::filled(self.shape.clone(), 0.0);
        for (o, &b) in self.base.iter().enumerate() {
            t.data[o * cols..(o + 1) * cols].iter_mut().for_each(|x| *x = b);
        }
        for (c, entries) in &self.listed {
            for &(o, x) in entries {
                t.data[o * cols + c] = x;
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
        let cols = self.columns();
        let sums_to_one = |sum: f64, col: String| -> Result<(), Error> {
            if (sum - 1.0).abs() > SUM_TOLERANCE {
                return Err(Error::invalid(
                    path,
                    format!("column {col} sums to {sum}, expected 1 within {SUM_TOLERANCE:e}"),
                ));
            }
            Ok(())
        };
        if self.listed.len() < cols {
            sums_to_one(base_sum, "(the background)".into())?;
        }
        let mut last_col = None;
        for (k, (c, entries)) in self.listed.iter().enumerate() {
            if *c >= cols || last_col.is_some_and(|l| l >= *c) {
                return Err(Error::invalid(
                    format!("{path}.listed[{k}]"),
                    format!("column {c}: expected columns in ascending order below {cols}"),
                ));
            }
            last_col = Some(*c);
            let mut sum = base_sum;
            let mut last_row = None;
            for &(r, x) in entries {
                if r >= rows || last_row.is_some_and(|l| l >= r) {
                    return Err(Error::invalid(
                        format!("{path}.listed[{k}]"),
                        format!("row {r}: expected rows in ascending order below {rows}"),
                    ));
                }
                if bad(x) {
                    return Err(Error::invalid(
                        format!("{path}.listed[{k}]"),
                        format!("{x} is not a probability, expected a finite number >= 0"),
                    ));
                }
                last_row = Some(r);
                sum += x - self.base[r];
            }
            sums_to_one(sum, c.to_string())?;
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
        assert_eq!(c.listed, vec![(1, vec![(0, 1.0), (2, 0.0)]), (2, vec![(1, 0.5), (2, 0.5)])]);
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
    }

    #[test]
    fn a_column_that_does_not_sum_to_one_is_named() {
        let c = Columns { shape: vec![2, 3], base: vec![1.0, 0.0], listed: vec![(2, vec![(1, 0.5)])] };
        let e = c.check(&[2, 3], "modalities[0].A", "").unwrap_err().to_string();
        assert!(e.contains("modalities[0].A") && e.contains("column 2 sums to 1.5"), "{e}");
        let c = Columns {
            shape: vec![2, 3],
            base: vec![1.0, 0.0],
            listed: vec![(2, vec![(0, 0.0), (1, 1.0)]), (1, vec![])],
        };
        let e = c.check(&[2, 3], "A", "").unwrap_err().to_string();
        assert!(e.contains("A.listed[1]") && e.contains("ascending"), "{e}");
    }
}
