//! The LU factorization of the stage equations' Newton matrix: at most
//! [`NEWTON_UNKNOWNS`] = 12 unknowns, on the stack, no allocation.

use super::NEWTON_UNKNOWNS;

/// The leading n × n block of a Newton matrix, factored (Gaussian elimination with partial
/// pivoting; the diagonal of U kept as reciprocals), for one or more right-hand sides.
pub(super) struct NewtonLu {
    /// the matrix before [`NewtonLu::factor`]; L (unit diagonal, not stored) and U after
    pub(super) matrix: [[f64; NEWTON_UNKNOWNS]; NEWTON_UNKNOWNS],
    /// the row swapped with row c at column c
    pivots: [usize; NEWTON_UNKNOWNS],
    /// the size of the factored block (0: nothing factored)
    pub(super) size: usize,
}

impl NewtonLu {
    /// A zero matrix, nothing factored.
    pub(super) fn new() -> Self {
        NewtonLu { matrix: [[0.0; NEWTON_UNKNOWNS]; NEWTON_UNKNOWNS], pivots: [0; NEWTON_UNKNOWNS], size: 0 }
    }

    /// Factors the leading n × n block of the matrix in place; the size is left 0 (nothing
    /// factored) on a zero or non-finite pivot.
    pub(super) fn factor(&mut self, n: usize) {
        let n = n.min(NEWTON_UNKNOWNS);
        self.size = 0;
        let (a, piv) = (&mut self.matrix, &mut self.pivots);
        for c in 0..n {
            let mut p = c;
            for r in c + 1..n {
                if a[r][c].abs() > a[p][c].abs() {
                    p = r;
                }
            }
            piv[c] = p;
            a.swap(c, p);
            let d = a[c][c];
            if d == 0.0 || !d.is_finite() {
                return;
            }
            for r in c + 1..n {
                let f = a[r][c] / d;
                a[r][c] = f;
                if f != 0.0 {
                    for k in c + 1..n {
                        a[r][k] -= f * a[c][k];
                    }
                }
            }
        }
        // the diagonal as reciprocals: the back substitution is a chain of them
        for c in 0..n {
            a[c][c] = 1.0 / a[c][c];
        }
        self.size = n;
    }

    /// x with a x = b in the leading block (the rest of x is 0).
    pub(super) fn solve(&self, b: &[f64; NEWTON_UNKNOWNS]) -> [f64; NEWTON_UNKNOWNS] {
        let (a, n) = (&self.matrix, self.size);
        let mut x = *b;
        // the factorization swapped whole rows (multipliers too): P first, then L
        for c in 0..n {
            x.swap(c, self.pivots[c]);
        }
        for c in 0..n {
            for r in c + 1..n {
                x[r] -= a[r][c] * x[c];
            }
        }
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
            x[r] = (x[r] - s) * a[r][r];
        }
        for v in x.iter_mut().skip(n) {
            *v = 0.0;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Newton matrix's LU solves a system that needs row swaps at every column (the
    /// largest entry of each column below the diagonal), in the leading block only.
    #[test]
    fn lu_solves_with_pivoting() {
        let n = 8;
        let mut a = [[0.0; NEWTON_UNKNOWNS]; NEWTON_UNKNOWNS];
        for r in 0..n {
            for c in 0..n {
                a[r][c] = 0.1 * ((r * 7 + c * 3) % 5) as f64 + if r == (c + 3) % n { 5.0 } else { 0.0 };
            }
        }
        let b: [f64; NEWTON_UNKNOWNS] = std::array::from_fn(|i| if i < n { 1.0 + i as f64 } else { 7.0 });
        let mut lu = NewtonLu::new();
        lu.matrix = a;
        lu.factor(n);
        assert_eq!(lu.size, n);
        assert!((0..n).any(|c| lu.pivots[c] != c), "the test needs row swaps");
        let x = lu.solve(&b);
        for r in 0..n {
            let ax: f64 = (0..n).map(|c| a[r][c] * x[c]).sum();
            assert!((ax - b[r]).abs() < 1e-12, "row {r}: {ax} vs {}", b[r]);
        }
        assert!(x[n..].iter().all(|&v| v == 0.0));
    }
}
