//! Eigenvalues of a tridiagonal matrix whose middle is 2-periodic, in O(1) work per
//! eigenvalue: the shaft's interior rows of (7) in the velocity realization repeat
//! (ω_i, θ_i) with the same coefficients, so the closed loop of §5 is a short head (the
//! controller's states, the motor node), p identical periods and a short tail (the load node).
//!
//! The characteristic polynomial D_{N−1}(λ) = det(T − λI) obeys the three-term recurrence of
//! the leading minors, D_k = (d_k − λ) D_{k−1} − e_{k−1} D_{k−2} (e_k = l_k u_k), a product of
//! 2 × 2 transfer matrices G_k. Over the periodic section the product is M^p, M = G_θ G_ω,
//! det M = e_ω e_θ = δ, and by Cayley–Hamilton M^p = δ^{p/2} (U_{p−1}(x) M̃ − U_{p−2}(x) I)
//! with M̃ = M / √δ, x = tr M̃ / 2 and U_k the Chebyshev polynomials of the second kind,
//! U_k(cos ϑ) = sin((k + 1)ϑ) / sin ϑ. So D_{N−1} and its logarithmic derivative cost
//! O(head + tail) at any λ. Near the band edges x = ±1, where that closed form cancels (its
//! log-derivative is a difference of two terms ≈ 1/ϑ), U_k comes from its hypergeometric
//! series in (1 ∓ x)/2 instead, also O(1) (a dozen terms).
//!
//! The periodic section carries a band of oscillatory modes, x = cos ϑ with ϑ ∈ (0, π): one
//! root of D near each ϑ_j ≈ jπ/p, found by Newton's method in ϑ from the previous root plus
//! π/p (the boundary rows shift the roots by a phase that varies slowly along the band). The
//! other roots (the head's and the tail's own modes, the ends of the band) come from Newton's
//! method deflated by all roots found so far (Maehly), started from the eigenvalues of the
//! same matrix with the periodic section cut to a few periods (whose QL costs nothing).
//!
//! The result is only returned when it is complete: N roots, each a converged Newton iterate,
//! pairwise apart. Since D has exactly N roots, that set is the spectrum. Otherwise `None`, and
//! [`Tridiag::eigenvalues`] (defined here) takes the QL instead.

use super::tridiag::{csqrt, sort_spectrum, EigMethod, Tridiag, C64};
use crate::error::Result;

impl Tridiag {
    /// All eigenvalues. A matrix with a long 2-periodic middle (the shaft's interior rows)
    /// gets them in O(1) work each from its transfer matrices
    /// ([`eigenvalues`], which returns them only when it has found all);
    /// otherwise, or if that fails, O(n²): complex-symmetric implicit QL on the similar complex
    /// symmetric tridiagonal matrix (off-diagonals √(lower·upper)), square-root-free
    /// (Pal–Walker–Kahan) or, if that meets a near-isotropic rotation, with rotations;
    /// falls back to a dense Schur decomposition if QL breaks down. Conjugate pairs are
    /// returned exactly conjugate. [`Tridiag::eigenvalues_ql`] skips the transfer form (the
    /// reference the tests compare it with).
    pub fn eigenvalues(&self) -> Result<Vec<C64>> {
        self.eigenvalues_with_method().map(|(v, _)| v)
    }

    /// [`Tridiag::eigenvalues`] and how they were found ([`EigMethod::TransferForm`],
    /// [`EigMethod::Ql`] or [`EigMethod::Dense`]).
    pub fn eigenvalues_with_method(&self) -> Result<(Vec<C64>, EigMethod)> {
        if let Some(mut v) = eigenvalues(self) {
            // exact pairs already (no pairing search): only the order of `conjugate_pairs`
            sort_spectrum(&mut v);
            return Ok((v, EigMethod::TransferForm));
        }
        self.eigenvalues_ql_with_method()
    }

    /// All eigenvalues, continued from `guesses`, the spectrum of a nearby matrix of the same
    /// dimension (the same loop at a nearby gain: a root locus from one gain to the next).
    /// Newton's method on the characteristic function from each guess ([`continue_branches`])
    /// costs O(1) per eigenvalue; the result is taken only when it is complete, as
    /// [`eigenvalues`]' is. Otherwise [`Tridiag::eigenvalues_with_method`].
    pub fn eigenvalues_continued(&self, guesses: &[C64]) -> Result<(Vec<C64>, EigMethod)> {
        let upper: Vec<C64> = guesses.iter().copied().filter(|z| z.im >= 0.0).collect();
        if let Some(roots) = continue_branches(self, &upper, &upper) {
            let mut v = with_conjugates(roots);
            sort_spectrum(&mut v);
            return Ok((v, EigMethod::Continued));
        }
        self.eigenvalues_with_method()
    }
}

/// The periodic section: rows a … a + 2p − 1 follow rows a (ω type) and a + 1 (θ type).
#[derive(Debug, Clone, Copy)]
struct Section {
    a: usize,
    p: usize,
    dw: f64,
    dt: f64,
    ew: f64,
    et: f64,
    /// √(e_ω e_θ)
    sd: f64,
}

/// Periods the section must have before the transfer form pays (below this the QL is cheap).
const MIN_PERIODS: usize = 16;
/// The largest matrix the transfer form takes (see [`section`]).
const MAX_ROWS: usize = 20_000;
/// The most rows outside the periodic section (head and tail: the controller's states and
/// the shaft's end nodes; F has at most 2·40 states).
const MAX_OUTSIDE: usize = 128;
/// Periods kept in the short copy whose QL eigenvalues start the deflated Newton iterations.
const SHORT_PERIODS: usize = 6;

