//! Dense SISO state space (A, B, C, D), for the analyses that need dense matrices
//! (eigenvalues of coupled systems, zeros of the augmented plant, dense reference solves).

use super::poly;
use super::tridiag::{conjugate_pairs, dense_eigenvalues, C64};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// ẋ = A x + B u, y = C x + D u.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub c: DVector<f64>,
    pub d: f64,
}

impl StateSpace {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// All poles (eigenvalues of A).
    pub fn poles(&self) -> Result<Vec<C64>> {
        Ok(conjugate_pairs(dense_eigenvalues(&self.a)?))
    }

    /// Relative degree by (15): the smallest ν with C A^{ν−1} B ≠ 0 (0 if D ≠ 0). Returns
    /// `None` if C A^k B vanishes for all k < order (the transfer function is zero).
    /// "Vanishes" means |C A^k B| ≤ 1e-10 |C| |A^k B| (each power normalized).
    pub fn relative_degree(&self) -> Option<usize> {
        if self.d != 0.0 {
            return Some(0);
        }
        let cn = self.c.norm();
        let mut v = self.b.clone();
        for k in 0..self.order() {
            let vn = v.norm();
            if vn == 0.0 || cn == 0.0 {
                return None;
            }
            if self.c.dot(&v).abs() > 1e-10 * cn * vn {
                return Some(k + 1);
            }
            v = &self.a * v / vn;
        }
        None
    }

    /// The Markov parameter C A^{ν−1} B at the relative degree ν (the high-frequency gain
    /// for ν = 1), or D for ν = 0.
    pub fn hf_gain(&self) -> Option<f64> {
        let nu = self.relative_degree()?;
        if nu == 0 {
            return Some(self.d);
        }
        let mut v = self.b.clone();
        for _ in 1..nu {
            v = &self.a * v;
        }
        Some(self.c.dot(&v))
    }

    /// All finite zeros of (14): the eigenvalues of the zero dynamics. For relative degree
    /// ν ≥ 1 the dynamics under u = −(C A^{ν−1} B)^{-1} C A^ν x keep y ≡ 0; restricted to
    /// ker [C; CA; …; CA^{ν−1}] (orthonormal basis V from a QR factorization), Vᵀ A_cl V
    /// has exactly the zeros as eigenvalues. For ν = 0, eig(A − B C / D).
    pub fn zeros(&self) -> Result<Vec<C64>> {
        let n = self.order();
        let nu =
            self.relative_degree().ok_or_else(|| Error::Degenerate("transfer function is identically zero".into()))?;
        if nu == 0 {
            let acl = &self.a - &self.b * self.c.transpose() / self.d;
            return Ok(conjugate_pairs(dense_eigenvalues(&acl)?));
        }
        if nu >= n {
            return Ok(vec![]);
        }
        // rows C A^k, k = 0..nu
        let mut rows: Vec<DVector<f64>> = Vec::with_capacity(nu + 1);
        let mut r = self.c.clone();
        for _ in 0..=nu {
            rows.push(r.clone());
            r = self.a.transpose() * r;
        }
        let cab = rows[nu - 1].dot(&self.b);
        let acl = &self.a - &self.b * rows[nu].transpose() / cab;
        // orthonormal complement of span{rows[0..nu]}: QR of [Oᵀ | I]
        let mut m = DMatrix::zeros(n, nu + n);
        for (k, row) in rows.iter().take(nu).enumerate() {
            m.set_column(k, row);
        }
        for i in 0..n {
            m[(i, nu + i)] = 1.0;
        }
        let q = m.qr().q();
        let v = q.columns(nu, n - nu).into_owned();
        let z = v.transpose() * acl * &v;
        Ok(conjugate_pairs(dense_eigenvalues(&z)?))
    }

    /// Frequency response C (sI − A)^{-1} B + D at complex s by a dense LU solve.
    pub fn eval(&self, s: C64) -> Result<C64> {
        let n = self.order();
        let m = DMatrix::<C64>::identity(n, n) * s - self.a.map(|x| C64::new(x, 0.0));
        let b = self.b.map(|x| C64::new(x, 0.0));
        let x = m.lu().solve(&b).ok_or_else(|| Error::Degenerate(format!("sI − A singular at s = {s}")))?;
        Ok(self.c.map(|x| C64::new(x, 0.0)).dot(&x) + self.d)
    }

