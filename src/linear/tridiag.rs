//! Tridiagonal matrices: the shaft's operators are kept tridiagonal throughout, so that solves
//! cost O(n) and eigenvalues O(n²) by the QL here, O(n) where the middle rows repeat
//! ([`super::periodic`], which also holds [`Tridiag::eigenvalues`], the choice between the two).
//!
//! In the velocity realization (see [`crate::model::shaft`]) the states are interleaved as
//! ω₀, θ₀, ω₁, θ₁, …, θ_{n−1}, ω_n; with that ordering the whole state matrix is tridiagonal.

use crate::error::{Error, Result};
use nalgebra::{Complex, ComplexField, DMatrix};

/// Complex number type used throughout.
pub type C64 = Complex<f64>;

/// A real tridiagonal matrix: `lower[k] = T[k+1][k]`, `diag[k] = T[k][k]`, `upper[k] = T[k][k+1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tridiag {
    pub lower: Vec<f64>,
    pub diag: Vec<f64>,
    pub upper: Vec<f64>,
}

impl Tridiag {
    /// Dimension.
    pub fn dim(&self) -> usize {
        self.diag.len()
    }

    /// Dense copy (for algorithms that need one, and for tests).
    pub fn to_dense(&self) -> DMatrix<f64> {
        let n = self.dim();
        let mut m = DMatrix::zeros(n, n);
        for k in 0..n {
            m[(k, k)] = self.diag[k];
            if k + 1 < n {
                m[(k + 1, k)] = self.lower[k];
                m[(k, k + 1)] = self.upper[k];
            }
        }
        m
    }

    /// y = T x.
    pub(crate) fn matvec(&self, x: &[f64], y: &mut [f64]) {
        let n = self.dim();
        for k in 0..n {
            let mut s = self.diag[k] * x[k];
            if k > 0 {
                s += self.lower[k - 1] * x[k - 1];
            }
            if k + 1 < n {
                s += self.upper[k] * x[k + 1];
            }
            y[k] = s;
        }
    }

    /// The submatrix without the first row and column (still tridiagonal).
    pub(crate) fn without_first(&self) -> Tridiag {
        Tridiag { lower: self.lower[1..].to_vec(), diag: self.diag[1..].to_vec(), upper: self.upper[1..].to_vec() }
    }

    /// All eigenvalues by the QL (the fallback of [`Tridiag::eigenvalues`], which is in
    /// [`super::periodic`], and its reference in tests).
    pub fn eigenvalues_ql(&self) -> Result<Vec<C64>> {
        self.eigenvalues_ql_with_method().map(|(v, _)| v)
    }

    /// [`Tridiag::eigenvalues_ql`] and how the values were found: [`EigMethod::Ql`], or
    /// [`EigMethod::Dense`] where both QL variants broke down and a dense Schur
    /// decomposition of the copy took over.
    pub fn eigenvalues_ql_with_method(&self) -> Result<(Vec<C64>, EigMethod)> {
        let (v, how) = match cs_pwk_eigenvalues(self).or_else(|| cs_ql_eigenvalues(self)) {
            Some(v) => (v, EigMethod::Ql),
            None => (dense_eigenvalues(&self.to_dense())?, EigMethod::Dense),
        };
        Ok((conjugate_pairs(v), how))
    }
}

/// How the eigenvalues of a tridiagonal matrix were found, cheapest first (the order of the
/// variants: a summary of several spectra reports the most expensive one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum EigMethod {
    /// Newton's method on the characteristic function from the spectrum of a nearby matrix
    /// (the same loop at a nearby gain), O(1) work per eigenvalue
    /// ([`Tridiag::eigenvalues_continued`]).
    Continued,
    /// The transfer form of the 2-periodic middle, O(1) work per eigenvalue
    /// ([`super::periodic::eigenvalues`]).
    TransferForm,
    /// The complex-symmetric QL, O(n²).
    Ql,
    /// A dense Schur decomposition, O(n³): the fallback where the QL breaks down.
    Dense,
}

/// How many spectra each [`EigMethod`] gave (a root locus, a threshold scan).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct MethodCounts {
    pub continued: usize,
    pub transfer_form: usize,
    pub ql: usize,
    pub dense: usize,
}

impl MethodCounts {
    /// Counts one spectrum.
    pub fn add(&mut self, m: EigMethod) {
        match m {
            EigMethod::Continued => self.continued += 1,
            EigMethod::TransferForm => self.transfer_form += 1,
            EigMethod::Ql => self.ql += 1,
            EigMethod::Dense => self.dense += 1,
        }
    }