fn section(t: &Tridiag) -> Option<Section> {
    let n = t.dim();
    // the completeness test needs every accepted point within (n + 1)·conv of its root and the
    // roots `apart` from each other: true far beyond the largest grid (n ≤ 2 000, 4 000 rows)
    if !(2 * MIN_PERIODS + 2..=MAX_ROWS).contains(&n) {
        return None;
    }
    let e = |k: usize| t.lower[k] * t.upper[k];
    // the longest run of rows k with d_k = d_{k−2} and e_{k−1} = e_{k−3}
    let (mut best_a, mut best_len) = (0usize, 0usize);
    let mut k = 3;
    while k < n {
        if t.diag[k] == t.diag[k - 2] && e(k - 1) == e(k - 3) {
            let start = k;
            while k < n && t.diag[k] == t.diag[k - 2] && e(k - 1) == e(k - 3) {
                k += 1;
            }
            // rows start − 2 … k − 1 are periodic
            let len = k - (start - 2);
            if len > best_len {
                best_len = len;
                best_a = start - 2;
            }
        } else {
            k += 1;
        }
    }
    let (a, p) = (best_a, best_len / 2);
    // the section must be at least half the matrix, and the rows outside it (which each
    // evaluation goes through) at most MAX_OUTSIDE
    if p < MIN_PERIODS || a == 0 || 2 * (2 * p) < n || n - 2 * p > MAX_OUTSIDE {
        return None;
    }
    let (ew, et) = (e(a - 1), e(a));
    // an oscillatory band: both couplings negative (complex pairs), δ > 0
    if !(ew < 0.0 && et < 0.0 && t.diag.iter().chain(&t.lower).chain(&t.upper).all(|x| x.is_finite())) {
        return None;
    }
    Some(Section { a, p, dw: t.diag[a], dt: t.diag[a + 1], ew, et, sd: (ew * et).sqrt() })
}

/// One row of the minors' recurrence with its λ-derivative: (D, D_prev) and (D', D'_prev).
#[inline]
fn row(s: &mut [C64; 2], ds: &mut [C64; 2], dk: C64, ek: f64) {
    let d = dk * s[0] - s[1] * ek;
    let dd = -s[0] + dk * ds[0] - ds[1] * ek;
    *s = [d, s[0]];
    *ds = [dd, ds[0]];
}

/// Brings (s, ds) back into range by one common power of two (exact, and it leaves D'/D
/// alone), judged by the largest |re| or |im| of the four (no squares that could underflow or
/// overflow first).
#[inline]
fn rescale(s: &mut [C64; 2], ds: &mut [C64; 2]) {
    let m = s.iter().chain(ds.iter()).fold(0.0f64, |a, z| a.max(z.re.abs()).max(z.im.abs()));
    if m.is_finite() && (m > 1e150 || (m < 1e-150 && m > 0.0)) {
        let f = 2f64.powi(-exponent(m));
        for z in s.iter_mut().chain(ds.iter_mut()) {
            *z *= f;
        }
    }
}

/// The matrix's scale for the tolerances: max |d_k| + 2 max √|e_k| (a bound of ‖T‖ for the
/// similar complex-symmetric matrix).
fn scale_of(t: &Tridiag) -> f64 {
    let n = t.dim();
    t.diag.iter().map(|d| d.abs()).fold(0.0, f64::max)
        + 2.0 * (0..n.saturating_sub(1)).map(|k| (t.lower[k] * t.upper[k]).abs().sqrt()).fold(0.0, f64::max)
}

/// The binary exponent of a positive finite x.
fn exponent(x: f64) -> i32 {
    ((x.to_bits() >> 52) & 0x7ff) as i32 - 1023
}

/// a / b, with b scaled by a power of two first so that |b|² neither underflows nor
/// overflows (num-complex divides by |b|² as it is).
fn cdiv(a: C64, b: C64) -> C64 {
    let m = b.re.abs().max(b.im.abs());
    if !(m > 0.0 && m.is_finite()) {
        return a / b;
    }
    let f = 2f64.powi(-exponent(m));
    (a * f) / (b * f)
}

/// U_k(1 − 2σ) and dU_k/dσ by the terminating hypergeometric series
/// U_k(1 − 2σ) = (k + 1) ₂F₁(−k, k + 2; 3/2; σ), for |k² σ| ≲ 1 (a band edge, where the
/// closed form in ϑ cancels): a dozen terms, each smaller than the last by ≈ k²|σ| / j².
fn cheb_series(k: usize, sigma: C64) -> (C64, C64) {
    let kf = k as f64;
    let (mut c, mut pw) = (1.0, C64::new(1.0, 0.0));
    let (mut sum, mut dsum) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
    let big = kf * kf * sigma.norm();
    for j in 0..k {
        let jf = j as f64;
        c *= (jf - kf) * (kf + 2.0 + jf) / ((jf + 1.5) * (jf + 1.0));
        let dterm = pw * (c * (jf + 1.0));
        pw *= sigma;
        let term = pw * c;
        sum += term;
        dsum += dterm;
        if jf > big && term.norm() <= 1e-17 * sum.norm() && dterm.norm() <= 1e-17 * dsum.norm() {
            break;
        }
    }
    (sum * (kf + 1.0), dsum * (kf + 1.0))
}

/// cot z without overflow for large |Im z|.
fn cot(z: C64) -> C64 {
    let i = C64::new(0.0, 1.0);
    if z.im >= 0.0 {
        let q = (2.0 * i * z).exp();
        i * (q + 1.0) / (q - 1.0)
    } else {
        let q = (-2.0 * i * z).exp();
        -i * (q + 1.0) / (q - 1.0)
    }
}

/// [`Section::map`]'s parts.
struct SectionMap {
    m: [[C64; 2]; 2],
    dm: [[C64; 2]; 2],
    r: C64,
    dr: C64,
    lu: C64,
}

struct Eval {
    /// D'(λ) / D(λ)
    logd: C64,
    /// D'/D is finite
    finite: bool,
    /// D(λ) is exactly zero in floating point: λ is a root to working precision
    root: bool,
}

impl Section {
    /// 1 − x, 1 + x and x' = dx/dλ at λ, with x = tr M̃ / 2 = (Q − e_ω − e_θ) / (2√δ),
    /// Q = (d_θ − λ)(d_ω − λ): each of 1 ∓ x from the entries, not from x.
    fn one_minus_plus_x(&self, lam: C64) -> (C64, C64, C64) {
        let (pw, pt) = (C64::new(self.dw, 0.0) - lam, C64::new(self.dt, 0.0) - lam);
        let q = pt * pw;
        let s2 = 2.0 * self.sd;
        // 2√δ + e_ω + e_θ is exactly 0 when e_ω = e_θ
        let omx = (C64::new(s2 + self.ew + self.et, 0.0) - q) / s2;
        let opx = (C64::new(s2 - self.ew - self.et, 0.0) + q) / s2;
        (omx, opx, -(pt + pw) / s2)
    }

    /// D'/D at λ over the whole matrix.
    fn eval(&self, t: &Tridiag, lam: C64) -> Eval {
        self.eval_with(t, lam, false)
    }

