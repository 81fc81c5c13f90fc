//! The linear solves of the Rosenbrock stages: W z = b with W = I − γh J, J the closed
//! loop's structured Jacobian ([`JacParts`]): a tridiagonal plant block (interleaved
//! ω₀, θ₀, ω₁, …, ω_n) bordered by the controller's few states, which couple to the plant
//! through ω₀ only.
//!
//! Cost per step: one O(n) factorization, then O(n) per stage, no allocation on the
//! normal path (the workspace is reused from step to step; only the pivoted fallback below
//! allocates its LU). The controller states are eliminated first: as
//! they couple through ω₀ alone, their Schur complement changes only W[ω₀, ω₀], so a stage
//! costs one plant solve plus two small dense ones. The plant block is solved by one level of
//! odd–even (cyclic) reduction: every twist row θ_i is eliminated into its two neighbours,
//! leaving a tridiagonal system of the n + 1 node speeds, solved by the Thomas algorithm.
//! That halves the length of the serial recurrence (which bounds the speed of a tridiagonal
//! solve, not the flop count), and the θ's are recovered independently afterwards.
//!
//! No pivoting: after scaling the twists by c/h, J is a skew-symmetric wave operator plus
//! non-positive damping, so W has a positive definite symmetric part, and so has its Schur
//! complement; Gaussian elimination without pivoting cannot break down on such matrices.
//! Two terms can break that property: the friction's negative slope at ω_L and a
//! positive-feedback controller. A pivot smaller than 1e-10 of its row falls back to the
//! partially pivoted LU of the whole plant block (`TriLu`), so nothing is assumed.

use crate::linear::tridiag::{TriLu, Tridiag};
use nalgebra::DMatrix;

/// Jacobian pieces: plant block tridiagonal, controller coupled through ω₀ and u only.
#[derive(Debug, Clone)]
pub struct JacParts {
    /// ∂ẋ_plant/∂x_plant, including the friction slope at ω_n and b₀ ∂u/∂ω₀ at (0, 0).
    pub tri: Tridiag,
    /// ∂u/∂c (controller states); enters row ω₀ times b₀.
    pub u_c: Vec<f64>,
    /// ∂ċ/∂ω₀.
    pub g_w0: Vec<f64>,
    /// ∂ċ/∂c.
    pub g_c: DMatrix<f64>,
}

/// Reusable solver for W = I − g J.
#[derive(Debug, Clone)]
pub struct WSolver {
    np: usize,
    m: usize,
    // W's three diagonals (plant block)
    wl: Vec<f64>,
    wd: Vec<f64>,
    wu: Vec<f64>,
    // reduced system of the node speeds: sub-diagonal multipliers, inverse pivots, upper
    rl: Vec<f64>,
    rinv: Vec<f64>,
    ru: Vec<f64>,
    /// 1/W[θ_i, θ_i]
    tinv: Vec<f64>,
    /// fallback: pivoted LU of the plant block
    pivoted: Option<TriLu<f64>>,
    // the controller block W_cc = I − g G_c (LU), p = W[ω₀, c], v = W_cc⁻¹ W[c, ω₀]
    p: Vec<f64>,
    v: Vec<f64>,
    small: SmallLu,
}

impl WSolver {
    /// Workspace for `np` plant states (odd) and `m` controller states.
    pub(crate) fn with_dims(np: usize, m: usize) -> Self {
        let nn = np / 2 + 1;
        Self {
            np,
            m,
            wl: vec![0.0; np.saturating_sub(1)],
            wd: vec![0.0; np],
            wu: vec![0.0; np.saturating_sub(1)],
            rl: vec![0.0; nn],
            rinv: vec![0.0; nn],
            ru: vec![0.0; nn],
            tinv: vec![0.0; nn],
            pivoted: None,
            p: vec![0.0; m],
            v: vec![0.0; m],
            small: SmallLu::new(m),
        }
    }

    /// Factors W = I − g J (g = γ h). `None` if W is singular.
    pub fn new(jp: &JacParts, g: f64, b0: f64) -> Option<Self> {
        let mut w = Self::with_dims(jp.tri.dim(), jp.u_c.len());
        w.refactor(jp, g, b0).then_some(w)
    }