    /// Both counts together.
    pub fn merged(self, o: MethodCounts) -> MethodCounts {
        MethodCounts {
            continued: self.continued + o.continued,
            transfer_form: self.transfer_form + o.transfer_form,
            ql: self.ql + o.ql,
            dense: self.dense + o.dense,
        }
    }

    /// All spectra counted.
    pub fn total(&self) -> usize {
        self.continued + self.transfer_form + self.ql + self.dense
    }
}

impl EigMethod {
    /// The name in reports and JSON.
    pub fn name(self) -> &'static str {
        match self {
            EigMethod::Continued => "continued",
            EigMethod::TransferForm => "transfer_form",
            EigMethod::Ql => "ql",
            EigMethod::Dense => "dense",
        }
    }
}

/// LU factorization of a tridiagonal matrix with partial pivoting (LAPACK gttrf style),
/// reusable for many right-hand sides.
#[derive(Debug, Clone)]
pub(crate) struct TriLu<T> {
    d: Vec<T>,
    du: Vec<T>,
    du2: Vec<T>,
    fact: Vec<T>,
    swapped: Vec<bool>,
}

impl<T: ComplexField<RealField = f64> + Copy> TriLu<T> {
    /// Factors the matrix given by its three diagonals (consumed).
    pub fn factor(mut dl: Vec<T>, mut d: Vec<T>, mut du: Vec<T>) -> Result<Self> {
        let n = d.len();
        let zero = T::zero();
        let mut du2 = vec![zero; n.saturating_sub(2)];
        let mut fact = vec![zero; n.saturating_sub(1)];
        let mut swapped = vec![false; n.saturating_sub(1)];
        for i in 0..n.saturating_sub(1) {
            // pivot by |re| + |im| (norm1): the same choice up to a factor √2, without a hypot
            if d[i].norm1() >= dl[i].norm1() {
                if d[i].norm1() == 0.0 {
                    return Err(Error::Degenerate("tridiagonal matrix is singular".into()));
                }
                let f = dl[i] / d[i];
                fact[i] = f;
                d[i + 1] -= f * du[i];
            } else {
                let f = d[i] / dl[i];
                fact[i] = f;
                swapped[i] = true;
                d[i] = dl[i];
                let temp = d[i + 1];
                d[i + 1] = du[i] - f * temp;
                if i + 2 < n {
                    du2[i] = du[i + 1];
                    du[i + 1] = -f * du[i + 1];
                }
                du[i] = temp;
            }
            dl[i] = zero;
        }
        if n == 0 || d[n - 1].norm1() == 0.0 || d.iter().any(|x| !x.norm1().is_finite()) {
            return Err(Error::Degenerate("tridiagonal matrix is singular or not finite".into()));
        }
        Ok(Self { d, du, du2, fact, swapped })
    }

    /// Solves in place.
    pub(crate) fn solve_in_place(&self, b: &mut [T]) {
        let n = self.d.len();
        for i in 0..n.saturating_sub(1) {
            if self.swapped[i] {
                let tb = b[i];
                b[i] = b[i + 1];
                b[i + 1] = tb - self.fact[i] * b[i + 1];
            } else {
                let t = self.fact[i] * b[i];
                b[i + 1] -= t;
            }
        }
        b[n - 1] /= self.d[n - 1];
        if n > 1 {
            b[n - 2] = (b[n - 2] - self.du[n - 2] * b[n - 1]) / self.d[n - 2];
        }
        for i in (0..n.saturating_sub(2)).rev() {
            b[i] = (b[i] - self.du[i] * b[i + 1] - self.du2[i] * b[i + 2]) / self.d[i];
        }
    }
}

/// Eigenvalues of a dense real matrix by nalgebra's Schur decomposition.
pub fn dense_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<C64>> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(Error::Degenerate("matrix has non-finite entries; cannot compute eigenvalues".into()));
    }
    let n = m.nrows();
    let schur = nalgebra::linalg::Schur::try_new(m.clone(), f64::EPSILON, 200 * n.max(10)).ok_or_else(|| {
        Error::NoConvergence { what: "Schur decomposition".into(), detail: format!("{n}×{n} matrix") }
    })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// The end of the unreduced block that starts at l: the first m ≥ l whose off-diagonal is
/// negligible, or n − 1.
fn block_end(l: usize, n: usize, negligible: impl Fn(usize) -> bool) -> usize {
    let mut m = l;
    while m + 1 < n && !negligible(m) {
        m += 1;
    }
    m
}