    /// Parallel connection P + F (same input, outputs added): the augmented plant (19).
    pub fn parallel(&self, other: &StateSpace) -> StateSpace {
        let (n1, n2) = (self.order(), other.order());
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        let mut b = DVector::zeros(n1 + n2);
        b.rows_mut(0, n1).copy_from(&self.b);
        b.rows_mut(n1, n2).copy_from(&other.b);
        let mut c = DVector::zeros(n1 + n2);
        c.rows_mut(0, n1).copy_from(&self.c);
        c.rows_mut(n1, n2).copy_from(&other.c);
        StateSpace { a, b, c, d: self.d + other.d }
    }

    /// State matrix of the loop closed by u = −g y (+ reference), for D = 0: A − g B C.
    /// With D ≠ 0: A − g B C / (1 + g D).
    pub fn closed_loop_a(&self, g: f64) -> DMatrix<f64> {
        let f = g / (1.0 + g * self.d);
        &self.a - &self.b * self.c.transpose() * f
    }

    /// Controllable canonical realization of num/den (highest power first, deg num ≤ deg den).
    pub fn from_tf(num: &[f64], den: &[f64]) -> Result<StateSpace> {
        let den = poly::trim(den, 0.0);
        let num = poly::trim(num, 0.0);
        let n = den.len() - 1;
        if den[0] == 0.0 {
            return Err(Error::Degenerate("denominator is zero".into()));
        }
        if num.len() - 1 > n {
            return Err(Error::Degenerate("improper transfer function".into()));
        }
        let den: Vec<f64> = den.iter().map(|c| c / den[0]).collect();
        let lead = den[0];
        let mut numf = vec![0.0; n + 1 - num.len()];
        numf.extend(num.iter().map(|c| c / lead));
        // y = d u + strictly proper remainder
        let d = numf[0];
        let rem: Vec<f64> = (1..=n).map(|k| numf[k] - d * den[k]).collect(); // s^{n-1} .. s^0
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n.saturating_sub(1) {
            a[(i, i + 1)] = 1.0;
        }
        for j in 0..n {
            a[(n - 1, j)] = -den[n - j]; // x1' ... xn' = -a0 x1 - a1 x2 ...
        }
        let mut b = DVector::zeros(n);
        if n > 0 {
            b[n - 1] = 1.0;
        }
        let c = DVector::from_fn(n, |j, _| rem[n - 1 - j]);
        Ok(StateSpace { a, b, c, d })
    }
}

/// A SISO system whose state matrix is tridiagonal and whose input and output both act on
/// the last state: G(s) = d + h · e_mᵀ (sI − T)⁻¹ e_m. Placed beside another tridiagonal
/// system that is fed back through its first state, the coupled matrix stays tridiagonal.
#[derive(Debug, Clone, PartialEq)]
pub struct TridiagSiso {
    /// Tridiagonal state matrix T (m × m).
    pub t: super::tridiag::Tridiag,
    /// The first Markov parameter C B of the strictly proper part.
    pub h: f64,
    /// Feedthrough D.
    pub d: f64,
}

impl TridiagSiso {
    /// G(s) in O(m) by the continued fraction of the resolvent's corner (bottom-right).
    pub fn eval(&self, s: C64) -> C64 {
        let t = &self.t;
        let m = t.dim();
        if m == 0 {
            return C64::new(self.d, 0.0);
        }
        // [(sI − T)⁻¹]_{m−1,m−1} = 1/(s − t_{m−1} − u l/(s − t_{m−2} − …)), from the top down
        let mut g = s - t.diag[0];
        for k in 1..m {
            g = s - t.diag[k] - t.upper[k - 1] * t.lower[k - 1] / g;
        }
        C64::new(self.d, 0.0) + self.h / g
    }
}