    /// [`Section::eval`]; with `powers`, cot(pϑ) inside the band comes from e^{iϑ} and its
    /// 2p-th power by repeated squaring instead of from ϑ = 2 asin(…) and a complex
    /// exponential: the same function to rounding (the error of e^{2ipϑ} grows as p·ε in both),
    /// in about a third of the time.
    fn eval_with(&self, t: &Tridiag, lam: C64, powers: bool) -> Eval {
        let n = t.dim();
        let one = C64::new(1.0, 0.0);
        let zero = C64::new(0.0, 0.0);
        let mut s = [one, zero];
        let mut ds = [zero, zero];
        for k in 0..self.a {
            let ek = if k > 0 { t.lower[k - 1] * t.upper[k - 1] } else { 0.0 };
            row(&mut s, &mut ds, C64::new(t.diag[k], 0.0) - lam, ek);
            rescale(&mut s, &mut ds);
        }
        // the section: s ← (M̃ − r I) s, the factor δ^{p/2} U_{p−1} apart (its log-derivative lu)
        let SectionMap { m, dm, r, dr, lu } = self.map(lam, powers);
        let ns = [(m[0][0] - r) * s[0] + m[0][1] * s[1], m[1][0] * s[0] + (m[1][1] - r) * s[1]];
        let nds = [
            (dm[0][0] - dr) * s[0] + dm[0][1] * s[1] + (m[0][0] - r) * ds[0] + m[0][1] * ds[1],
            dm[1][0] * s[0] + (dm[1][1] - dr) * s[1] + m[1][0] * ds[0] + (m[1][1] - r) * ds[1],
        ];
        s = ns;
        ds = nds;
        rescale(&mut s, &mut ds);
        for k in self.a + 2 * self.p..n {
            row(&mut s, &mut ds, C64::new(t.diag[k], 0.0) - lam, t.lower[k - 1] * t.upper[k - 1]);
            rescale(&mut s, &mut ds);
        }
        // D exactly zero (both parts, not a square that underflows), D' finite
        let root = s[0].re == 0.0 && s[0].im == 0.0 && ds[0].re.is_finite() && ds[0].im.is_finite();
        let logd = cdiv(ds[0], s[0]) + lu;
        Eval { logd, finite: logd.re.is_finite() && logd.im.is_finite(), root }
    }

    /// The section's transfer matrix over its p periods at λ, δ^{p/2} U_{p−1}(x) (M̃ − r I), by
    /// its parts: M̃ = M/√δ and its λ-derivative, r = U_{p−2}/U_{p−1} and its derivative, and
    /// the log-derivative of the factor δ^{p/2} U_{p−1} (`powers`: see [`Section::eval_with`]).
    fn map(&self, lam: C64, powers: bool) -> SectionMap {
        let one = C64::new(1.0, 0.0);
        let zero = C64::new(0.0, 0.0);
        let (pw, pt) = (C64::new(self.dw, 0.0) - lam, C64::new(self.dt, 0.0) - lam);
        let sd = self.sd;
        let m = [[(pt * pw - self.et) / sd, -(pt * self.ew) / sd], [pw / sd, C64::new(-self.ew / sd, 0.0)]];
        let dm = [[-(pt + pw) / sd, C64::new(self.ew / sd, 0.0)], [C64::new(-1.0 / sd, 0.0), zero]];
        let (omx, opx, dx) = self.one_minus_plus_x(lam);
        let x = one - omx;
        let p = self.p as f64;
        // sin²(ϑ/2) = (1 − x)/2 and cos²(ϑ/2) = (1 + x)/2, each from the entries directly
        let (sb, st) = (omx * 0.5, opx * 0.5);
        // |σ| p² ≤ 1, as its square where `powers` (no hypot)
        let small = |sig: C64| if powers { (sig * (p * p)).norm_sqr() <= 1.0 } else { (sig * (p * p)).norm() <= 1.0 };
        let (r, dr, lu) = if small(sb) {
            // near x = 1 (ϑ → 0): the series in (1 − x)/2
            let (u1, du1) = cheb_series(self.p - 1, sb);
            let (u0, du0) = cheb_series(self.p - 2, sb);
            let dsig = -dx * 0.5;
            let r = u0 / u1;
            (r, (du0 - r * du1) / u1 * dsig, du1 / u1 * dsig)
        } else if small(st) {
            // near x = −1 (ϑ → π): U_k(x) = (−1)^k U_k(−x), the series in (1 + x)/2
            let (u1, du1) = cheb_series(self.p - 1, st);
            let (u0, du0) = cheb_series(self.p - 2, st);
            let dsig = dx * 0.5;
            let rho = u0 / u1;
            (-rho, -(du0 - rho * du1) / u1 * dsig, du1 / u1 * dsig)
        } else {
            // sin ϑ = 2 sin(ϑ/2) cos(ϑ/2); ϑ from the half nearer its end of the band
            let (rb, rt) = (csqrt(sb), csqrt(st));
            let sin_t = rb * rt * 2.0;
            let ct = if powers {
                // e^{iϑ/2} = cos(ϑ/2) + i sin(ϑ/2) on either branch below, and e^{−iϑ/2} its
                // reciprocal: cot(pϑ) = i (q + 1)/(q − 1) with q = e^{±2ipϑ}, |q| ≤ 1
                let i = C64::new(0.0, 1.0);
                let h = rt + i * rb;
                let w = h * h;
                if w.norm_sqr() <= 1.0 {
                    let q = w.powu(2 * self.p as u32);
                    i * (q + 1.0) / (q - 1.0)
                } else {
                    let hc = rt - i * rb;
                    let q = (hc * hc).powu(2 * self.p as u32);
                    -i * (q + 1.0) / (q - 1.0)
                }
            } else {
                let th = if sb.norm() <= st.norm() {
                    rb.asin() * 2.0
                } else {
                    C64::new(std::f64::consts::PI, 0.0) - rt.asin() * 2.0
                };
                cot(th * p)
            };
            let dth = -dx / sin_t;
            let r = x - sin_t * ct;
            let dr = dx - dth * (x * ct - sin_t * p * (one + ct * ct));
            let lu = (ct * p - x / sin_t) * dth;
            (r, dr, lu)
        };
        SectionMap { m, dm, r, dr, lu }
    }