/// The Wilkinson shift: the eigenvalue of the symmetric 2 × 2 [[a, e], [e, b]] nearer a.
fn wilkinson(a: C64, b: C64, e: C64) -> C64 {
    let g = (b - a) / (2.0 * e);
    let r = csqrt(g * g + 1.0);
    let gp = if (g + r).norm_sqr() >= (g - r).norm_sqr() { g + r } else { g - r };
    a - e / gp
}

/// The square-root-free QL of Pal, Walker and Kahan (LAPACK's `dsterf`) in complex
/// arithmetic: the complex-symmetric form with off-diagonals e_k = √(l_k u_k) enters only
/// through e_k² = l_k u_k, which is real, and a rotation needs one complex reciprocal and
/// one division, no square root (the shift takes one per sweep). It is the same QL sweep with
/// the same Wilkinson shift as [`cs_ql_eigenvalues`], carried in c², s² and e²; `None` on a
/// (near-)isotropic rotation or slow convergence, where the caller falls back to that one.
fn cs_pwk_eigenvalues(t: &Tridiag) -> Option<Vec<C64>> {
    let n = t.dim();
    if n == 0 {
        return Some(vec![]);
    }
    let zero = C64::new(0.0, 0.0);
    let one = C64::new(1.0, 0.0);
    let mut d: Vec<C64> = t.diag.iter().map(|&x| C64::new(x, 0.0)).collect();
    let mut e2: Vec<C64> =
        (0..n).map(|k| if k + 1 < n { C64::new(t.lower[k] * t.upper[k], 0.0) } else { zero }).collect();
    if d.iter().chain(e2.iter()).any(|x| !(x.re.is_finite() && x.im.is_finite())) {
        return None;
    }
    let anorm =
        d.iter().map(|x| x.norm()).fold(0.0, f64::max) + 2.0 * e2.iter().map(|x| x.norm().sqrt()).fold(0.0, f64::max);
    let eps = f64::EPSILON;
    // the deflation tests of `cs_ql_eigenvalues`, squared
    let tiny = (0.5 * eps * anorm) * (0.5 * eps * anorm);
    for l in 0..n {
        let mut iter = 0;
        loop {
            let m = block_end(l, n, |m| {
                let dd = eps * (l1(d[m]) + l1(d[m + 1]));
                let em = l1(e2[m]);
                em <= dd * dd || em <= tiny
            });
            // a negligible coupling is set to zero (as dsterf does), so that the split stays
            if m + 1 < n {
                e2[m] = zero;
            }
            if m == l {
                break;
            }
            iter += 1;
            if iter > 60 {
                return None;
            }
            let sigma = wilkinson(d[l], d[l + 1], csqrt(e2[l]));
            let (mut c, mut s) = (one, zero);
            let mut gamma = d[m] - sigma;
            let mut pp = gamma * gamma;
            for i in (l..m).rev() {
                let bb = e2[i];
                let r = pp + bb;
                // |r| is the square of the rotation's norm: the test of `cs_ql_eigenvalues`
                // (|r| < 1e-8 (|f| + |g|), an ill-conditioned complex rotation), squared
                let q = r.norm_sqr();
                if !(l1(r) >= 1e-16 * (l1(pp) + l1(bb))) || !q.is_normal() {
                    return None;
                }
                if i + 1 != m {
                    e2[i + 1] = s * r;
                }
                let oldc = c;
                let oldgam = gamma;
                let alpha = d[i];
                // one reciprocal per rotation, of r·p: with it 1/r = p/(r p), c = p/r, s = b/r,
                // γ = c (α − σ) − s γ_old = X/r with X = p (α − σ) − b γ_old, and the next
                // p = γ²/c = X²/(r p). X and X² are made beside the division, so the sweep's
                // chain of dependent operations holds one division and three products instead
                // of two divisions and five (timed on the closed loop of scenario 1: the
                // `ms_eigenvalues` of the modal decompositions' debug events during
                // `pfclab bench --sim scenarios/scenario1-long.toml --n 50,100,200`)
                let rp = r * pp;
                let rq = rp.norm_sqr();
                if rq.is_normal() {
                    let inv = rp.conj() / rq;
                    let x = pp * (alpha - sigma) - bb * oldgam;
                    let x2 = x * x;
                    let ri = pp * inv;
                    c = pp * ri;
                    s = bb * ri;
                    gamma = x * ri;
                    d[i + 1] = oldgam + (alpha - gamma);
                    pp = x2 * inv;
                } else {
                    // p = 0 (c = 0 then) or r·p out of range: the rotation as dsterf makes it
                    let ri = r.conj() / q;
                    c = pp * ri;
                    s = bb * ri;
                    gamma = c * (alpha - sigma) - s * oldgam;
                    d[i + 1] = oldgam + (alpha - gamma);
                    pp = if c != zero { gamma * gamma / c } else { oldc * bb };
                }
            }
            e2[l] = s * pp;
            d[l] = sigma + gamma;
        }
    }
    if d.iter().any(|x| !x.norm().is_finite()) {
        return None;
    }
    Some(d)
}