    /// Refactors in place for a new Jacobian and g. Returns false if W is singular.
    pub(crate) fn refactor(&mut self, jp: &JacParts, g: f64, b0: f64) -> bool {
        let t = &jp.tri;
        let np = self.np;
        debug_assert_eq!(t.dim(), np);
        debug_assert_eq!(jp.u_c.len(), self.m);
        for k in 0..np.saturating_sub(1) {
            self.wl[k] = -g * t.lower[k];
            self.wu[k] = -g * t.upper[k];
        }
        for k in 0..np {
            self.wd[k] = 1.0 - g * t.diag[k];
        }
        // The controller couples through ω₀ only (row 0: p = −g b₀ ∂u/∂c; column 0:
        // q = −g ∂ċ/∂ω₀), so eliminating the controller states changes one entry of the
        // plant block: W_pp[0,0] − pᵀ W_cc⁻¹ q.
        let m = self.m;
        if m > 0 {
            let s = &mut self.small.a;
            for i in 0..m {
                for j in 0..m {
                    s[i * m + j] = if i == j { 1.0 } else { 0.0 } - g * jp.g_c[(i, j)];
                }
            }
            if !self.small.factor() {
                return false;
            }
            for i in 0..m {
                self.p[i] = -g * b0 * jp.u_c[i];
                self.v[i] = -g * jp.g_w0[i];
            }
            self.small.solve(&mut self.v);
            let pv: f64 = self.p.iter().zip(&self.v).map(|(a, b)| a * b).sum();
            self.wd[0] -= pv;
        }
        self.pivoted = None;
        if np.is_multiple_of(2) || !self.reduce_and_factor() {
            match TriLu::factor(self.wl.clone(), self.wd.clone(), self.wu.clone()) {
                Ok(lu) => self.pivoted = Some(lu),
                Err(_) => return false,
            }
        }
        true
    }

    /// One level of odd–even reduction and the Thomas factorization of the reduced system.
    /// False if a pivot is too small relative to its row (the caller then pivots).
    fn reduce_and_factor(&mut self) -> bool {
        let nn = self.np / 2 + 1; // node speeds
        let (wl, wd, wu) = (&self.wl, &self.wd, &self.wu);
        for i in 0..nn - 1 {
            let j = 2 * i + 1;
            let scale = wd[j].abs().max(wl[j - 1].abs()).max(wu[j].abs());
            if !(wd[j].abs() > 1e-10 * scale) {
                return false;
            }
            self.tinv[i] = 1.0 / wd[j];
        }
        let mut prev_u = 0.0; // ru of the previous reduced row times its inverse pivot
        for i in 0..nn {
            let e = 2 * i;
            let mut d = wd[e];
            let mut l = 0.0;
            let mut u = 0.0;
            if i > 0 {
                // θ_{i−1} row: wl[e−2] x_{e−2} + wd[e−1] x_{e−1} + wu[e−1] x_e
                let ti = self.tinv[i - 1];
                d -= wl[e - 1] * wu[e - 1] * ti;
                l = -wl[e - 1] * wl[e - 2] * ti;
            }
            if i + 1 < nn {
                let ti = self.tinv[i];
                d -= wu[e] * wl[e] * ti;
                u = -wu[e] * wu[e + 1] * ti;
            }
            // Thomas: eliminate l with the previous row
            let scale = d.abs().max(l.abs()).max(u.abs());
            let mult = if i > 0 { l * self.rinv[i - 1] } else { 0.0 };
            let piv = d - mult * prev_u;
            if !(piv.abs() > 1e-10 * scale) || !piv.is_finite() {
                return false;
            }
            self.rl[i] = mult;
            self.rinv[i] = 1.0 / piv;
            self.ru[i] = u;
            prev_u = u;
        }
        true
    }

    /// Solves the plant block W_pp z = b in place.
    fn solve_plant(&self, b: &mut [f64]) {
        if let Some(lu) = &self.pivoted {
            lu.solve_in_place(b);
            return;
        }
        let nn = self.np / 2 + 1;
        let (wl, wu) = (&self.wl, &self.wu);
        // reduced right-hand side, forward sweep fused
        let mut prev = 0.0;
        for i in 0..nn {
            let e = 2 * i;
            let mut r = b[e];
            if i > 0 {
                r -= wl[e - 1] * b[e - 1] * self.tinv[i - 1];
            }
            if i + 1 < nn {
                r -= wu[e] * b[e + 1] * self.tinv[i];
            }
            r -= self.rl[i] * prev;
            b[e] = r;
            prev = r;
        }
        // backward sweep on the node speeds
        let mut next = 0.0;
        for i in (0..nn).rev() {
            let e = 2 * i;
            let v = (b[e] - self.ru[i] * next) * self.rinv[i];
            b[e] = v;
            next = v;
        }
        // twists, independently
        for i in 0..nn - 1 {
            let j = 2 * i + 1;
            b[j] = (b[j] - wl[j - 1] * b[j - 1] - wu[j] * b[j + 1]) * self.tinv[i];
        }
    }

    /// Solves W z = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        let np = self.np;
        let (bp, bc) = b.split_at_mut(np);
        if self.m == 0 {
            self.solve_plant(bp);
            return;
        }
        // s = W_cc⁻¹ b_c; plant with b₀ − pᵀ s; then z_c = s − v z₀
        self.small.solve(bc);
        let ps: f64 = self.p.iter().zip(bc.iter()).map(|(a, b)| a * b).sum();
        bp[0] -= ps;
        self.solve_plant(bp);
        let z0 = bp[0];
        for (c, v) in bc.iter_mut().zip(&self.v) {
            *c -= v * z0;
        }
    }
}

/// Dense LU with partial pivoting for the controller's few states, in a reused buffer.
#[derive(Debug, Clone)]
struct SmallLu {
    m: usize,
    /// Row-major m×m; after `factor` the L (unit, below) and U factors.
    a: Vec<f64>,
    perm: Vec<usize>,
}