    /// λ on the band at ϑ (Im λ ≥ 0 for real ϑ) and dλ/dϑ.
    fn band(&self, th: C64) -> (C64, C64) {
        // (d_θ − λ)(d_ω − λ) = Q = 2√δ cos ϑ + e_ω + e_θ
        let s = self.dw + self.dt;
        let q = th.cos() * (2.0 * self.sd) + (self.ew + self.et);
        // d_ω d_θ − s²/4 = −(d_ω − d_θ)²/4, without the cancellation
        let w = csqrt(C64::new(-0.25 * (self.dw - self.dt) * (self.dw - self.dt), 0.0) - q);
        let i = C64::new(0.0, 1.0);
        let lam = i * w + 0.5 * s;
        let dlam = i * (th.sin() * self.sd) / w;
        (lam, dlam)
    }
}

/// All eigenvalues of `t` by the transfer form, or `None` (no long periodic section, or the
/// roots found are not the whole spectrum): see the module doc. Not sorted; conjugate pairs
/// exactly conjugate.
pub fn eigenvalues(t: &Tridiag) -> Option<Vec<C64>> {
    at_unit_scale(t, &mut [], &|u, _| eigenvalues_unit(u))
}

/// The roots with Im ≥ 0 of D(λ) = det(T − λI), one for each branch of a root locus: Newton's
/// method from `starts[i]` (a prediction from the last gains), or, if that does not converge,
/// from `alt[i]` (the root at the last gain). A real start begins a hair above the real axis,
/// so that two real roots that have met and left the axis as a pair are found as that pair.
/// The roots come back in the order of the branches, each real within 1e-12 of the matrix's
/// scale made exactly real, the complex ones in the upper half plane; `None` unless they are
/// the whole spectrum (the test of [`eigenvalues`]: n roots, counted with their conjugates,
/// each a converged Newton iterate, pairwise apart; two branches that found the same root
/// leave one missing).
pub fn continue_branches(t: &Tridiag, starts: &[C64], alt: &[C64]) -> Option<Vec<C64>> {
    if starts.len() != alt.len() {
        return None;
    }
    let mut both: Vec<C64> = starts.iter().chain(alt).copied().collect();
    at_unit_scale(t, &mut both, &|u, g| {
        let (s, a) = g.split_at(g.len() / 2);
        continued_unit(u, s, a)
    })
}

/// `solve` on `t` and `guesses` times the exact power of two that brings the matrix's largest
/// entry into [1, 2), the result scaled back: the recurrences' products e_k·D (e_k the square
/// of an entry) then stay far from subnormal and overflow whatever the units (unscaled, a copy
/// scaled by 1e-83 would lose D's digits to subnormals, and Newton would stop off the roots).
fn at_unit_scale(
    t: &Tridiag,
    guesses: &mut [C64],
    solve: &dyn Fn(&Tridiag, &[C64]) -> Option<Vec<C64>>,
) -> Option<Vec<C64>> {
    let mx = t.diag.iter().chain(&t.lower).chain(&t.upper).fold(0.0f64, |a, x| a.max(x.abs()));
    if !(mx > 0.0 && mx.is_finite()) {
        return None;
    }
    let e = exponent(mx);
    if e == 0 {
        return solve(t, guesses);
    }
    let f = 2f64.powi(-e);
    let sc = |v: &[f64]| v.iter().map(|x| x * f).collect();
    let u = Tridiag { lower: sc(&t.lower), diag: sc(&t.diag), upper: sc(&t.upper) };
    guesses.iter_mut().for_each(|z| *z *= f);
    let back = 2f64.powi(e);
    solve(&u, guesses).map(|v| v.into_iter().map(|z| z * back).collect())
}

/// [`continue_branches`] for a matrix whose largest entry is in [1, 2).
fn continued_unit(t: &Tridiag, starts: &[C64], alt: &[C64]) -> Option<Vec<C64>> {
    let sec = section(t)?;
    let n = t.dim();
    // from a nearby spectrum ≈ 3 evaluations per root are made
    let budget = std::cell::Cell::new(12 * n);
    let spend = || {
        let b = budget.get();
        budget.set(b.saturating_sub(1));
        b > 0
    };
    let scale = scale_of(t);
    let conv = 1e-14 * scale;
    let apart = 1e-9 * scale;
    let real_tol = 1e-12 * scale;
    let hair = |g: C64| if g.im == 0.0 { C64::new(g.re, 1e-7 * g.re.abs() + conv) } else { g };
    let mut roots: Vec<C64> = Vec::with_capacity(starts.len());
    for (&s, &a) in starts.iter().zip(alt) {
        let z = newton(&sec, t, conv, &spend, hair(s), None, true).or_else(|| {
            if a != s {
                newton(&sec, t, conv, &spend, hair(a), None, true)
            } else {
                None
            }
        })?;
        roots.push(upper_root(z, real_tol));
    }
    if !all_apart(&roots, apart) || !is_complete(&roots, n, apart) {
        tracing::trace!(of = n, "continued spectrum incomplete");
        return None;
    }
    Some(roots)
}

/// True if no two of `roots` are within `apart` of each other: sorted by the imaginary part,
/// in which the shaft's band is spread out (its real parts nearly coincide, so that a sort by
/// the real part would compare each root with most of the band), each compared with the ones
/// before it within `apart` in Im.
fn all_apart(roots: &[C64], apart: f64) -> bool {
    let mut v = roots.to_vec();
    v.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
    let a2 = apart * apart;
    (0..v.len())
        .all(|i| v[..i].iter().rev().take_while(|k| v[i].im - k.im <= apart).all(|k| (k - v[i]).norm_sqr() > a2))
}