/// Complex-symmetric implicit QL (tqli with complex orthogonal rotations). `None` on
/// breakdown or slow convergence, so the caller can fall back to a dense method.
fn cs_ql_eigenvalues(t: &Tridiag) -> Option<Vec<C64>> {
    let n = t.dim();
    if n == 0 {
        return Some(vec![]);
    }
    let mut d: Vec<C64> = t.diag.iter().map(|&x| C64::new(x, 0.0)).collect();
    let mut e: Vec<C64> = (0..n)
        .map(|k| if k + 1 < n { csqrt(C64::new(t.lower[k] * t.upper[k], 0.0)) } else { C64::new(0.0, 0.0) })
        .collect();
    if d.iter().chain(e.iter()).any(|x| !x.norm().is_finite()) {
        return None;
    }
    let anorm = d.iter().map(|x| x.norm()).fold(0.0, f64::max) + 2.0 * e.iter().map(|x| x.norm()).fold(0.0, f64::max);
    let eps = f64::EPSILON;
    let two = C64::new(2.0, 0.0);
    for l in 0..n {
        let mut iter = 0;
        loop {
            // |re| + |im| (within √2 of the modulus, and no hypot in the O(n²) scans)
            let m = block_end(l, n, |m| l1(e[m]) <= eps * (l1(d[m]) + l1(d[m + 1])) || l1(e[m]) <= 0.5 * eps * anorm);
            if m == l {
                break;
            }
            iter += 1;
            if iter > 60 {
                return None;
            }
            let mut g = d[m] - wilkinson(d[l], d[l + 1], e[l]);
            let mut r;
            let (mut s, mut c, mut p) = (C64::new(1.0, 0.0), C64::new(1.0, 0.0), C64::new(0.0, 0.0));
            let mut early = false;
            let mut i = m;
            while i > l {
                i -= 1;
                let f = s * e[i];
                let b = c * e[i];
                r = csqrt(f * f + g * g);
                e[i + 1] = r;
                // moduli as |re| + |im| (within √2 of |·|): no hypot in the O(n²) sweeps
                let (rl, fg) = (l1(r), l1(f) + l1(g));
                if rl <= 1e-300 {
                    if fg > 0.0 {
                        return None; // isotropic breakdown: c² + s² = 1 cannot be met
                    }
                    d[i + 1] -= p;
                    e[m] = C64::new(0.0, 0.0);
                    early = true;
                    break;
                }
                if rl < 1e-8 * fg {
                    return None; // near-isotropic: rotation would be ill-conditioned
                }
                // one complex reciprocal instead of two divisions, where |r|² is representable
                let q = r.norm_sqr();
                if q.is_normal() {
                    let ri = r.conj() / q;
                    s = f * ri;
                    c = g * ri;
                } else {
                    s = f / r;
                    c = g / r;
                }
                g = d[i + 1] - p;
                r = (d[i] - g) * s + two * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
            }
            if early {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = C64::new(0.0, 0.0);
        }
    }
    if d.iter().any(|x| !x.norm().is_finite()) {
        return None;
    }
    Some(d)
}

/// |re| + |im|.
fn l1(z: C64) -> f64 {
    z.re.abs() + z.im.abs()
}

/// The principal square root of z by the algebraic formula (one hypot and one real square
/// root; num-complex's goes through the polar form: atan2, hypot and sincos).
pub(crate) fn csqrt(z: C64) -> C64 {
    // |z| without hypot where the squares cannot overflow or underflow
    let q = z.re * z.re + z.im * z.im;
    let r = if q.is_normal() { q.sqrt() } else { z.norm() };
    if r == 0.0 {
        return C64::new(0.0, z.im);
    }
    if z.re >= 0.0 {
        let t = (0.5 * (r + z.re)).sqrt();
        C64::new(t, z.im / (2.0 * t))
    } else {
        let t = (0.5 * (r - z.re)).sqrt();
        C64::new(z.im.abs() / (2.0 * t), t.copysign(z.im))
    }
}

/// Makes the spectrum of a real matrix exactly closed under conjugation: pairs each
/// eigenvalue of positive imaginary part with its nearest partner of negative imaginary
/// part, averages the pair, and sets tiny imaginary parts of unpaired values to zero.
/// Sorted by real part, then imaginary part.
pub(crate) fn conjugate_pairs(mut v: Vec<C64>) -> Vec<C64> {
    let scale = v.iter().map(|x| x.norm()).fold(0.0, f64::max).max(1e-300);
    let tol = 1e-10 * scale;
    let mut out = Vec::with_capacity(v.len());
    // real ones
    let mut rest = Vec::with_capacity(v.len());
    for x in v.drain(..) {
        if x.im.abs() <= tol {
            out.push(C64::new(x.re, 0.0));
        } else {
            rest.push(x);
        }
    }
    let mut pos: Vec<C64> = rest.iter().copied().filter(|x| x.im > 0.0).collect();
    let mut neg: Vec<C64> = rest.iter().copied().filter(|x| x.im < 0.0).collect();
    pos.sort_by(|a, b| a.im.total_cmp(&b.im));
    for p in pos {
        if neg.is_empty() {
            out.push(p);
            continue;
        }
        let (j, _) = neg
            .iter()
            .enumerate()
            .map(|(j, q)| (j, (q.conj() - p).norm_sqr()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        let q = neg.swap_remove(j);
        let m = (p + q.conj()) * 0.5;
        out.push(m);
        out.push(m.conj());
    }
    out.extend(neg);
    sort_spectrum(&mut out);
    out
}

/// The order of a returned spectrum: by real part, then imaginary part.
pub(super) fn sort_spectrum(v: &mut [C64]) {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    fn max_match_err(a: &[C64], b: &[C64]) -> f64 {
        // every a has a partner in b
        a.iter().map(|x| b.iter().map(|y| (x - y).norm()).fold(f64::INFINITY, f64::min)).fold(0.0, f64::max)
    }

    /// Every eigenvalue of each list within 1e-9 of one of the other.
    fn assert_same_spectrum(a: &[C64], b: &[C64], n: usize) {
        let err = max_match_err(a, b).max(max_match_err(b, a));
        assert!(err < 1e-9, "n={n}: {err}");
    }

    /// A random tridiagonal of order `n` with u uniform in [−0.5, 0.5): sub-diagonal −1 − u,
    /// or `lift` + u where `positive(k)`; diagonal `diag(k, seed)`; super-diagonal `upper` + u.
    fn random_tridiag(
        seed: &mut u64,
        n: usize,
        (positive, lift): (fn(usize) -> bool, f64),
        diag: fn(usize, &mut u64) -> f64,
        upper: f64,
    ) -> Tridiag {
        Tridiag {
            lower: (0..n - 1).map(|k| if positive(k) { lift + lcg(seed) } else { -1.0 - lcg(seed) }).collect(),
            diag: (0..n).map(|k| diag(k, seed)).collect(),
            upper: (0..n - 1).map(|_| upper + lcg(seed)).collect(),
        }
    }

    #[test]
    fn ql_matches_dense_schur_on_random_tridiagonals() {
        let mut seed = 7u64;
        for trial in 0..20 {
            let n = 5 + trial * 7;
            // negative off-diagonal products as in the shaft, plus some positive ones
            let t = random_tridiag(&mut seed, n, (|k| k % 5 == 3, 1.0), |_, s| lcg(s), 2.0);
            let a = t.eigenvalues().unwrap();
            let b = dense_eigenvalues(&t.to_dense()).unwrap();
            assert_eq!(a.len(), n);
            assert_same_spectrum(&a, &b, n);
        }
    }

    /// The square-root-free sweep and the rotation QL find the same spectrum (each within
    /// 1e-9 of the other, on shaft-like matrices of growing size).
    #[test]
    fn square_root_free_ql_matches_rotation_ql() {
        let mut seed = 11u64;
        for trial in 0..12 {
            let n = 10 + trial * 37;
            let diag = |k: usize, s: &mut u64| if k % 2 == 1 { 0.0 } else { -0.05 + 0.02 * lcg(s) };
            let t = random_tridiag(&mut seed, n, (|k| k % 7 == 2, 0.5), diag, 3.0);
            let a = cs_pwk_eigenvalues(&t).expect("square-root-free QL");
            let b = cs_ql_eigenvalues(&t).expect("rotation QL");
            assert_same_spectrum(&a, &b, n);
        }
    }
}