impl StateSpace {
    /// The tridiagonal realization [`TridiagSiso`] of this system, by the two-sided
    /// (nonsymmetric) Lanczos process started from B and Cᵀ, with the order of the states
    /// reversed so that input and output act on the last one. Used to keep the full-order
    /// closed loop of P + F tridiagonal, so that its eigenvalues cost O(n²) (see
    /// [`crate::analysis::pfc_closed_loop`]).
    ///
    /// Lanczos can break down (C B = 0, or a vanishing inner product on the way, i.e. a
    /// singular Hankel minor); then, and if the result does not reproduce G(s) at test
    /// points to 1e-8, this returns an error and the caller takes the dense route.
    pub fn tridiagonal_form(&self) -> Result<TridiagSiso> {
        self.tridiagonal_form_with_basis().map(|(t, _, _)| t)
    }

    /// [`Self::tridiagonal_form`] with its bases: x = V ξ and ξ = Wᵀ x map this system's
    /// states x to the tridiagonal form's states ξ (Wᵀ V = I, T = Wᵀ A V, Wᵀ B = β e_m and
    /// C V = sign(C B) β e_mᵀ with β = √|C B|, e_m the last state).
    pub(crate) fn tridiagonal_form_with_basis(&self) -> Result<(TridiagSiso, DMatrix<f64>, DMatrix<f64>)> {
        use super::tridiag::Tridiag;
        let m = self.order();
        if m == 0 {
            let empty = TridiagSiso { t: Tridiag { lower: vec![], diag: vec![], upper: vec![] }, h: 0.0, d: self.d };
            return Ok((empty, DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)));
        }
        let h = self.c.dot(&self.b);
        let scale = self.c.norm() * self.b.norm();
        if !(h.abs() > 1e-12 * scale) {
            return Err(Error::Degenerate(format!("tridiagonal form: C B = {h:e} vanishes (relative degree above 1)")));
        }
        let beta1 = h.abs().sqrt();
        let mut v = &self.b / beta1;
        let mut w = &self.c * (h.signum() / beta1);
        let (mut v_prev, mut w_prev) = (DVector::zeros(m), DVector::zeros(m));
        let (mut diag, mut lower, mut upper) = (Vec::with_capacity(m), Vec::with_capacity(m), Vec::with_capacity(m));
        let (mut vb, mut wb) = (DMatrix::zeros(m, m), DMatrix::zeros(m, m));
        let at = self.a.transpose();
        let (mut beta, mut gamma) = (0.0, 0.0);
        for j in 0..m {
            // reversed order: Lanczos vector j is state m − 1 − j
            vb.set_column(m - 1 - j, &v);
            wb.set_column(m - 1 - j, &w);
            let av = &self.a * &v;
            let alpha = w.dot(&av);
            diag.push(alpha);
            if j + 1 == m {
                break;
            }
            let r = av - &v * alpha - &v_prev * gamma;
            let s = &at * &w - &w * alpha - &w_prev * beta;
            let om = s.dot(&r);
            if !(om.abs() > 1e-12 * r.norm() * s.norm()) {
                return Err(Error::Degenerate(format!("tridiagonal form: Lanczos breakdown at step {}", j + 1)));
            }
            beta = om.abs().sqrt();
            gamma = om / beta;
            lower.push(beta);
            upper.push(gamma);
            v_prev = std::mem::replace(&mut v, r / beta);
            w_prev = std::mem::replace(&mut w, s / gamma);
        }
        // reverse the order: the coupling state becomes the last
        diag.reverse();
        let (lo, up): (Vec<f64>, Vec<f64>) =
            (upper.iter().rev().copied().collect(), lower.iter().rev().copied().collect());
        let out = TridiagSiso { t: Tridiag { lower: lo, diag, upper: up }, h, d: self.d };
        // check against the dense transfer function at points around the poles' scale
        let rho = self.a.norm().max(1e-300);
        for s in [C64::new(0.1 * rho, 0.7 * rho), C64::new(0.0, 2.0 * rho), C64::new(-0.3 * rho, 0.05 * rho)] {
            let (want, got) = (self.eval(s)?, out.eval(s));
            if !((want - got).norm() <= 1e-8 * (want.norm() + (want - self.d).norm().max(1e-300))) {
                return Err(Error::Degenerate(format!("tridiagonal form: G({s}) = {got} differs from {want}")));
            }
        }
        Ok((out, vb, wb))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small test plant with known numerator: P(s) = 3 (s+1)(s−2) / ((s+3)(s+4)(s^2+s+5)).
    fn test_plant() -> StateSpace {
        let num = poly::scale(&poly::mul(&[1.0, 1.0], &[1.0, -2.0]), 3.0);
        let den = poly::mul(&poly::mul(&[1.0, 3.0], &[1.0, 4.0]), &[1.0, 1.0, 5.0]);
        let mut ss = StateSpace::from_tf(&num, &den).unwrap();
        // hide the canonical structure behind a similarity transform
        let n = ss.order();
        let t = DMatrix::from_fn(n, n, |i, j| if i == j { 2.0 } else { 0.3 * (i as f64 - j as f64).sin() });
        let ti = t.clone().try_inverse().unwrap();
        ss.a = &ti * &ss.a * &t;
        ss.b = &ti * &ss.b;
        ss.c = t.transpose() * &ss.c;
        ss
    }