/// [`eigenvalues`] for a matrix whose largest entry is in [1, 2).
fn eigenvalues_unit(t: &Tridiag) -> Option<Vec<C64>> {
    let sec = section(t)?;
    let n = t.dim();
    // Newton evaluations allowed (≈ 7 per root are made; a matrix the band's guesses do not
    // fit would otherwise spend O(n) evaluations per root before handing it to the QL)
    let budget = std::cell::Cell::new(40 * n);
    let spend = || {
        let b = budget.get();
        budget.set(b.saturating_sub(1));
        b > 0
    };
    let scale = scale_of(t);
    let conv = 1e-14 * scale;
    let apart = 1e-9 * scale;
    let real_tol = 1e-12 * scale;
    let newton = |lam: C64, found: Option<&[C64]>| newton(&sec, t, conv, &spend, lam, found, false);
    // roots with Im ≥ 0 (real ones with Im = 0)
    let mut roots: Vec<C64> = Vec::with_capacity(n / 2 + 8);
    let upper = |z: C64| upper_root(z, real_tol);
    // the band, in ϑ, from the previous root onwards
    let p = sec.p as f64;
    let mut off = 0.5;
    for j in 1..sec.p {
        let mut th = C64::new((j as f64 + off) * std::f64::consts::PI / p, 0.0);
        let mut ok = false;
        for _ in 0..30 {
            if !spend() {
                return None;
            }
            let (lam, dlam) = sec.band(th);
            let ev = sec.eval(t, lam);
            if ev.root {
                ok = true;
                break;
            }
            let step = -(ev.logd * dlam).inv();
            if !(ev.finite && step.re.is_finite() && step.im.is_finite()) {
                break;
            }
            th += step;
            if step.norm() <= 1e-10 {
                ok = true;
                break;
            }
        }
        if ok && th.re > 0.0 && th.re < std::f64::consts::PI {
            let (lam, _) = sec.band(th);
            if let Some(z) = newton(lam, None) {
                off = (th.re * p / std::f64::consts::PI - j as f64).clamp(-0.9, 0.9);
                roots.push(upper(z));
            }
        }
    }
    dedup(&mut roots, apart);
    if count(&roots) < n {
        // the others, deflated, from the short copy's eigenvalues
        let keep = sec.a + 2 * SHORT_PERIODS;
        let cut = sec.a + 2 * sec.p;
        let short = Tridiag {
            lower: t.lower[..keep - 1].iter().chain(&t.lower[cut - 1..]).copied().collect(),
            diag: t.diag[..keep].iter().chain(&t.diag[cut..]).copied().collect(),
            upper: t.upper[..keep - 1].iter().chain(&t.upper[cut - 1..]).copied().collect(),
        };
        let guesses = short.eigenvalues_ql().ok()?;
        for g in guesses.into_iter().filter(|g| g.im >= 0.0) {
            if count(&roots) >= n {
                break;
            }
            // a root of the deflated function, then confirmed (and polished) on D itself
            if let Some(z) = newton(g, Some(&roots)).and_then(|z| newton(z, None)) {
                let z = upper(z);
                if roots.iter().all(|r| (r - z).norm() > apart) {
                    roots.push(z);
                }
            }
        }
    }
    if !is_complete(&roots, n, apart) {
        tracing::debug!(
            found = count(&roots),
            of = n,
            head = sec.a,
            periods = sec.p,
            "transfer form incomplete; QL instead"
        );
        return None;
    }
    Some(with_conjugates(roots))
}

/// The eigenvalues a list of roots with Im ≥ 0 stands for (real ones once, complex ones with
/// their conjugates).
fn count(r: &[C64]) -> usize {
    r.iter().map(|z| if z.im == 0.0 { 1 } else { 2 }).sum::<usize>()
}

/// True if `roots` (Im ≥ 0, pairwise more than `apart` apart) are all n roots: a complex
/// root closer to its own conjugate than `apart` would be two roots not shown apart.
fn is_complete(roots: &[C64], n: usize, apart: f64) -> bool {
    count(roots) == n && !roots.iter().any(|z| z.im != 0.0 && 2.0 * z.im.abs() <= apart)
}

/// The spectrum of roots with Im ≥ 0: each complex one followed by its conjugate.
pub(crate) fn with_conjugates(roots: Vec<C64>) -> Vec<C64> {
    let mut out = Vec::with_capacity(2 * roots.len());
    for z in roots {
        out.push(z);
        if z.im != 0.0 {
            out.push(z.conj());
        }
    }
    out
}

/// A root as kept: the one of its pair with Im > 0, or real if within `real_tol`.
fn upper_root(z: C64, real_tol: f64) -> C64 {
    if z.im.abs() <= real_tol {
        C64::new(z.re, 0.0)
    } else if z.im < 0.0 {
        z.conj()
    } else {
        z
    }
}

/// Newton's method in λ on D (deflated by the roots `found` and their conjugates, if given)
/// from `lam` until the step is at the rounding level of λ (or stops shrinking below
/// `conv`); `None` if it does not converge or `spend` refuses another evaluation.
fn newton(
    sec: &Section,
    t: &Tridiag,
    conv: f64,
    spend: &dyn Fn() -> bool,
    mut lam: C64,
    found: Option<&[C64]>,
    powers: bool,
) -> Option<C64> {
    // sizes of steps: with `powers` their squares (no hypot; the same tests)
    let size = |z: C64| if powers { z.norm_sqr() } else { z.norm() };
    let (conv, tol) =
        if powers { (conv * conv, 16.0 * f64::EPSILON * f64::EPSILON) } else { (conv, 4.0 * f64::EPSILON) };
    let mut prev = f64::INFINITY;
    for _ in 0..60 {
        if !spend() {
            return None;
        }
        let ev = sec.eval_with(t, lam, powers);
        if ev.root && found.is_none() {
            return Some(lam);
        }
        if !ev.finite {
            return None;
        }
        let mut g = ev.logd;
        if let Some(f) = found {
            for &z in f {
                g -= (lam - z).inv();
                if z.im != 0.0 {
                    g -= (lam - z.conj()).inv();
                }
            }
        }
        let step = -g.inv();
        if !(step.re.is_finite() && step.im.is_finite()) {
            return None;
        }
        let sn = size(step);
        if powers && !sn.is_finite() {
            return None;
        }
        if prev <= conv && sn >= prev {
            return Some(lam);
        }
        lam += step;
        if sn <= tol * size(lam) {
            return Some(lam);
        }
        prev = sn;
    }
    (prev <= conv).then_some(lam)
}