impl SmallLu {
    fn new(m: usize) -> Self {
        Self { m, a: vec![0.0; m * m], perm: (0..m).collect() }
    }

    fn factor(&mut self) -> bool {
        let m = self.m;
        let a = &mut self.a;
        let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        if !scale.is_finite() || scale == 0.0 {
            return false;
        }
        for (i, p) in self.perm.iter_mut().enumerate() {
            *p = i;
        }
        for c in 0..m {
            let (mut best, mut bv) = (c, a[c * m + c].abs());
            for r in c + 1..m {
                if a[r * m + c].abs() > bv {
                    best = r;
                    bv = a[r * m + c].abs();
                }
            }
            if bv <= 1e-14 * scale {
                return false;
            }
            if best != c {
                for j in 0..m {
                    a.swap(c * m + j, best * m + j);
                }
                self.perm.swap(c, best);
            }
            let inv = 1.0 / a[c * m + c];
            for r in c + 1..m {
                let f = a[r * m + c] * inv;
                a[r * m + c] = f;
                for j in c + 1..m {
                    a[r * m + j] -= f * a[c * m + j];
                }
            }
        }
        true
    }

    /// Solves in place (b has length m).
    fn solve(&self, b: &mut [f64]) {
        let m = self.m;
        let a = &self.a;
        // apply the permutation: x = P b, in place by cycle-free copy through a stack array
        let mut tmp = [0.0f64; 32];
        if m <= 32 {
            for i in 0..m {
                tmp[i] = b[self.perm[i]];
            }
            b.copy_from_slice(&tmp[..m]);
        } else {
            let v: Vec<f64> = (0..m).map(|i| b[self.perm[i]]).collect();
            b.copy_from_slice(&v);
        }
        for r in 1..m {
            let mut s = b[r];
            for j in 0..r {
                s -= a[r * m + j] * b[j];
            }
            b[r] = s;
        }
        for r in (0..m).rev() {
            let mut s = b[r];
            for j in r + 1..m {
                s -= a[r * m + j] * b[j];
            }
            b[r] = s / a[r * m + r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    fn parts(tri: Tridiag, m: usize, seed: u64) -> JacParts {
        let r = |i: u64| {
            ((seed.wrapping_mul(6364136223846793005).wrapping_add(i * 1442695040888963407) >> 33) as f64
                / 2f64.powi(31))
                - 0.5
        };
        JacParts {
            u_c: (0..m).map(|i| r(i as u64 + 1)).collect(),
            g_w0: (0..m).map(|i| r(i as u64 + 50)).collect(),
            g_c: DMatrix::from_fn(m, m, |i, j| r((i * m + j) as u64 + 100)),
            tri,
        }
    }

    fn dense_w(jp: &JacParts, g: f64, b0: f64) -> DMatrix<f64> {
        let np = jp.tri.dim();
        let m = jp.u_c.len();
        let mut j = DMatrix::zeros(np + m, np + m);
        j.view_mut((0, 0), (np, np)).copy_from(&jp.tri.to_dense());
        for c in 0..m {
            j[(0, np + c)] = b0 * jp.u_c[c];
            j[(np + c, 0)] = jp.g_w0[c];
            for d in 0..m {
                j[(np + c, np + d)] = jp.g_c[(c, d)];
            }
        }
        DMatrix::identity(np + m, np + m) - j * g
    }

    fn check(jp: &JacParts, g: f64, expect_pivoted: bool) {
        let b0 = 0.7;
        let w = WSolver::new(jp, g, b0).expect("regular");
        assert_eq!(w.pivoted.is_some(), expect_pivoted);
        let n = jp.tri.dim() + jp.u_c.len();
        let b = DVector::from_fn(n, |i, _| (i as f64 * 0.37).sin());
        let mut z = b.as_slice().to_vec();
        w.solve(&mut z);
        let res = dense_w(jp, g, b0) * DVector::from_vec(z) - &b;
        assert!(res.amax() < 1e-12, "residual {}", res.amax());
    }

    #[test]
    fn reduced_and_pivoted_solves_match_dense() {
        // a wave-like operator: ω rows damped, θ rows with zero diagonal
        let np = 21;
        let lower: Vec<f64> = (0..np - 1).map(|k| if k % 2 == 0 { -1.0 } else { -30.0 - k as f64 }).collect();
        let upper: Vec<f64> = (0..np - 1).map(|k| if k % 2 == 0 { 25.0 + k as f64 } else { 1.0 }).collect();
        let diag: Vec<f64> = (0..np).map(|k| if k % 2 == 0 { -0.3 } else { 0.0 }).collect();
        let tri = Tridiag { lower, diag, upper };
        for m in [0, 1, 7] {
            check(&parts(tri.clone(), m, 3), 0.01, false);
            check(&parts(tri.clone(), m, 4), 2.0, false);
        }
        // a θ row whose pivot vanishes (1 − g·diag = 0): the reduction must hand over to
        // the pivoted LU
        let mut bad = tri.clone();
        bad.diag[5] = 1.0 / 0.5;
        check(&parts(bad, 7, 5), 0.5, true);
    }
}