    #[test]
    fn zeros_equal_roots_of_known_numerator() {
        let ss = test_plant();
        assert_eq!(ss.relative_degree(), Some(2));
        let mut z: Vec<f64> = ss
            .zeros()
            .unwrap()
            .iter()
            .map(|x| {
                assert!(x.im.abs() < 1e-9);
                x.re
            })
            .collect();
        z.sort_by(f64::total_cmp);
        assert_eq!(z.len(), 2);
        assert!((z[0] + 1.0).abs() < 1e-9 && (z[1] - 2.0).abs() < 1e-9, "{z:?}");
        assert!((ss.hf_gain().unwrap() - 3.0).abs() < 1e-9);
    }

    #[test]
    fn eval_matches_transfer_function() {
        let ss = test_plant();
        let s = C64::new(0.3, 1.7);
        let num = poly::scale(&poly::mul(&[1.0, 1.0], &[1.0, -2.0]), 3.0);
        let den = poly::mul(&poly::mul(&[1.0, 3.0], &[1.0, 4.0]), &[1.0, 1.0, 5.0]);
        let want = poly::eval(&num, s) / poly::eval(&den, s);
        assert!((ss.eval(s).unwrap() - want).norm() < 1e-12 * want.norm());
    }

    #[test]
    fn biproper_realization_and_zeros() {
        let ss = StateSpace::from_tf(&[2.0, 1.0, 3.0], &[1.0, 4.0, 5.0]).unwrap();
        assert_eq!(ss.relative_degree(), Some(0));
        let z = ss.zeros().unwrap();
        let want = poly::roots(&[2.0, 1.0, 3.0]).unwrap();
        for w in want {
            assert!(z.iter().any(|x| (x - w).norm() < 1e-10));
        }
    }

    #[test]
    fn tridiagonal_form_keeps_the_transfer_function_and_poles() {
        // the PFC shape: relative degree 1, an unstable pole, a complex pair
        let num = poly::scale(&poly::mul(&[1.0, 0.0], &poly::mul(&[1.0, 13.8], &[1.0, -1.85, 3.25])), -0.0137);
        let den = poly::mul(&poly::mul(&[1.0, 19.0], &[1.0, -10.5]), &poly::mul(&[1.0, 0.19], &[1.0, 0.9, 3.77]));
        let ss = StateSpace::from_tf(&num, &den).unwrap();
        let tf = ss.tridiagonal_form().unwrap();
        assert_eq!(tf.t.dim(), 5);
        for s in [C64::new(0.0, 0.3), C64::new(0.0, 7.0), C64::new(2.0, -40.0)] {
            let want = poly::eval(&num, s) / poly::eval(&den, s);
            assert!((tf.eval(s) - want).norm() < 1e-10 * want.norm(), "{s}: {} vs {want}", tf.eval(s));
        }
        let mut p: Vec<C64> = tf.t.eigenvalues().unwrap();
        let want = poly::roots(&den).unwrap();
        p.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        for w in want {
            assert!(p.iter().any(|x| (x - w).norm() < 1e-8 * w.norm()), "pole {w} not in {p:?}");
        }
        // a system with C B = 0 has no such form
        assert!(StateSpace::from_tf(&[1.0], &[1.0, 2.0, 3.0]).unwrap().tridiagonal_form().is_err());
    }
}