/// The corner [(sI − T)⁻¹]₀₀ of the resolvent of a tridiagonal T in O(1) work at each s, for a
/// matrix with a long 2-periodic middle after its first row (as [`eigenvalues`] needs): the transfer
/// function of a system whose input and output act on its first state (the shaft's
/// P(s) = b₀ [(sI − A)⁻¹]₀₀ of (14)). The continued fraction 1/(s − t₀₀ − e₀/(s − t₁₁ − …))
/// that [`crate::model::shaft::VelocityModel::eval`] evaluates in O(n) is the ratio of two
/// determinants, det(sI − T₁:)/det(sI − T) (T₁: without the first row and column); their
/// leading minors obey the recurrence of [`eigenvalues`] and pass the section through the same
/// closed form of M^p, whose factor δ^{p/2} U_{p−1} is common to both and cancels.
#[derive(Debug, Clone)]
pub struct Corner {
    /// T times 2^{−e}, its largest entry in [1, 2).
    u: Tridiag,
    sec: Section,
    /// 2^{−e}.
    f: f64,
}

impl Corner {
    /// The evaluator of `t`'s corner, or `None` if `t` has no long periodic middle after its
    /// first row.
    pub fn new(t: &Tridiag) -> Option<Corner> {
        let mx = t.diag.iter().chain(&t.lower).chain(&t.upper).fold(0.0f64, |a, x| a.max(x.abs()));
        if !(mx > 0.0 && mx.is_finite()) {
            return None;
        }
        let f = 2f64.powi(-exponent(mx));
        let sc = |v: &[f64]| v.iter().map(|x| x * f).collect();
        let u = Tridiag { lower: sc(&t.lower), diag: sc(&t.diag), upper: sc(&t.upper) };
        let sec = section(&u)?;
        Some(Corner { u, sec, f })
    }

    /// [(sI − T)⁻¹]₀₀, or `None` where it is not finite (s at a pole, or the recurrence out of
    /// range).
    pub fn eval(&self, s: C64) -> Option<C64> {
        let (t, sec) = (&self.u, &self.sec);
        let n = t.dim();
        // (sI − T)⁻¹ = 2^{−e} (λI − U)⁻¹ with λ = 2^{−e} s
        let lam = s * self.f;
        let zero = C64::new(0.0, 0.0);
        let one = C64::new(1.0, 0.0);
        // leading minors of U − λI from row 0 (a) and from row 1 (b), as (D_k, D_{k−1})
        let mut a = [C64::new(t.diag[0], 0.0) - lam, one];
        let mut b = [one, zero];
        let step = |v: &mut [C64; 2], dk: C64, ek: f64| *v = [dk * v[0] - v[1] * ek, v[0]];
        for k in 1..sec.a {
            let (dk, ek) = (C64::new(t.diag[k], 0.0) - lam, t.lower[k - 1] * t.upper[k - 1]);
            step(&mut a, dk, ek);
            step(&mut b, dk, ek);
            rescale_both(&mut a, &mut b);
        }
        let m = sec.map(lam, true);
        let apply =
            |v: [C64; 2]| [(m.m[0][0] - m.r) * v[0] + m.m[0][1] * v[1], m.m[1][0] * v[0] + (m.m[1][1] - m.r) * v[1]];
        a = apply(a);
        b = apply(b);
        rescale_both(&mut a, &mut b);
        for k in sec.a + 2 * sec.p..n {
            let (dk, ek) = (C64::new(t.diag[k], 0.0) - lam, t.lower[k - 1] * t.upper[k - 1]);
            step(&mut a, dk, ek);
            step(&mut b, dk, ek);
            rescale_both(&mut a, &mut b);
        }
        // det(λI − U₁:)/det(λI − U) = (−1)^{n−1} D₁:/((−1)^n D)
        let v = -cdiv(b[0], a[0]) * self.f;
        (v.re.is_finite() && v.im.is_finite()).then_some(v)
    }
}

/// [`rescale`] of two recurrences by one common power of two (so that their ratio stays).
fn rescale_both(a: &mut [C64; 2], b: &mut [C64; 2]) {
    let m = a.iter().chain(b.iter()).fold(0.0f64, |acc, z| acc.max(z.re.abs()).max(z.im.abs()));
    if m.is_finite() && (m > 1e150 || (m < 1e-150 && m > 0.0)) {
        let f = 2f64.powi(-exponent(m));
        for z in a.iter_mut().chain(b.iter_mut()) {
            *z *= f;
        }
    }
}

/// Removes roots closer than `apart` to one before them (sorted by real part first).
fn dedup(roots: &mut Vec<C64>, apart: f64) {
    roots.sort_by(|a, b| a.re.total_cmp(&b.re));
    let mut keep: Vec<C64> = Vec::with_capacity(roots.len());
    for &z in roots.iter() {
        // earlier roots within `apart` in the real part are at the end of `keep`
        let dup = keep.iter().rev().take_while(|k| z.re - k.re <= apart).any(|k| (k - z).norm() <= apart);
        if !dup {
            keep.push(z);
        }
    }
    *roots = keep;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shaft-like loop: a head, p periods, a tail; every entry times `scale`.
    fn shaft_like(p: usize, scale: f64) -> Tridiag {
        let c = 4.4e4;
        let r0 = 0.05;
        let mut diag = vec![-3.0, -1.5, -40.0, 0.0];
        let mut lower = vec![2.0, -5.0, -1.0];
        let mut upper = vec![-1.0, 3.0, 2.0 * 0.02 * c];
        for _ in 0..p {
            diag.extend_from_slice(&[-r0, 0.0]);
            lower.extend_from_slice(&[-c, -1.0]);
            upper.extend_from_slice(&[1.0, c]);
        }
        diag.push(-r0 - 7.0);
        lower.push(-2.0 * 0.03 * c);
        upper.push(1.0);
        let sc = |v: Vec<f64>| v.into_iter().map(|x| x * scale).collect();
        Tridiag { lower: sc(lower), diag: sc(diag), upper: sc(upper) }
    }

    /// Max over the QL's eigenvalues of the distance to their own partner among `tr`, relative
    /// to max(|λ|, `floor`).
    fn worst_rel(tr: Vec<C64>, ql: &[C64], floor: f64) -> f64 {
        let mut tr = super::super::tridiag::conjugate_pairs(tr);
        ql.iter()
            .map(|q| {
                let (j, d) =
                    tr.iter().enumerate().map(|(j, z)| (j, (z - q).norm())).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
                tr.swap_remove(j);
                d / q.norm().max(floor)
            })
            .fold(0.0, f64::max)
    }

    /// The transfer form finds the QL's spectrum of a shaft-like loop: a head, a long
    /// periodic section, a tail.
    #[test]
    fn the_transfer_form_finds_the_ql_spectrum() {
        for &p in &[20usize, 60, 150] {
            let t = shaft_like(p, 1.0);
            let ql = t.eigenvalues_ql().unwrap();
            let tr = eigenvalues(&t).expect("the transfer form");
            assert_eq!(tr.len(), ql.len());
            let worst = worst_rel(tr, &ql, 1.0);
            assert!(worst < 1e-9, "p = {p}: worst relative difference {worst:e}");
        }
    }

    /// A matrix scaled by 10^e has the spectrum scaled by 10^e, over e = −150 … 150. The range
    /// covers the two ways the scale can break the transfer form: D's leading minor at a band
    /// point below 1e-162, whose |D|² would underflow to zero and pass for an exact root
    /// (p = 16, e = −36.192); and, below e ≈ −80.5, recurrence products that go subnormal, so
    /// that Newton stops off the roots (p = 17 … 70, e = −80.6 … −83.1). The matrix is first
    /// brought to unit scale by a power of two, the recurrence is rescaled by powers of two on
    /// its largest part, D'/D divides without squaring: every copy gets its spectrum.
    #[test]
    fn a_scaled_copy_has_the_scaled_spectrum() {
        let (mut some, mut all) = (0, 0);
        for &p in &[16usize, 17, 40] {
            let base = shaft_like(p, 1.0).eigenvalues_ql().unwrap();
            let grid = (0..411).map(|i| -150.0 + 0.731 * i as f64);
            for e in grid.chain([-36.192, -83.0779, -82.6363]) {
                let f = 10f64.powf(e);
                let t = shaft_like(p, f);
                if let Some(tr) = eigenvalues(&t) {
                    let want: Vec<C64> = base.iter().map(|z| z * f).collect();
                    // relative to the matrix's own scale (≈ 420·f here)
                    let w = worst_rel(tr, &want, 420.0 * f);
                    assert!(w < 1e-10, "p = {p}, scale 1e{e}: {w:e}");
                    some += 1;
                }
                all += 1;
            }
        }
        assert_eq!(some, all, "{} of {all} scaled copies went to the QL", all - some);
    }
}

