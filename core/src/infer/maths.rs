//! Small numeric helpers named after the quantity they compute (as pymdp's
//! `maths.py`). Every logarithm clips its argument at [`LOG_FLOOR`].

/// Tolerance on "sums to 1" for columns of A and B, D, beliefs.
pub const SUM_TOLERANCE: f64 = 1e-6;

/// Logs clip at this value: `ln(max(x, 1e-16))`, so `0 ln 0 = 0` and no
/// `-inf` leaks into a sum.
pub const LOG_FLOOR: f64 = 1e-16;

/// `ln(max(x, 1e-16))`.
#[inline]
pub fn ln_clip(x: f64) -> f64 {
    x.max(LOG_FLOOR).ln()
}

/// Shannon entropy `H(p) = -sum_i p_i ln p_i` of one column of A.
pub fn entropy(p: &[f64]) -> f64 {
    -p.iter().map(|&x| x * ln_clip(x)).sum::<f64>()
}

/// `ln softmax(x)`, stabilised by log-sum-exp.
pub fn log_softmax(x: &[f64]) -> Vec<f64> {
    let lse = log_sum_exp(x);
    x.iter().map(|&v| v - lse).collect()
}

/// `ln sum_i exp(x_i)`, computed around the maximum.
pub fn log_sum_exp(x: &[f64]) -> f64 {
    let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return max;
    }
    max + x.iter().map(|&v| (v - max).exp()).sum::<f64>().ln()
}

/// `softmax(x)`, stabilised by log-sum-exp.
pub fn softmax(x: &[f64]) -> Vec<f64> {
    let lse = log_sum_exp(x);
    x.iter().map(|&v| (v - lse).exp()).collect()
}

/// Index of the largest entry, the lowest index on ties.
pub fn argmax(x: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in x.iter().enumerate() {
        if v > x[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_survives_large_scores() {
        let q = softmax(&[1000.0, 1000.0, -1000.0]);
        assert!((q[0] - 0.5).abs() < 1e-12 && (q[1] - 0.5).abs() < 1e-12);
        assert_eq!(q[2], 0.0);
    }

    #[test]
    fn entropy_of_uniform_is_ln_n() {
        assert!((entropy(&[0.25; 4]) - 4f64.ln()).abs() < 1e-12);
        assert_eq!(entropy(&[1.0, 0.0]), 0.0);
    }

    #[test]
    fn argmax_takes_lowest_index_on_ties() {
        assert_eq!(argmax(&[0.1, 0.4, 0.4]), 1);
    }
}