#[cfg(test)]
mod model_tests {
    use super::*;
    use crate::model::shaft::Shaft;
    use crate::scenario::{PlantParams, Scenario};

    /// Max over the eigenvalues of `want` of the distance to their own partner in `got`
    /// (matched one to one, nearest first), over the matrix's scale.
    fn worst(got: &[C64], want: &[C64], scale: f64) -> f64 {
        let mut got = got.to_vec();
        want.iter()
            .map(|q| {
                let (j, d) = got
                    .iter()
                    .enumerate()
                    .map(|(j, z)| (j, (z - q).norm()))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                got.swap_remove(j);
                d / scale
            })
            .fold(0.0, f64::max)
    }

    /// The eigenvalues of the balanced dense copy (D⁻¹ T D with |lower| = |upper|) by
    /// nalgebra's Schur decomposition: the reference, independent of both tridiagonal methods.
    fn dense_reference(t: &Tridiag) -> Vec<C64> {
        let n = t.dim();
        let mut dsc = vec![1.0; n];
        for i in 0..n - 1 {
            dsc[i + 1] = dsc[i] * (t.lower[i].abs() / t.upper[i].abs()).sqrt();
        }
        let mut m = t.to_dense();
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] *= dsc[j] / dsc[i];
            }
        }
        crate::linear::tridiag::dense_eigenvalues(&m).unwrap()
    }

    /// Scenario 1 and its PFC in the tridiagonal form, with the gain sign.
    fn scenario1() -> (Scenario, (crate::linear::statespace::TridiagSiso, f64)) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join("scenario1-tracking.toml");
        let sc = Scenario::from_file(&path).unwrap();
        let f = match crate::sim::controller_for(&sc).unwrap() {
            crate::sim::closed_loop::Controller::Pfc { f, sign, .. } => (f.tridiagonal_form().unwrap(), sign),
            _ => panic!("scenario 1 is a PFC loop"),
        };
        (sc, f)
    }

    /// The shaft's own matrices and the closed loops of the bundled controllers (PI, and the
    /// PFC of scenario 1 at gains below, at and above the spillover bound), over end inertias,
    /// damping, friction slopes (the design's −75 and the operating point's positive ones) and
    /// grids (336 matrices): the transfer form always finds the whole spectrum (it never leaves
    /// it to the QL here), within 1e-12 of the matrix's scale (‖T‖-like) of a dense Schur
    /// decomposition of the balanced matrix; measured 5.8e-14. The QL, measured the same way,
    /// is within 5.3e-11 (on the PI loop with k_P = 2e5 of `pi-kp2e5` at its end state it puts
    /// the slowest mode, −1.5535306e-3 + 0.5853466i, 3.7e-10 off).
    #[test]
    fn the_transfer_form_finds_every_loop_spectrum() {
        let (_, f) = scenario1();
        let (mut tr_worst, mut ql_worst, mut cases) = (0.0f64, 0.0f64, 0);
        for &n in &[20usize, 57, 100] {
            for &(j1, j2, gamma) in &[(1.0, 1.0, 1.0), (0.3, 2.0, 1.0), (2.5, 0.4, 0.2), (1.0, 1.0, 5.0)] {
                let d = PlantParams::default();
                let p = PlantParams { n, j1: d.j1 * j1, j2: d.j2 * j2, gamma: d.gamma * gamma, ..d };
                let sh = Shaft::new(&p);
                for &slope in &[-75.0, 0.0, 3.78, 50.0] {
                    let plant = sh.velocity_realization(slope);
                    let mut mats = vec![plant.a.clone(), plant.a.without_first()];
                    mats.push(crate::analysis::pi_closed_loop(&plant, 405.0, 0.8));
                    mats.push(crate::analysis::pi_closed_loop(&plant, 2e5, 0.8));
                    for &k in &[1e3, 1.5e4, 1.2e5] {
                        mats.push(crate::analysis::pfc_closed_loop(&plant, &f.0, f.1, k).unwrap());
                    }
                    for t in &mats {
                        let got = eigenvalues(t).unwrap_or_else(|| {
                            panic!("n = {n}, J {j1}/{j2}, γ ×{gamma}, slope {slope}: no spectrum ({} states)", t.dim())
                        });
                        assert_eq!(got.len(), t.dim());
                        let want = dense_reference(t);
                        let sc = scale_of(t);
                        tr_worst = tr_worst.max(worst(&got, &want, sc));
                        ql_worst = ql_worst.max(worst(&t.eigenvalues_ql().unwrap(), &want, sc));
                        cases += 1;
                    }
                }
            }
        }
        eprintln!("{cases} matrices: transfer form within {tr_worst:e}, QL within {ql_worst:e} of the scale");
        assert!(tr_worst < 1e-12, "transfer form: {tr_worst:e}");
    }

    /// On fine grids (n = 1 000 and 2 000, the largest the scenario checks admit) the band
    /// ends need the series of U_k (the recurrence of U_k loses too much there, which would
    /// leave the spectrum to the QL): the transfer form still finds every spectrum of
    /// scenario 1's loop, at the handover's gain and the settled one, and agrees with the QL
    /// within 1e-10 of the scale (the QL's own error, measured above, is up to 5e-11).
    #[test]
    fn fine_grids_keep_the_transfer_form() {
        let (sc, f) = scenario1();
        for &n in &[1000usize, 2000] {
            let sh = Shaft::new(&PlantParams { n, ..sc.plant.clone() });
            for &(slope, k) in &[(-75.0, 8010.0), (0.0, 8010.0), (5.0, 15255.0)] {
                let t = crate::analysis::pfc_closed_loop(&sh.velocity_realization(slope), &f.0, f.1, k).unwrap();
                let got = eigenvalues(&t).unwrap_or_else(|| panic!("n = {n}, slope {slope}, k = {k}: no spectrum"));
                let w = worst(&got, &t.eigenvalues_ql().unwrap(), scale_of(&t));
                assert!(w < 1e-10, "n = {n}, slope {slope}, k = {k}: {w:e} of the scale from the QL");
            }
        }
    }
}

#[cfg(test)]
mod continuation_tests {
    use super::*;
    use crate::model::shaft::Shaft;
    use crate::scenario::{PlantParams, Scenario};

    fn pfc_loop(
        n: usize,
        slope: f64,
    ) -> (crate::model::shaft::VelocityModel, crate::linear::statespace::TridiagSiso, f64) {
        let sc = Scenario { plant: PlantParams { n, ..PlantParams::default() }, ..Scenario::paper() };
        let core = crate::analysis::core(&sc).unwrap();
        let d = core.design.as_ref().unwrap();
        let f = crate::analysis::pfc_statespace(&d.pfc).unwrap().tridiagonal_form().unwrap();
        (Shaft::new(&sc.plant).velocity_realization(slope), f, d.aspr_reduced.feedback_sign())
    }

    /// The corner of the resolvent through the closed form equals the continued fraction of
    /// [`crate::model::shaft::VelocityModel::eval`] on the imaginary axis (below, inside and
    /// above the band) and off it, at n = 20, 100 and 2000, within 1e-10 relative (measured
    /// 8.5e-13, 6.0e-12 and 2.1e-11; the largest next to a zero of P, where |P| is small and
    /// the closed form loses digits: a dense LU solve there sides with the continued fraction
    /// to 2e-13).
    #[test]
    fn the_corner_is_the_continued_fraction() {
        for &n in &[20usize, 100, 2000] {
            let (plant, _, _) = pfc_loop(n, -75.0);
            let corner = Corner::new(&plant.a).expect("a periodic middle");
            let mut worst = 0.0f64;
            for i in 0..400 {
                let w = 10f64.powf(-3.0 + 9.0 * i as f64 / 399.0);
                for s in [C64::new(0.0, w), C64::new(-0.3 * w, w), C64::new(0.02 * w, -0.5 * w)] {
                    let want = plant.eval(s).unwrap();
                    let got = corner.eval(s).unwrap() * plant.b0;
                    worst = worst.max((got - want).norm() / want.norm());
                }
            }
            eprintln!("n = {n}: corner within {worst:.1e} of the continued fraction");
            assert!(worst < 1e-10, "n = {n}: {worst:e}");
        }
    }

    /// Branches that find the same root leave the set incomplete: `None`, not a spectrum with
    /// a root twice and one missing.
    #[test]
    fn two_branches_on_one_root_are_refused() {
        let (plant, f, sign) = pfc_loop(100, -75.0);
        let t = crate::analysis::pfc_closed_loop(&plant, &f, sign, 1e4).unwrap();
        let v: Vec<C64> = t.eigenvalues().unwrap().into_iter().filter(|z| z.im >= 0.0).collect();
        assert!(continue_branches(&t, &v, &v).is_some(), "the spectrum itself continues");
        let mut twice = v.clone();
        let j = twice.iter().position(|z| z.im > 1.0).unwrap();
        twice[j + 1] = twice[j];
        assert!(continue_branches(&t, &twice, &twice).is_none());
        // the alternative start is only tried where the first does not converge: this one
        // converges, to the other branch's root
        assert!(continue_branches(&t, &twice, &v).is_none());
    }

    /// Along a root locus ([`crate::linear::locus::Tracker`]) every spectrum is the one the
    /// transfer form finds afresh, within 1e-12 of the matrix's scale, over 4 decades of gain
    /// at 8 per decade, at n = 100 and 400; and most are continued.
    #[test]
    fn the_tracked_spectra_are_the_fresh_ones() {
        for &n in &[100usize, 400] {
            let (plant, f, sign) = pfc_loop(n, -75.0);
            let mut tr = crate::linear::locus::Tracker::new();
            for i in 0..=32 {
                let k = 10f64.powf(2.0 + i as f64 / 8.0);
                let t = crate::analysis::pfc_closed_loop(&plant, &f, sign, k).unwrap();
                let got = tr.spectrum(k, &t).unwrap();
                let want = t.eigenvalues().unwrap();
                assert_eq!(got.len(), want.len());
                let sc = scale_of(&t);
                let near = |z: &C64, set: &[C64]| set.iter().map(|w| (w - z).norm()).fold(f64::INFINITY, f64::min);
                let e =
                    got.iter().map(|z| near(z, &want)).chain(want.iter().map(|z| near(z, &got))).fold(0.0, f64::max)
                        / sc;
                assert!(e < 1e-12, "n = {n}, k = {k:e}: {e:e} of the scale");
            }
            let c = tr.counts;
            assert_eq!(c.total(), 33);
            assert!(c.continued >= 28 && c.dense == 0 && c.ql == 0, "n = {n}: {c:?}");
        }
    }
}
