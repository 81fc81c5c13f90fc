//! Exponential integration of the closed loop in its modal basis (the default `sim.method`).
//!
//! Between two changes of the adaptive gain the loop of §5 is linear except for one scalar
//! term: the friction torque (4) at the load end. With k frozen (λ-tracking (27) does not move
//! k while |e| ≤ λ) and the friction linearized at a reference slope s_ref, the loop in the
//! coordinates ξ (the PFC's tridiagonal form of [`crate::linear::statespace::TridiagSiso`],
//! then the shaft) reads
//!
//! ξ̇ = T ξ + b_u (y_r(t) − r − noise + r) + b₀ τ_d1 e_ω₀ + b_L τ_d2 e_ωL − b_L ψ(ω_L),
//! ψ(ω) = τ_fr(ω) − s_ref ω,
//!
//! with T tridiagonal (the closed loop of [`crate::analysis::pfc_closed_loop`] at the current
//! k) and y_r(t) = r + (y_r(t₀) − r) e^{−(t − t₀)/T_p} the precompensator (28), which is
//! driven by r alone and so is known in closed form. In the eigenbasis of T (z = Wᵀ ξ,
//! ξ = V z; eigenvalues O(n) by [`Tridiag::eigenvalues`] (the transfer form of
//! [`crate::linear::periodic`]), eigenvectors by inverse iteration,
//! O(n) each) every mode evolves on its own, and one step of length h is
//!
//! z(t₀ + τ) = e^{λτ} z(t₀) + τ φ₁(λτ) g + ∫₀^τ e^{λ(τ−σ)} (b_u (y_r − r) + β ψ(σ)) dσ,
//!
//! exact for the linear part whatever h: the lightly damped and the slowly growing shaft modes
//! keep their frequency and growth rate, and the fast ones cost nothing. Only ψ(t) is
//! approximated: by its interpolation polynomial at the S = 5 Lobatto points of the step
//! (exponential collocation; ψ at the four new points solves a Newton iteration, because ω_L
//! at the stage points is affine in them; for PFC the gain mismatch μ and k join it, 12
//! unknowns), integrated exactly against e^{λ(τ−σ)} with the φ-functions. The local error is
//! estimated from the polynomial's leading (quartic) coefficient, what one degree less would
//! have missed, as the speed change b_L ∫ δψ dt it causes at the load, measured with
//! `rtol`/`atol`. (Five points rather than four cost about 40 % more work per step and take
//! about half the steps; the steps and the time are measured by
//! `pfclab bench --sim scenarios/scenario1-long.toml`.)
//!
//! Steps land on the output and field grids. A step that starts on the signal grid may span
//! 2^p signal intervals (up to `max_step`, never past a field frame or a breakpoint): the
//! samples inside it come from the same collocation polynomials of ψ, μ and k̇, integrated to
//! those points exactly as to the stage points (dense output, O(n) per sample, no extra
//! friction evaluation). The field frames are kept as modal coordinates and made in batches by
//! one matrix product each. The step coefficients (O(n) complex numbers per step length) are
//! reused from a small cache. The gain k is one of the collocated unknowns, so a modal step
//! follows λ-tracking too; the basis stays that of the decomposition while κ(k) is within
//! [`DRIFT_LIMIT`] of it. An adaptive loop starts in Rodas4 ([`super::rodas4::Rodas4`]: a
//! step of r at t = 0 moves the gain almost at once) and hands over to the modal method once
//! |e| ≤ λ has held for a short time; Rodas4 takes over again when the gain moves beyond
//! [`DRIFT_LIMIT`] soon after a decomposition, or when a decomposition is refused. Once the gain has held far
//! from the decomposition's ([`SETTLE_DRIFT`]) and the rest of the run is long enough to pay
//! for it ([`settle_cost`]), a decomposition at the settled gain takes over: the mismatch μ is
//! then zero and the steps are set by the friction term alone.
//!
//! The decomposition is O(n²) (n inverse iterations of O(n), four at a time; the eigenvalues
//! O(n), or O(n²) where the QL is needed); a field
//! frame is points × 2K (`sim.field_nodes` points, O(n)); everything per step is O(n).

// Index loops over parallel arrays (modes, stages, rows) read like the formulas they
// implement; iterator chains over three or four of them would not.
#![allow(clippy::needless_range_loop)]

use super::closed_loop::{ClosedLoop, Controller, LoopOutputs};
use super::signals::Inputs;
use crate::linear::tridiag::{TriLu, Tridiag, C64};
use nalgebra::DMatrix;

/// The Lobatto points of a step (fractions of h): 0, (1 ∓ √(3/7))/2, 1/2, 1.
pub const NODES: [f64; 5] = [0.0, 0.172_673_164_646_011_4, 0.5, 0.827_326_835_353_988_6, 1.0];
const S: usize = NODES.len();
/// Stage rows: three outputs at each of the S − 1 new points.
const NR: usize = 3 * (S - 1);
/// Output rows evaluated at the stage points: ω₀, ω_L and the controller row
/// (PFC: the last state of F's tridiagonal form; PI: the integrator).
const R0: usize = 0;
/// Signal intervals one modal step spans at most (a power of two).
const MAX_SUB: usize = 64;
/// Inputs of the end-state update: (r − noise), (y_r − r), ψ_i, μ_i, τ_d1, τ_d2.
const UPD: usize = 4 + 2 * S;
/// How far κ(k) may move from the decomposition's κ_ref (relative) before the loop needs a new
/// decomposition (or Rodas4). The mismatch μ = (κ(k) − κ_ref)·w is collocated with ψ, so this
/// is a matter of cost, not of accuracy (the error test sees μ's leading term): a smaller
/// limit makes more decompositions, and on scenario 1 (n = 100, rtol 1e-6) a larger one than
/// 1 makes no fewer. The decompositions and the error of φ̇₀ are measured by
/// `pfclab bench --methods`.
pub const DRIFT_LIMIT: f64 = 1.0;
/// A decomposition made while the gain still adapts serves at a κ_ref that the gain leaves
/// behind (scenario 1: k = 8 010 at the handover, t = 0.30 s, then 15 255 from t = 3.94 s on,
/// κ 0.905 away). The mismatch μ = (κ(k) − κ_ref)·w then carries the loop's ripple, and its
/// collocation sets the step: its error term is 10 to 100 times the friction's (n = 100,
/// rtol 1e-6, 0.01–0.02 s steps to the end). Once k has held for [`SETTLE_HOLD`] and κ is more
/// than this far from κ_ref, a new decomposition at the settled k makes μ ≡ 0, if it pays
/// (see [`settle_cost`]). Smaller moves of the gain save fewer steps: a smaller threshold
/// makes more decompositions for less saving each, a larger one leaves the run longer on a
/// drifted basis. The work (steps, and decompositions counted in steps) over the 400 s of
/// `scenarios/scenario1-long.toml` at n = 50, 100 and 200 is measured by
/// `PFCLAB_DEBUG_MODAL=1 pfclab bench --sim scenarios/scenario1-long.toml --n 50,100,200`
/// (the steps, and the decompositions it prints).
pub const SETTLE_DRIFT: f64 = 0.5;
/// How long k must have held \[s\] before a decomposition is made for it.
pub const SETTLE_HOLD: f64 = 1.0;
/// What a decomposition costs, counted in modal steps, for the decision to make one once the
/// gain has settled: it is made when half the steps expected to the end at the current rate
/// (a settled basis about halves the rate on scenario 1) exceed this. A step is O(dim), a
/// decomposition O(dim) + O(dim²) (the QL and the eigenvectors), so the cost is a + b·dim
/// steps per state, fitted to the time of a decomposition and of a step at n = 100 and 400
/// (`PFCLAB_DEBUG_MODAL=1 RAYON_NUM_THREADS=1 taskset -c 0 pfclab bench --sim`, scenario 1;
/// it predicts n = 200, which is not fitted). A count, not a timing: the same run makes the
/// same decompositions on any machine. The fit counts the QL's eigenvalues; with those of
/// [`crate::linear::periodic`] a decomposition costs less, but a cost fitted to them gives
/// n = 200 a settled basis too and no shorter run, as the longer steps carry more output
/// samples each (`PFCLAB_DEBUG_MODAL=1 pfclab bench --sim paper --reps 5`).
pub fn settle_cost(dim: usize) -> f64 {
    let d = dim as f64;
    d * (3.5 + 0.0097 * d)
}
const RL: usize = 1;
const RC: usize = 2;

/// Why a modal step was not taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refusal {
    /// The gain has moved so far from the one of the decomposition (κ by more than [`DRIFT_LIMIT`])
    /// that the loop needs a new one (or Rodas4).
    Adapting,
    /// The error estimate is too large; retry with the given shorter step.
    Shorter(f64),
}

/// The response at one point θh inside a step, as the stage points have it: the free response
/// rows, the input and ψ/μ scalars, the precompensator factor and the quadrature of k̇.
struct Point {
    /// wt · row · e^{λθh} per row, per mode
    rows: [Vec<C64>; 3],
    /// responses to (r − noise), τ_d1, τ_d2, (y_r − r)
    inputs: [[f64; 3]; 4],
    /// responses to ψ_i and μ_i (the Lagrange basis of the step)
    q: [[f64; S]; 3],
    qm: [[f64; S]; 3],
    /// e^{−θh / T_p}
    ey: f64,
    /// ∫₀^θ ℓ_j: k(θh) = k₀ + h Σ_j quad_j k̇_j
    quad: [f64; S],
}

/// Output samples inside a step (the signal grid points a long step spans): the response at
/// θ_m = m / sub, m = 1 … sub − 1.
struct Dense {
    /// mode-major and split, ra/rb[j·3(sub−1) + 3(m−1) + r] = Re/Im of the row
    ra: Vec<f64>,
    rb: Vec<f64>,
    pts: Vec<Point>,
}

/// One output sample inside a step: the outputs (ω₀, ω_L, controller row), y_r − r and k.
#[derive(Debug, Clone, Copy)]
struct Sample {
    out: [f64; 3],
    ya: f64,
    k: f64,
}

/// Coefficients of one step length (and T_p, and the number of signal intervals it spans).
struct Coeffs {
    key: (u64, u64, usize),
    dense: Dense,
    /// e^{λh}, real and imaginary parts
    e1r: Vec<f64>,
    e1i: Vec<f64>,
    /// the end state's responses to the step's inputs, one row [Re; Im] (2K) per input in the
    /// order (r − noise), (y_r − r), ψ_0…ψ_{S−1}, μ_0…μ_{S−1}, τ_d1, τ_d2 ([`UPD`] rows)
    upd: Vec<f64>,
    /// wt · row · e^{λ c_k h} for stage k and row r, mode-major and split: ra/rb[j·NR + 3k + r] = Re/Im of re[k][r][j]
    ra: Vec<f64>,
    rb: Vec<f64>,
    /// stage scalars: responses to (r − noise), τ_d1, τ_d2, (y_r − r) and ψ_i
    sbu: Vec<[f64; 3]>,
    sd1: Vec<[f64; 3]>,
    sd2: Vec<[f64; 3]>,
    sy: Vec<[f64; 3]>,
    q: Vec<[[f64; S]; 3]>,
    qm: Vec<[[f64; S]; 3]>,
    /// e^{−c_k h / T_p}
    ey: Vec<f64>,
}

/// The controller in the modal loop.
#[derive(Debug, Clone)]
enum Ctl {
    /// PFC with the frozen gain k: u = κ (y_r − y − c x_F), κ = sign·k / (1 + sign·k·d).
    Pfc {
        kappa: f64,
        sign: f64,
        d: f64,
        cscale: f64,
        lambda: f64,
        vf: DMatrix<f64>,
        wf: DMatrix<f64>,
    },
    /// PI (16).
    Pi {
        kp: f64,
        ti: f64,
    },
    None,
}

/// Why [`Modal::new`] made no decomposition.
#[derive(Debug, Clone)]
pub struct NoBasis {
    pub reason: String,
    /// The loop never has one (a PFC without a tridiagonal form): no point in trying again.
    /// Otherwise the failure belongs to this gain and friction slope (a nearly defective
    /// eigenvalue, say), and a later state may do.
    pub permanent: bool,
}

impl NoBasis {
    fn never(reason: String) -> Self {
        NoBasis { reason, permanent: true }
    }
    fn here(reason: String) -> Self {
        NoBasis { reason, permanent: false }
    }
}

/// How well the modal basis must reproduce a state (the probe of [`Modal::new`], relative):
/// a tenth of the local tolerance (the eigenvalues, and so the growth rates, come from the QL
/// whatever this is); never looser than 1e-6, which still catches a missing or doubled mode
/// (an error of order 1). The error a basis adds to a run can be many times its probe error,
/// hence a tenth of rtol rather than rtol itself; the error of a modal run against Rodas4 at
/// rtol 1e-10 is measured by `pfclab bench --methods`. With two inverse-iteration solves per
/// eigenvector (`MIN_SOLVES`) the bases reproduce the probe to 1e-14 … 4e-13, and no
/// decomposition of the bundled scenarios is refused down to rtol 1e-8.
pub fn basis_tolerance(rtol: f64) -> f64 {
    tolerance_override().unwrap_or((0.1 * rtol).clamp(1e-13, 1e-6))
}

/// The left eigenvectors w_j, scaled to w_jᵀ v_j = 1.
enum Left {
    /// w_j = diag(row) v_j · sinv_j: for a balanced T (|lower| = |upper| after the diagonal
    /// similarity D, the closed loops of λ-tracking and PI), where w'_j = S v'_j (S the
    /// signature), row = S D⁻² and sinv_j = 1 / (v'_jᵀ S v'_j); K × dim values not stored.
    Scaled { row: Vec<f64>, sinv: Vec<C64> },
    /// mode-major (K × dim), from their own inverse iterations
    Full(Vec<C64>),
}

/// The closed loop's modal decomposition at one gain and reference slope, with the state of
/// a run in modal coordinates.
pub struct Modal {
    ctl: Ctl,
    /// controller states in ξ before the shaft
    nf: usize,
    /// dimension of ξ
    dim: usize,
    n: usize,
    bl: f64,
    s_ref: f64,
    lam: Vec<C64>,
    wt: Vec<f64>,
    /// right eigenvectors, mode-major (K × dim)
    v: Vec<C64>,
    /// left eigenvectors scaled to wᵀ v = 1
    left: Left,
    bu: Vec<C64>,
    /// wᵀ b̂: the modal input of u itself (b_u = κ_ref b̂)
    bh: Vec<C64>,
    d1: Vec<C64>,
    d2: Vec<C64>,
    rows: [Vec<C64>; 3],
    /// Lobatto IIIA quadrature: A\[s\][j] = ∫₀^{c_s} ℓ_j
    quad: [[f64; S]; S],
    /// wt · max over shaft nodes of |v|: a cheap bound of the node speeds
    vmax: Vec<f64>,
    /// the field rows of a run's [`super::FieldGrid`] points ([`Modal::field_rows`]), made
    /// at its first frames (the grid stays for the run)
    vf_points: std::cell::OnceCell<(super::FieldGrid, DMatrix<f64>)>,
    lagrange: [[f64; S]; S],
    err_weight: f64,
    cache: Vec<Coeffs>,
    cache_next: usize,
    /// modal coordinates of the run's state, real and imaginary parts apart (the step's loops
    /// over the modes are then plain real vector operations)
    zr: Vec<f64>,
    zi: Vec<f64>,
    /// y_r − r at the current time (PFC)
    pub ya: f64,
    /// ψ at the current time
    psi0: f64,
    /// the gain now (PFC) and μ = (κ(k) − κ_ref)·w, the part of u that T does not hold
    pub kcur: f64,
    mu0: f64,
    /// outputs (ω₀, ω_L, controller row) at the current time
    pub out: [f64; 3],
    /// Coefficient sets (step lengths) built for this decomposition.
    pub coeff_builds: usize,
    /// the samples inside the last step (see [`Modal::step`])
    dense: Vec<Sample>,
    /// the last step's length and ψ, μ at its Lobatto points (the next step's first guess)
    prev: Option<(f64, [f64; S], [f64; S])>,
}

fn phis(z: C64) -> [C64; S + 1] {
    // φ_0 … φ_S; Taylor series for small |z| (no cancellation), recurrence otherwise
    let mut out = [C64::new(0.0, 0.0); S + 1];
    if z.norm_sqr() < 1.0 {
        // φ_S = Σ_j z^j / (j + S)!, then φ_k = z φ_{k+1} + 1/k! downwards (stable for |z| < 1:
        // each step multiplies the error by |z|)
        let mut term = C64::new(1.0 / fact(S), 0.0);
        let mut sum = term;
        for j in 1..20 {
            term = term * z / (j + S) as f64;
            sum += term;
        }
        out[S] = sum;
        for k in (0..S).rev() {
            out[k] = z * out[k + 1] + 1.0 / fact(k);
        }
    } else {
        out[0] = z.exp();
        for k in 0..S {
            out[k + 1] = (out[k] - 1.0 / fact(k)) / z;
        }
    }
    out
}

/// P_i(λ, τ) = Σ_q L[i][q] (τ/h)^q τ q! φ_{q+1}(λτ) (the response at τ to the i-th Lagrange
/// basis polynomial of a step of length h), with e^{λτ} and τ φ₁(λτ).
fn pcoef(l: &[[f64; S]; S], lam: C64, tau: f64, h: f64) -> ([C64; S], C64, C64) {
    let ph = phis(lam * tau);
    let mut m = [C64::new(0.0, 0.0); S];
    let mut r = 1.0;
    for (q, mq) in m.iter_mut().enumerate() {
        *mq = ph[q + 1] * (r * tau * fact(q));
        r *= tau / h;
    }
    let mut p = [C64::new(0.0, 0.0); S];
    for i in 0..S {
        p[i] = (0..S).map(|q| m[q] * l[i][q]).sum();
    }
    (p, ph[0], ph[1] * tau)
}

fn fact(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

/// ∫₀^τ e^{λ(τ−σ)} e^{μσ} dσ.
fn exp_input(lam: C64, mu: f64, tau: f64) -> C64 {
    let d = (C64::new(mu, 0.0) - lam) * tau;
    if d.norm() < 1.0 {
        (lam * tau).exp() * tau * phis(d)[1]
    } else {
        (C64::new(mu * tau, 0.0).exp() - (lam * tau).exp()) / (C64::new(mu, 0.0) - lam)
    }
}

fn lagrange_coefficients() -> [[f64; S]; S] {
    // ℓ_i(x) = Π_{j≠i} (x − c_j)/(c_i − c_j) in monomials, lowest power first
    let mut l = [[0.0; S]; S];
    for (i, li) in l.iter_mut().enumerate() {
        let mut p = vec![1.0];
        let mut scale = 1.0;
        for (j, &cj) in NODES.iter().enumerate() {
            if j == i {
                continue;
            }
            let mut q = vec![0.0; p.len() + 1];
            for (k, &a) in p.iter().enumerate() {
                q[k + 1] += a;
                q[k] -= cj * a;
            }
            p = q;
            scale *= NODES[i] - cj;
        }
        for k in 0..S {
            li[k] = p[k] / scale;
        }
    }
    l
}

fn dotc(a: &[C64], b: &[C64]) -> C64 {
    a.iter().zip(b).fold(C64::new(0.0, 0.0), |s, (x, y)| s + x * y)
}

fn l1(z: C64) -> f64 {
    z.re.abs() + z.im.abs()
}

/// Eigenvector of a tridiagonal matrix (given by its diagonals) for the eigenvalue lam, by
/// inverse iteration with a shift 1e-13·‖T‖ off lam ([`TriLu`], O(m) per solve); `None` if
/// the residual stays above 1e-9·‖T‖ (or the shifted matrix is exactly singular).
fn eigvec(lower: &[f64], diag: &[f64], upper: &[f64], lam: C64, norm: f64) -> Option<Vec<C64>> {
    let m = diag.len();
    if m == 0 {
        return None;
    }
    let shift = lam + C64::new(1e-13 * norm, 1e-13 * norm);
    let lu = TriLu::factor(
        lower.iter().map(|&x| C64::new(x, 0.0)).collect(),
        diag.iter().map(|&x| C64::new(x, 0.0) - shift).collect(),
        upper.iter().map(|&x| C64::new(x, 0.0)).collect(),
    )
    .ok()?;
    let solve = |b: &mut [C64]| lu.solve_in_place(b);
    let mut v: Vec<C64> = (0..m).map(|i| C64::new(1.0 + 0.1 * (i as f64 * 0.7).sin(), 0.0)).collect();
    for it in 0..4 {
        solve(&mut v);
        let mx = v.iter().fold(0.0f64, |a, x| a.max(l1(*x)));
        if !(mx > 0.0 && mx.is_finite()) {
            return None;
        }
        let inv = 1.0 / mx;
        for x in v.iter_mut() {
            *x *= inv;
        }
        // residual ‖T v − λ v‖, from the second solve on (`MIN_SOLVES`)
        if it + 1 >= MIN_SOLVES && residual(lower, diag, upper, lam, &v) <= 1e-9 * norm {
            return Some(v);
        }
    }
    None
}

/// The residual max_i |(T v − λ v)_i| (in |re| + |im|) of a tridiagonal T.
fn residual(lower: &[f64], diag: &[f64], upper: &[f64], lam: C64, v: &[C64]) -> f64 {
    let m = diag.len();
    let mut res = 0.0f64;
    for i in 0..m {
        let mut r = (C64::new(diag[i], 0.0) - lam) * v[i];
        if i > 0 {
            r += lower[i - 1] * v[i - 1];
        }
        if i + 1 < m {
            r += upper[i] * v[i + 1];
        }
        res = res.max(l1(r));
    }
    res
}

/// Interleaved inverse iterations.
const LANES: usize = 4;

/// Inverse-iteration solves before a vector's residual is tested. One solve from the fixed
/// start vector already meets the residual test (1e-9·‖T‖) for almost every eigenvalue, but
/// leaves the other modes' components at up to ≈ residual / gap, worst at the load-end
/// speed: too coarse for the probe of [`basis_tolerance`] at rtol 1e-8 (scenario 1,
/// n = 100 … 400), where a refused basis leaves the run to Rodas4. A second solve squares
/// that contamination away (the bases then reproduce a probe state to 1e-14 … 4e-13), for
/// one more O(n) solve per mode.
const MIN_SOLVES: usize = 2;

/// [`eigvec`] for many eigenvalues, written into `out` (mode-major, `lams.len()` × m): the
/// factorization and solve of [`eigvec`] (the same partial pivoting, the same start vector),
/// for [`LANES`] shifts at a time. Each one's recurrences are serial (a division per row
/// feeds the next row); several independent ones side by side keep the core busy. The
/// pivots' reciprocals are taken once per factorization, so a solve multiplies only. Up to
/// four solves, as [`eigvec`]; a lane that fails (a zero pivot, no convergence) is redone by
/// [`eigvec`] alone. `Err(j)`: eigenvalue `j` has no vector.
fn eigvecs_into(
    lower: &[f64],
    diag: &[f64],
    upper: &[f64],
    lams: &[C64],
    norm: f64,
    out: &mut [C64],
) -> Result<(), usize> {
    let m = diag.len();
    let zero = C64::new(0.0, 0.0);
    if m < 2 {
        for (j, &l) in lams.iter().enumerate() {
            out[j * m..(j + 1) * m].copy_from_slice(&eigvec(lower, diag, upper, l, norm).ok_or(j)?);
        }
        return Ok(());
    }
    let mut d = vec![[zero; LANES]; m];
    let mut du = vec![[zero; LANES]; m];
    let mut du2 = vec![[zero; LANES]; m];
    let mut fact = vec![[zero; LANES]; m];
    let mut swapped = vec![[false; LANES]; m];
    let mut b = vec![[zero; LANES]; m];
    for (c, chunk) in lams.chunks(LANES).enumerate() {
        let j0 = c * LANES;
        let shift: [C64; LANES] =
            std::array::from_fn(|q| chunk[q.min(chunk.len() - 1)] + C64::new(1e-13 * norm, 1e-13 * norm));
        for i in 0..m {
            d[i] = shift.map(|s| C64::new(diag[i], 0.0) - s);
            du[i] = [C64::new(if i + 1 < m { upper[i] } else { 0.0 }, 0.0); LANES];
            du2[i] = [zero; LANES];
        }
        let mut ok = [true; LANES];
        for i in 0..m - 1 {
            let dl = lower[i];
            for q in 0..LANES {
                let di = d[i][q];
                if l1(di) >= dl.abs() {
                    let ns = di.norm_sqr();
                    if !(ns > 0.0) {
                        ok[q] = false;
                        d[i][q] = C64::new(1.0, 0.0);
                        continue;
                    }
                    let f = di.conj() * (dl / ns);
                    fact[i][q] = f;
                    swapped[i][q] = false;
                    let t = f * du[i][q];
                    d[i + 1][q] -= t;
                } else {
                    let f = di / dl;
                    fact[i][q] = f;
                    swapped[i][q] = true;
                    d[i][q] = C64::new(dl, 0.0);
                    let temp = d[i + 1][q];
                    d[i + 1][q] = du[i][q] - f * temp;
                    if i + 2 < m {
                        du2[i][q] = du[i + 1][q];
                        du[i + 1][q] = -f * du[i + 1][q];
                    }
                    du[i][q] = temp;
                }
            }
        }
        // the pivots' reciprocals (a zero last pivot: that lane fails)
        for row in d.iter_mut() {
            for q in 0..LANES {
                let x = row[q];
                let ns = x.norm_sqr();
                if ns > 0.0 {
                    row[q] = x.conj() * (1.0 / ns);
                } else {
                    ok[q] = false;
                    row[q] = zero;
                }
            }
        }
        for i in 0..m {
            b[i] = [C64::new(1.0 + 0.1 * (i as f64 * 0.7).sin(), 0.0); LANES];
        }
        let mut found = [false; LANES];
        for it in 0..4 {
            for i in 0..m - 1 {
                for q in 0..LANES {
                    if swapped[i][q] {
                        let tb = b[i][q];
                        b[i][q] = b[i + 1][q];
                        b[i + 1][q] = tb - fact[i][q] * b[i + 1][q];
                    } else {
                        let t = fact[i][q] * b[i][q];
                        b[i + 1][q] -= t;
                    }
                }
            }
            for q in 0..LANES {
                b[m - 1][q] *= d[m - 1][q];
                b[m - 2][q] = (b[m - 2][q] - du[m - 2][q] * b[m - 1][q]) * d[m - 2][q];
            }
            for i in (0..m - 2).rev() {
                for q in 0..LANES {
                    b[i][q] = (b[i][q] - du[i][q] * b[i + 1][q] - du2[i][q] * b[i + 2][q]) * d[i][q];
                }
            }
            // normalize every lane (a finished one too, so that nothing overflows), then test
            let mut mx = [0.0f64; LANES];
            for x in b.iter() {
                for q in 0..LANES {
                    mx[q] = mx[q].max(l1(x[q]));
                }
            }
            let mut inv = [0.0; LANES];
            for q in 0..LANES {
                if !(mx[q] > 0.0 && mx[q].is_finite()) {
                    ok[q] = false;
                }
                inv[q] = if ok[q] { 1.0 / mx[q] } else { 0.0 };
            }
            for x in b.iter_mut() {
                for q in 0..LANES {
                    x[q] *= inv[q];
                }
            }
            if it + 1 < MIN_SOLVES {
                continue;
            }
            for (q, &lam) in chunk.iter().enumerate() {
                if ok[q] && !found[q] {
                    let v = &mut out[(j0 + q) * m..(j0 + q + 1) * m];
                    for (o, x) in v.iter_mut().zip(&b) {
                        *o = x[q];
                    }
                    found[q] = residual(lower, diag, upper, lam, v) <= 1e-9 * norm;
                }
            }
            if (0..chunk.len()).all(|q| found[q] || !ok[q]) {
                break;
            }
        }
        // a lane without a vector: its own inverse iteration (a singular pivot here is an exact
        // zero of the interleaved factorization, which the scalar one meets too)
        for (q, &lam) in chunk.iter().enumerate() {
            if !found[q] {
                let v = eigvec(lower, diag, upper, lam, norm).ok_or(j0 + q)?;
                out[(j0 + q) * m..(j0 + q + 1) * m].copy_from_slice(&v);
            }
        }
    }
    Ok(())
}

impl Modal {
    /// The decomposition of `cl` at the state `x` (gain k from x, friction slope at ω_L(x)),
    /// with `x` projected onto it. An error if the loop has no usable modal basis here (a PFC
    /// without a tridiagonal form, a defective eigenvalue, an eigenbasis that reproduces a
    /// state to worse than `basis_tol`, relative): the caller then goes on with Rodas4.
    pub fn new(cl: &ClosedLoop, inp: &Inputs, x: &[f64], basis_tol: f64) -> Result<Modal, NoBasis> {
        let shaft = &cl.shaft;
        let np = cl.np();
        let il_x = cl.idx_load();
        let s_ref = cl.friction.slope(x[il_x]);
        let b0 = shaft.bu0;
        let bl = shaft.bl;
        let (ctl, nf, t) = match &cl.controller {
            Controller::Pfc { f, sign, lambda, .. } => {
                let (tf, vf, wf) = f.tridiagonal_form_with_basis().map_err(|e| NoBasis::never(e.to_string()))?;
                let nf = f.order();
                if nf == 0 {
                    return Err(NoBasis::never("F has no states".into()));
                }
                let k = x[np + nf + 1];
                let den = 1.0 + sign * k * f.d;
                if !(den.abs() > 1e-12) {
                    return Err(NoBasis::here(format!("1 + sign·k·d = {den:e}")));
                }
                let kappa = sign * k / den;
                let beta1 = tf.h.abs().sqrt();
                let cscale = tf.h.signum() * beta1;
                let mut diag = tf.t.diag.clone();
                diag[nf - 1] -= kappa * tf.h;
                diag.extend_from_slice(&cl.plant.diag);
                diag[nf] -= b0 * kappa;
                let mut lower = tf.t.lower.clone();
                let mut upper = tf.t.upper.clone();
                lower.push(-b0 * kappa * cscale);
                upper.push(-beta1 * kappa);
                lower.extend_from_slice(&cl.plant.lower);
                upper.extend_from_slice(&cl.plant.upper);
                let ctl = Ctl::Pfc { kappa, sign: *sign, d: f.d, cscale, lambda: *lambda, vf, wf };
                (ctl, nf, Tridiag { lower, diag, upper })
            }
            Controller::Pi { kp, ti } => {
                let mut diag = vec![0.0];
                diag.extend_from_slice(&cl.plant.diag);
                diag[1] -= b0 * kp;
                let mut lower = vec![b0 * kp / ti];
                let mut upper = vec![-1.0];
                lower.extend_from_slice(&cl.plant.lower);
                upper.extend_from_slice(&cl.plant.upper);
                (Ctl::Pi { kp: *kp, ti: *ti }, 1, Tridiag { lower, diag, upper })
            }
            Controller::None => (Ctl::None, 0, cl.plant.clone()),
        };
        let mut t = t;
        let dim = t.dim();
        let i0 = nf;
        let il = nf + il_x;
        t.diag[il] -= bl * s_ref;
        let clock = std::time::Instant::now();
        let eig = t.eigenvalues().map_err(|e| NoBasis::here(e.to_string()))?;
        let t_eig = clock.elapsed().as_secs_f64() * 1e3;
        let mut lam = Vec::new();
        let mut wt = Vec::new();
        for &e in &eig {
            if e.im > 0.0 {
                lam.push(e);
                wt.push(2.0);
            } else if e.im == 0.0 {
                lam.push(e);
                wt.push(1.0);
            }
        }
        let count: f64 = wt.iter().sum();
        if count as usize != dim {
            return Err(NoBasis::here(format!("{count} eigenvalues paired for {dim} states")));
        }
        let kk = lam.len();
        // a diagonal similarity D⁻¹ T D with |lower| = |upper| (the twists and the speeds have
        // very different scales): its eigenvectors are well conditioned
        let mut dsc = vec![1.0; dim];
        for i in 0..dim.saturating_sub(1) {
            let (l, u) = (t.lower[i].abs(), t.upper[i].abs());
            dsc[i + 1] = if l > 0.0 && u > 0.0 { dsc[i] * (l / u).sqrt() } else { dsc[i] };
        }
        let sl: Vec<f64> = (0..dim.saturating_sub(1)).map(|i| t.lower[i] * dsc[i] / dsc[i + 1]).collect();
        let su: Vec<f64> = (0..dim.saturating_sub(1)).map(|i| t.upper[i] * dsc[i + 1] / dsc[i]).collect();
        let snorm = (0..dim)
            .map(|i| {
                t.diag[i].abs()
                    + if i > 0 { sl[i - 1].abs() } else { 0.0 }
                    + if i + 1 < dim { su[i].abs() } else { 0.0 }
            })
            .fold(0.0, f64::max)
            .max(1e-300);
        // with |lower| = |upper| everywhere, Tᵀ = S T S for the signature S (S_{i+1} S_i = sign of
        // lower·upper), so the left eigenvector is S v and costs nothing
        let balanced = (0..dim.saturating_sub(1))
            .all(|i| sl[i] != 0.0 && (sl[i].abs() - su[i].abs()).abs() <= 1e-12 * sl[i].abs());
        let mut sig = vec![1.0; dim];
        for i in 0..dim.saturating_sub(1) {
            sig[i + 1] = sig[i] * (sl[i] * su[i]).signum();
        }
        let dinv: Vec<f64> = dsc.iter().map(|d| 1.0 / d).collect();
        // the right eigenvectors v' of D⁻¹ T D straight into their place, then v = D v' there
        let mut v = vec![C64::new(0.0, 0.0); kk * dim];
        eigvecs_into(&sl, &t.diag, &su, &lam, snorm, &mut v)
            .map_err(|j| NoBasis::here(format!("no right eigenvector for {}", lam[j])))?;
        let mut left = if balanced {
            Left::Scaled { row: (0..dim).map(|i| sig[i] * dinv[i] * dinv[i]).collect(), sinv: Vec::with_capacity(kk) }
        } else {
            Left::Full(Vec::with_capacity(kk * dim))
        };
        for (j, &l) in lam.iter().enumerate() {
            let vr = &mut v[j * dim..(j + 1) * dim];
            // max |x| as √(max |x|²): no hypot per element
            let vn = vr.iter().fold(0.0f64, |a, x| a.max(x.norm_sqr())).sqrt();
            // 1 / (w'ᵀ v'), unless (nearly) defective
            let inv = |s: C64, wn: f64| {
                if s.norm() > 1e-10 * vn * wn {
                    Ok(s.inv())
                } else {
                    Err(NoBasis::here(format!(
                        "eigenvalue {l} is (nearly) defective: |wᵀv| = {:e}",
                        s.norm() / (vn * wn)
                    )))
                }
            };
            // back to ξ: v = D v', w = D⁻¹ w' / (w'ᵀ v') (= S D⁻² v / (w'ᵀ v') when balanced)
            match &mut left {
                // w' = S v', so |w'| = |v'|
                Left::Scaled { sinv, .. } => {
                    sinv.push(inv(vr.iter().zip(&sig).fold(C64::new(0.0, 0.0), |a, (x, g)| a + (x * *g) * x), vn)?)
                }
                Left::Full(w) => {
                    let wl = eigvec(&su, &t.diag, &sl, l, snorm)
                        .ok_or_else(|| NoBasis::here(format!("no left eigenvector for {l}")))?;
                    let si = inv(dotc(&wl, vr), wl.iter().fold(0.0f64, |a, x| a.max(x.norm_sqr())).sqrt())?;
                    w.extend(wl.iter().zip(&dinv).map(|(x, di)| x * (si * *di)));
                }
            }
            for (x, d) in vr.iter_mut().zip(&dsc) {
                *x *= *d;
            }
        }
        let mut me = Modal {
            ctl,
            nf,
            dim,
            n: shaft.n,
            bl,
            s_ref,
            lam,
            wt,
            v,
            left,
            bu: vec![],
            bh: vec![],
            quad: [[0.0; S]; S],
            kcur: 0.0,
            mu0: 0.0,
            d1: vec![],
            d2: vec![],
            rows: [vec![], vec![], vec![]],
            vmax: vec![],
            vf_points: std::cell::OnceCell::new(),
            lagrange: lagrange_coefficients(),
            err_weight: 0.0,
            cache: Vec::new(),
            cache_next: 0,
            zr: vec![],
            zi: vec![],
            ya: 0.0,
            psi0: 0.0,
            out: [0.0; 3],
            coeff_builds: 0,
            dense: Vec::new(),
            prev: None,
        };
        // the input directions in ξ (two entries each)
        let bu: [(usize, f64); 2] = match &me.ctl {
            Ctl::Pfc { kappa, cscale, .. } => [(nf - 1, kappa * cscale.abs()), (i0, b0 * kappa)],
            Ctl::Pi { kp, .. } => [(0, 1.0), (i0, b0 * kp)],
            Ctl::None => [(0, 0.0), (0, 0.0)],
        };
        let rowc = if nf > 0 { nf - 1 } else { i0 };
        for j in 0..kk {
            me.bu.push(bu.iter().map(|&(i, b)| me.w_at(j, i) * b).sum());
            me.bh.push(match &me.ctl {
                Ctl::Pfc { cscale, .. } => me.w_at(j, nf - 1) * cscale.abs() + me.w_at(j, i0) * b0,
                _ => C64::new(0.0, 0.0),
            });
            me.d1.push(me.w_at(j, i0) * b0);
            me.d2.push(me.w_at(j, il) * bl);
            let vj = &me.v[j * dim..(j + 1) * dim];
            me.rows[R0].push(vj[i0] * me.wt[j]);
            me.rows[RL].push(vj[il] * me.wt[j]);
            me.rows[RC].push(if nf > 0 { vj[rowc] * me.wt[j] } else { C64::new(0.0, 0.0) });
            let mut mx = 0.0f64;
            for i in 0..=me.n {
                mx = mx.max(vj[nf + 2 * i].norm_sqr());
            }
            me.vmax.push(mx.sqrt() * me.wt[j]);
        }
        for (sn, row) in me.quad.iter_mut().enumerate() {
            for (j, a) in row.iter_mut().enumerate() {
                *a = (0..S).map(|q| me.lagrange[j][q] * NODES[sn].powi(q as i32 + 1) / (q + 1) as f64).sum();
            }
        }
        // ∫₀¹ |Π_{i<S−1} (x − c_i)| dx: the weight of the leading coefficient in the error
        let mut acc = 0.0;
        let steps = 2000;
        for q in 0..steps {
            let xq = (q as f64 + 0.5) / steps as f64;
            acc += NODES[..S - 1].iter().map(|c| xq - c).product::<f64>().abs();
        }
        me.err_weight = acc / steps as f64;
        // the projection must reproduce a state: checks that no mode is missing or doubled
        let t_vec = clock.elapsed().as_secs_f64() * 1e3 - t_eig;
        if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
            eprintln!("modal: eigenvalues {t_eig:.2} ms, eigenvectors and rows {t_vec:.2} ms");
        }
        let probe: Vec<f64> = (0..dim).map(|i| (0.7 * i as f64 + 0.3).sin() * dsc[i]).collect();
        me.set_z(&me.project(&probe));
        let back = me.reconstruct();
        let e = probe.iter().zip(&back).zip(&dsc).fold(0.0f64, |a, ((p, q), d)| a.max((p - q).abs() / d));
        if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
            eprintln!("modal: the basis reproduces a probe state to {e:.2e} (allowed {basis_tol:.0e})");
        }
        if !(e <= basis_tol) {
            return Err(NoBasis::here(format!(
                "the modal basis reproduces a probe state to {e:e} only (allowed: {basis_tol:e})"
            )));
        }
        let xi = me.xi_from_x(cl, x);
        me.set_z(&me.project(&xi));
        me.set_time_state(cl, inp, x);
        Ok(me)
    }

    /// ξ from the simulation's state x.
    fn xi_from_x(&self, cl: &ClosedLoop, x: &[f64]) -> Vec<f64> {
        let np = cl.np();
        let mut xi = vec![0.0; self.dim];
        match &self.ctl {
            Ctl::Pfc { wf, .. } => {
                let nf = self.nf;
                for r in 0..nf {
                    xi[r] = (0..nf).map(|c| wf[(c, r)] * x[np + c]).sum();
                }
            }
            Ctl::Pi { .. } => xi[0] = x[np],
            Ctl::None => {}
        }
        xi[self.nf..self.nf + np].copy_from_slice(&x[..np]);
        xi
    }

    fn set_z(&mut self, z: &[C64]) {
        self.zr = z.iter().map(|c| c.re).collect();
        self.zi = z.iter().map(|c| c.im).collect();
    }

    /// The modal coordinates w_jᵀ ξ of a state ξ.
    fn project(&self, xi: &[f64]) -> Vec<C64> {
        let dim = self.dim;
        match &self.left {
            Left::Scaled { row, sinv } => {
                let y: Vec<f64> = xi.iter().zip(row).map(|(a, b)| a * b).collect();
                (0..self.lam.len())
                    .map(|j| self.v[j * dim..(j + 1) * dim].iter().zip(&y).map(|(a, b)| a * b).sum::<C64>() * sinv[j])
                    .collect()
            }
            Left::Full(w) => (0..self.lam.len())
                .map(|j| w[j * dim..(j + 1) * dim].iter().zip(xi).map(|(a, b)| a * b).sum())
                .collect(),
        }
    }

    /// Entry i of the left eigenvector w_j.
    fn w_at(&self, j: usize, i: usize) -> C64 {
        match &self.left {
            Left::Scaled { row, sinv } => self.v[j * self.dim + i] * row[i] * sinv[j],
            Left::Full(w) => w[j * self.dim + i],
        }
    }

    fn reconstruct(&self) -> Vec<f64> {
        let mut xi = vec![0.0; self.dim];
        for j in 0..self.zr.len() {
            let c = C64::new(self.zr[j], self.zi[j]) * self.wt[j];
            for (o, vv) in xi.iter_mut().zip(&self.v[j * self.dim..(j + 1) * self.dim]) {
                *o += (vv * c).re;
            }
        }
        xi
    }

    /// Takes the state x of the run (at the start of a segment or after Rodas4 steps).
    pub fn set_state(&mut self, cl: &ClosedLoop, inp: &Inputs, x: &[f64]) {
        let xi = self.xi_from_x(cl, x);
        self.set_z(&self.project(&xi));
        self.set_time_state(cl, inp, x);
    }

    fn set_time_state(&mut self, cl: &ClosedLoop, inp: &Inputs, x: &[f64]) {
        self.prev = None;
        if let Ctl::Pfc { .. } = self.ctl {
            let np = cl.np();
            let nf = self.nf;
            self.ya = x[np + nf] - inp.r;
            self.kcur = x[np + nf + 1];
        }
        self.refresh_outputs(cl);
        self.mu0 = self.mismatch(self.kcur) * self.w_now(inp);
    }

    /// κ(k) − κ_ref (PFC; 0 otherwise).
    fn mismatch(&self, k: f64) -> f64 {
        match self.ctl {
            Ctl::Pfc { kappa, sign, d, .. } => sign * k / (1.0 + sign * k * d) - kappa,
            _ => 0.0,
        }
    }

    /// w = y_r − y − c x_F now (PFC).
    fn w_now(&self, inp: &Inputs) -> f64 {
        match self.ctl {
            Ctl::Pfc { cscale, .. } => inp.r + self.ya - self.out[R0] - inp.noise - cscale * self.out[RC],
            _ => 0.0,
        }
    }

    /// |κ(k)/κ_ref − 1|: how far the gain has moved from the decomposition's.
    pub fn drift(&self, k: f64) -> f64 {
        match self.ctl {
            Ctl::Pfc { kappa, .. } => (self.mismatch(k) / kappa).abs(),
            _ => 0.0,
        }
    }

    fn refresh_outputs(&mut self, cl: &ClosedLoop) {
        for r in 0..3 {
            self.out[r] =
                self.rows[r].iter().zip(self.zr.iter().zip(&self.zi)).map(|(w, (a, b))| w.re * a - w.im * b).sum();
        }
        self.psi0 = self.psi(cl, self.out[RL]);
    }

    fn psi(&self, cl: &ClosedLoop, w: f64) -> f64 {
        cl.friction.torque(w) - self.s_ref * w
    }

    /// A new segment: the inputs changed, the state did not (y_r − r shifts with r).
    pub fn begin_segment(&mut self, old_r: f64, inp: &Inputs) {
        self.ya += old_r - inp.r;
        // w = y_r − y − c x_F moves with the noise sample: so does μ
        self.mu0 = self.mismatch(self.kcur) * self.w_now(inp);
    }

    /// The simulation's state x from the modal one (plant, controller; y_r = r + ya; k as it is).
    pub fn write_state(&self, cl: &ClosedLoop, inp: &Inputs, x: &mut [f64]) {
        let np = cl.np();
        let xi = self.reconstruct();
        x[..np].copy_from_slice(&xi[self.nf..self.nf + np]);
        match &self.ctl {
            Ctl::Pfc { vf, .. } => {
                let nf = self.nf;
                for r in 0..nf {
                    x[np + r] = (0..nf).map(|c| vf[(r, c)] * xi[c]).sum();
                }
                x[np + nf] = inp.r + self.ya;
                x[np + nf + 1] = self.kcur;
            }
            Ctl::Pi { .. } => x[np] = xi[0],
            Ctl::None => {}
        }
    }

    /// The loop outputs at the current time (as [`ClosedLoop::outputs`] would give them).
    pub fn outputs(&self, inp: &Inputs) -> LoopOutputs {
        self.outputs_of(&Sample { out: self.out, ya: self.ya, k: self.kcur }, inp)
    }

    /// The samples inside the last step: ω₀, ω_L and the loop outputs at t₀ + m h / sub,
    /// m = 1 … sub − 1 (none if the step was taken with sub = 1).
    pub fn dense_outputs<'m>(&'m self, inp: &'m Inputs) -> impl Iterator<Item = (f64, f64, LoopOutputs)> + 'm {
        self.dense.iter().map(move |s| (s.out[R0], s.out[RL], self.outputs_of(s, inp)))
    }

    fn outputs_of(&self, s: &Sample, inp: &Inputs) -> LoopOutputs {
        let y = s.out[R0] + inp.noise;
        match &self.ctl {
            Ctl::Pfc { sign, d, cscale, .. } => {
                let k = s.k;
                let yr = inp.r + s.ya;
                let cf = cscale * s.out[RC];
                let e = (yr - y - cf) / (1.0 + sign * k * d);
                let u = sign * k * e;
                LoopOutputs { u, e, ytilde: y + cf + d * u, yr, k }
            }
            Ctl::Pi { kp, ti } => {
                let e = inp.r - y;
                LoopOutputs { u: kp * (e + s.out[RC] / ti), e, ytilde: y, yr: inp.r, k: *kp }
            }
            Ctl::None => LoopOutputs { u: 0.0, e: inp.r - y, ytilde: y, yr: inp.r, k: 0.0 },
        }
    }

    /// ω₀ and ω_L now.
    pub fn speeds(&self) -> (f64, f64) {
        (self.out[R0], self.out[RL])
    }

    /// A bound of max_i |ω_i| over the shaft nodes (O(number of modes)).
    pub fn speed_bound(&self) -> f64 {
        self.zr.iter().zip(&self.zi).zip(&self.vmax).map(|((a, b), m)| (a.abs() + b.abs()) * m).sum()
    }

    /// The node speeds φ̇(z_i) now, into `out` (n + 1 values): Σ_j wt_j Re(v_j,i z_j), from
    /// the eigenvectors (only the divergence check wants every node; the frames use
    /// [`Modal::fields`]).
    pub fn field(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.n + 1) {
            *o = (0..self.zr.len())
                .map(|j| {
                    let c = self.node_mode(j, i);
                    c.re * self.zr[j] - c.im * self.zi[j]
                })
                .sum();
        }
    }

    /// Appends the modal state now, [Re z; Im z], to `snaps` (for [`Modal::fields`]).
    pub fn snapshot_into(&self, snaps: &mut Vec<f64>) {
        snaps.extend_from_slice(&self.zr);
        snaps.extend_from_slice(&self.zi);
    }

    /// Mode j's share of the speed of shaft node i: wt_j v_j at φ̇(z_i) (the speed is
    /// Σ_j Re of this times z_j).
    fn node_mode(&self, j: usize, i: usize) -> C64 {
        self.v[j * self.dim + self.nf + 2 * i] * self.wt[j]
    }

    /// The field rows of the points of `grid` (wt included), points × 2K: [Re, −Im] of each
    /// point's node row of V (or of two, weighted), so that a frame is these times [Re z; Im z].
    fn field_rows(&self, grid: &super::FieldGrid) -> DMatrix<f64> {
        let kk = self.zr.len();
        let mut rows = DMatrix::zeros(grid.points(), 2 * kk);
        for (p, pair) in grid.weights().enumerate() {
            for (node, w) in pair {
                if w != 0.0 {
                    for j in 0..kk {
                        let c = self.node_mode(j, node);
                        rows[(p, j)] += w * c.re;
                        rows[(p, kk + j)] += w * -c.im;
                    }
                }
            }
        }
        rows
    }

    /// The field frames of snapshots taken in this basis (appended one after the other to
    /// `snaps`) at the points of `grid`, one column each, points × count: one matrix product
    /// for a batch of frames (a frame at a time is a matrix–vector product each, several times
    /// slower at n = 100) with the points' rows (`Modal::field_rows`, made at the first
    /// batch and kept with the grid, which stays for the run): O(n) per frame for a bounded
    /// number of points, and the rows O(n) per decomposition, not the O(n²) of every node's.
    pub fn fields(&self, snaps: &[f64], grid: &super::FieldGrid) -> DMatrix<f64> {
        let kk2 = 2 * self.zr.len();
        let zm = nalgebra::DMatrixView::from_slice(snaps, kk2, snaps.len() / kk2.max(1));
        let (g, rows) = self.vf_points.get_or_init(|| (grid.clone(), self.field_rows(grid)));
        if g == grid {
            rows * zm
        } else {
            self.field_rows(grid) * zm
        }
    }

    fn coeffs_index(&mut self, h: f64, tp: f64, sub: usize) -> usize {
        let key = ((h * 1e12).round() as u64, tp.to_bits(), sub);
        if let Some(i) = self.cache.iter().position(|c| c.key == key) {
            return i;
        }
        let hq = key.0 as f64 * 1e-12;
        let c = self.build(hq, tp, key);
        self.coeff_builds += 1;
        if self.cache.len() < 16 {
            self.cache.push(c);
            self.cache.len() - 1
        } else {
            let i = self.cache_next;
            self.cache[i] = c;
            self.cache_next = (i + 1) % 16;
            i
        }
    }

    fn build(&self, h: f64, tp: f64, key: (u64, u64, usize)) -> Coeffs {
        let kk = self.lam.len();
        let mu = -1.0 / tp;
        let l = &self.lagrange;
        let mut e1 = Vec::with_capacity(kk);
        let mut g1 = Vec::with_capacity(kk);
        let mut y1 = Vec::with_capacity(kk);
        let mut p1: [Vec<C64>; S] = Default::default();
        let (mut gbu, mut gd1, mut gd2, mut ybu) =
            (Vec::with_capacity(kk), Vec::with_capacity(kk), Vec::with_capacity(kk), Vec::with_capacity(kk));
        let mut pd: [Vec<C64>; S] = Default::default();
        let mut pm: [Vec<C64>; S] = Default::default();
        let mut re = Vec::new();
        let (mut sbu, mut sd1, mut sd2, mut sy, mut q) = (vec![], vec![], vec![], vec![], vec![]);
        let mut qm = vec![];
        let mut ey = vec![];
        for &lam in &self.lam {
            let (p, e, g) = pcoef(l, lam, h, h);
            e1.push(e);
            g1.push(g);
            y1.push(exp_input(lam, mu, h));
            for i in 0..S {
                p1[i].push(p[i]);
            }
            let j = e1.len() - 1;
            gbu.push(g * self.bu[j]);
            gd1.push(g * self.d1[j]);
            gd2.push(g * self.d2[j]);
            ybu.push(y1[j] * self.bu[j]);
            for i in 0..S {
                pd[i].push(-p[i] * self.d2[j]);
                pm[i].push(p[i] * self.bh[j]);
            }
        }
        for &c in &NODES[1..] {
            let pt =
                if c == 1.0 { self.point(h, tp, c, Some((&p1, &e1, &g1, &y1))) } else { self.point(h, tp, c, None) };
            let [rr0, rr1, rr2] = pt.rows;
            re.push([rr0, rr1, rr2]);
            sbu.push(pt.inputs[0]);
            sd1.push(pt.inputs[1]);
            sd2.push(pt.inputs[2]);
            sy.push(pt.inputs[3]);
            q.push(pt.q);
            qm.push(pt.qm);
            ey.push(pt.ey);
        }
        let sub = key.2.max(1);
        let pts: Vec<Point> = (1..sub).map(|m| self.point(h, tp, m as f64 / sub as f64, None)).collect();
        let nd = 3 * pts.len();
        let mut dra = vec![0.0; kk * nd];
        let mut drb = vec![0.0; kk * nd];
        for j in 0..kk {
            for (m, pt) in pts.iter().enumerate() {
                for r in 0..3 {
                    dra[j * nd + 3 * m + r] = pt.rows[r][j].re;
                    drb[j * nd + 3 * m + r] = pt.rows[r][j].im;
                }
            }
        }
        let dense = Dense { ra: dra, rb: drb, pts };
        let mut ra = vec![0.0; kk * NR];
        let mut rb = vec![0.0; kk * NR];
        for j in 0..kk {
            for k in 0..S - 1 {
                for r in 0..3 {
                    ra[j * NR + 3 * k + r] = re[k][r][j].re;
                    rb[j * NR + 3 * k + r] = re[k][r][j].im;
                }
            }
        }
        let mut upd = Vec::with_capacity(UPD * 2 * kk);
        let ins: Vec<&Vec<C64>> =
            [&gbu, &ybu].into_iter().chain(pd.iter()).chain(pm.iter()).chain([&gd1, &gd2]).collect();
        for v in ins {
            upd.extend(v.iter().map(|c| c.re));
            upd.extend(v.iter().map(|c| c.im));
        }
        let e1r = e1.iter().map(|c| c.re).collect();
        let e1i = e1.iter().map(|c| c.im).collect();
        Coeffs { key, dense, e1r, e1i, upd, ra, rb, sbu, sd1, sd2, sy, q, qm, ey }
    }

    /// The response at θh inside a step of length h (θ ∈ (0, 1]); `end` passes the step
    /// end's P_i, e^{λh}, h φ₁ and precompensator terms when they are already made (θ = 1).
    #[allow(clippy::type_complexity)]
    fn point(&self, h: f64, tp: f64, theta: f64, end: Option<(&[Vec<C64>; S], &[C64], &[C64], &[C64])>) -> Point {
        let mu = -1.0 / tp;
        let tau = theta * h;
        let l = &self.lagrange;
        let mut rows: [Vec<C64>; 3] = Default::default();
        let mut a = [[0.0; 3]; 4];
        let mut q = [[0.0; S]; 3];
        let mut qm = [[0.0; S]; 3];
        for (j, &lam) in self.lam.iter().enumerate() {
            let (p, e, g, y) = match end {
                Some((p1, e1, g1, y1)) => (std::array::from_fn(|i| p1[i][j]), e1[j], g1[j], y1[j]),
                None => {
                    let (p, e, g) = pcoef(l, lam, tau, h);
                    (p, e, g, exp_input(lam, mu, tau))
                }
            };
            for r in 0..3 {
                let row = self.rows[r][j];
                rows[r].push(row * e);
                a[0][r] += (row * g * self.bu[j]).re;
                a[1][r] += (row * g * self.d1[j]).re;
                a[2][r] += (row * g * self.d2[j]).re;
                a[3][r] += (row * y * self.bu[j]).re;
                for i in 0..S {
                    q[r][i] -= (row * self.d2[j] * p[i]).re;
                    qm[r][i] += (row * self.bh[j] * p[i]).re;
                }
            }
        }
        let quad =
            std::array::from_fn(|j| (0..S).map(|qq| l[j][qq] * theta.powi(qq as i32 + 1) / (qq + 1) as f64).sum());
        Point { rows, inputs: a, q, qm, ey: (mu * tau).exp(), quad }
    }

    /// One step of length h from the current state on a segment with inputs `inp`, if it
    /// passes the error test (rtol, atol in rad/s) and κ(k) stays within [`DRIFT_LIMIT`]. On
    /// success the state moves on and the scaled error estimate is returned; with `sub` > 1 the
    /// outputs at t + m h / sub (m = 1 … sub − 1) are kept for [`Modal::dense_outputs`] (the
    /// collocation polynomials of ψ, μ and k̇ integrated to those points, exactly as to the
    /// stage points).
    pub fn step(
        &mut self,
        cl: &ClosedLoop,
        inp: &Inputs,
        h: f64,
        rtol: f64,
        atol: f64,
        sub: usize,
    ) -> Result<f64, Refusal> {
        let ci = self.coeffs_index(h, inp.tp, sub);
        let co = &self.cache[ci];
        let kk = self.lam.len();
        // stage outputs without the unknown ψ_1..ψ_3
        let rn = inp.r - inp.noise;
        // the free responses at the stage points: one pass over the modes for all NR rows
        let mut acc = [0.0f64; NR];
        free_rows_stage(&co.ra, &co.rb, &self.zr, &self.zi, &mut acc);
        let mut base = [[0.0; 3]; S - 1];
        for (k, bk) in base.iter_mut().enumerate() {
            for r in 0..3 {
                bk[r] = acc[3 * k + r]
                    + rn * co.sbu[k][r]
                    + inp.tau_d1 * co.sd1[k][r]
                    + inp.tau_d2 * co.sd2[k][r]
                    + self.ya * co.sy[k][r]
                    + co.q[k][r][0] * self.psi0;
            }
        }
        // Newton on the unknowns at the S − 1 new Lobatto points: ψ (friction), and for PFC μ
        // (the gain mismatch, u − κ_ref w) and k (27); the stage outputs are affine in ψ and μ
        let (pfc, cscale, sign, dd, lambda, xi) = match &self.ctl {
            Ctl::Pfc { cscale, sign, d, lambda, .. } => {
                let xi = match &cl.controller {
                    Controller::Pfc { xi, .. } => *xi,
                    _ => 0.0,
                };
                (true, *cscale, *sign, *d, *lambda, xi)
            }
            _ => (false, 0.0, 1.0, 0.0, 0.0, 0.0),
        };
        let nu = if pfc { 3 * (S - 1) } else { S - 1 };
        const N: usize = 3 * (S - 1);
        let mut psi = [self.psi0; S];
        let mut mu = [self.mu0; S];
        let mut kg = [self.kcur; S];
        // the first guess: the last step's polynomials of ψ and μ, extrapolated (up to twice its
        // length; beyond that a polynomial extrapolation is worse than a constant)
        if let Some((hp, pp, mp)) = self.prev {
            if h <= 2.0 * hp {
                for i in 1..S {
                    let x = 1.0 + NODES[i] * h / hp;
                    let (mut a, mut b) = (0.0, 0.0);
                    for j in 0..S {
                        let lj = self.lagrange[j].iter().rev().fold(0.0, |acc, c| acc * x + c);
                        a += pp[j] * lj;
                        b += mp[j] * lj;
                    }
                    psi[i] = a;
                    mu[i] = b;
                }
            }
        }
        // Newton stops when its last update moves the speeds by less than a thousandth of the
        // error test's scale (what is left after it is of the order of its square after a full
        // step, of ρ times it after the simplified second one, ρ = ‖I − J₀⁻¹J₁‖ ≪ 1)
        let sc_l = atol + rtol * self.out[RL].abs();
        let sc_0 = atol + rtol * self.out[R0].abs();
        let yr: [f64; S] = std::array::from_fn(|s| inp.r + self.ya * if s == 0 { 1.0 } else { co.ey[s - 1] });
        let w0 = self.w_now(inp);
        // k̇ = ξ max(|e| − λ, 0)², e = w / den(k), and its partials in w and k
        let kdot = |w: f64, k: f64| -> (f64, f64, f64) {
            let den = 1.0 + sign * k * dd;
            let e = w / den;
            let m = (e.abs() - lambda).max(0.0);
            if m == 0.0 {
                return (0.0, 0.0, 0.0);
            }
            let g = 2.0 * xi * m * e.signum();
            (xi * m * m, g / den, -g * w * sign * dd / (den * den))
        };
        let (g0, _, _) = if pfc { kdot(w0, self.kcur) } else { (0.0, 0.0, 0.0) };
        let tscale = cl.friction.tau_st.abs() + cl.friction.tau_co.abs() + 1.0;
        let mut converged = false;
        let mut outs = [[0.0; 3]; S - 1];
        let mut gdot = [g0; S];
        // the Jacobian of the last full Newton iteration, factored in place
        let mut lu = Lu { a: [[0.0; N]; N], piv: [0; N], n: 0 };
        for it in 0..20 {
            for k in 0..S - 1 {
                for r in 0..3 {
                    outs[k][r] = base[k][r]
                        + (1..S).map(|i| co.q[k][r][i] * psi[i] + co.qm[k][r][i] * mu[i]).sum::<f64>()
                        + co.qm[k][r][0] * self.mu0;
                }
            }
            let mut res = [0.0; N];
            let mut dg = [(0.0, 0.0); S];
            let mut wv = [w0; S];
            let mut dpsi = [0.0; S - 1];
            let mut mis = [0.0; S - 1];
            for k in 0..S - 1 {
                wv[k + 1] = yr[k + 1] - outs[k][R0] - inp.noise - cscale * outs[k][RC];
                if pfc {
                    let (g, gw, gk) = kdot(wv[k + 1], kg[k + 1]);
                    gdot[k + 1] = g;
                    dg[k + 1] = (gw, gk);
                }
            }
            for k in 0..S - 1 {
                let w: f64 = outs[k][RL];
                let (tau, slope) = cl.friction.torque_and_slope(w);
                res[k] = psi[k + 1] - (tau - self.s_ref * w);
                dpsi[k] = slope - self.s_ref;
                if pfc {
                    // μ_k = (κ(k_k) − κ_ref) w_k, k_k = k_0 + h Σ_j A[k+1][j] k̇_j
                    mis[k] = self.mismatch(kg[k + 1]);
                    res[S - 1 + k] = mu[k + 1] - mis[k] * wv[k + 1];
                    let quadsum: f64 = (0..S).map(|j| self.quad[k + 1][j] * gdot[j]).sum();
                    res[2 * (S - 1) + k] = kg[k + 1] - self.kcur - h * quadsum;
                }
            }
            // while k does not move (|e| ≤ λ at every stage, k at k₀) its rows are the identity
            // with a zero residual: the leading ψ, μ block alone gives the same update
            let k_still = pfc && (0..S - 1).all(|k| res[2 * (S - 1) + k] == 0.0 && dg[k + 1] == (0.0, 0.0));
            let dim = if k_still { 2 * (S - 1) } else { nu };
            // the second iteration keeps the first one's Jacobian (a simplified Newton step:
            // the friction slope at the stage speeds has hardly moved); from the third on,
            // which few steps need, a new one each time
            if !(it == 1 && lu.n == dim) {
                let jm = &mut lu.a;
                *jm = [[0.0; N]; N];
                for k in 0..S - 1 {
                    for i in 0..S - 1 {
                        jm[k][i] = if k == i { 1.0 } else { 0.0 } - dpsi[k] * co.q[k][RL][i + 1];
                        if pfc {
                            jm[k][S - 1 + i] = -dpsi[k] * co.qm[k][RL][i + 1];
                        }
                    }
                    if !pfc {
                        continue;
                    }
                    let (rowm, rowk) = (S - 1 + k, 2 * (S - 1) + k);
                    let den = 1.0 + sign * kg[k + 1] * dd;
                    let dkappa = sign / (den * den);
                    for i in 0..S - 1 {
                        let dw_psi = -co.q[k][R0][i + 1] - cscale * co.q[k][RC][i + 1];
                        let dw_mu = -co.qm[k][R0][i + 1] - cscale * co.qm[k][RC][i + 1];
                        jm[rowm][i] = -mis[k] * dw_psi;
                        jm[rowm][S - 1 + i] = if k == i { 1.0 } else { 0.0 } - mis[k] * dw_mu;
                        if k_still {
                            continue;
                        }
                        let mut sp = 0.0;
                        let mut sm = 0.0;
                        for j in 1..S {
                            let dwj_psi = -co.q[j - 1][R0][i + 1] - cscale * co.q[j - 1][RC][i + 1];
                            let dwj_mu = -co.qm[j - 1][R0][i + 1] - cscale * co.qm[j - 1][RC][i + 1];
                            sp += self.quad[k + 1][j] * dg[j].0 * dwj_psi;
                            sm += self.quad[k + 1][j] * dg[j].0 * dwj_mu;
                        }
                        jm[rowk][i] = -h * sp;
                        jm[rowk][S - 1 + i] = -h * sm;
                        jm[rowk][2 * (S - 1) + i] =
                            if k == i { 1.0 } else { 0.0 } - h * self.quad[k + 1][i + 1] * dg[i + 1].1;
                    }
                    jm[rowm][2 * (S - 1) + k] = -dkappa * wv[k + 1];
                }
                lu.factor(dim);
            }
            let dx = if lu.n == dim { lu.solve(&res) } else { [f64::NAN; N] };
            let mut mx = 0.0f64;
            let mut eff = 0.0f64;
            for i in 0..S - 1 {
                psi[i + 1] -= dx[i];
                mx = mx.max(dx[i].abs() / tscale);
                eff = eff.max(self.bl * h * dx[i].abs() / sc_l);
                if pfc {
                    mu[i + 1] -= dx[S - 1 + i];
                    kg[i + 1] -= dx[2 * (S - 1) + i];
                    mx = mx.max(dx[S - 1 + i].abs() / tscale).max(dx[2 * (S - 1) + i].abs() / self.kcur.abs().max(1.0));
                    eff = eff
                        .max(cl.shaft.bu0 * h * dx[S - 1 + i].abs() / sc_0)
                        .max(dx[2 * (S - 1) + i].abs() / (rtol * self.kcur.abs()).max(1e-300));
                }
            }
            if !(mx.is_finite() && eff.is_finite()) {
                break;
            }
            if mx <= 1e-13 || eff <= 1e-3 {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(Refusal::Shorter(0.5 * h));
        }
        for k in 0..S - 1 {
            for r in 0..3 {
                outs[k][r] = base[k][r]
                    + (1..S).map(|i| co.q[k][r][i] * psi[i] + co.qm[k][r][i] * mu[i]).sum::<f64>()
                    + co.qm[k][r][0] * self.mu0;
            }
        }
        // error: the speed change that the leading terms of ψ (at the load) and μ (at the motor)
        // make over the step, and the change of k
        let lead = |v: &[f64; S]| -> f64 { (0..S).map(|i| v[i] * self.lagrange[i][S - 1]).sum::<f64>().abs() };
        let sc = atol + rtol * self.out[RL].abs().max(outs[S - 2][RL].abs());
        let mut err = self.bl * h * lead(&psi) * self.err_weight / sc;
        if pfc {
            let sc0 = atol + rtol * self.out[R0].abs().max(outs[S - 2][R0].abs());
            let b0 = cl.shaft.bu0;
            err = err.max(b0 * h * lead(&mu) * self.err_weight / sc0);
            err = err.max(h * lead(&gdot) * self.err_weight / (rtol * self.kcur.abs()).max(1e-300));
        }
        if !(err <= 1.0) {
            let f = if err.is_finite() { (0.9 * err.powf(-1.0 / S as f64)).clamp(0.1, 0.5) } else { 0.1 };
            return Err(Refusal::Shorter(h * f));
        }
        if pfc && self.drift(kg[S - 1]) > DRIFT_LIMIT {
            return Err(Refusal::Adapting);
        }
        // the samples inside the step, from the state at its start
        self.dense.clear();
        let dn = &co.dense;
        if !dn.pts.is_empty() {
            let mut buf = [0.0f64; 3 * (MAX_SUB - 1)];
            let acc = &mut buf[..3 * dn.pts.len()];
            free_rows(&dn.ra, &dn.rb, &self.zr, &self.zi, acc);
            let k_end = kg[S - 1].max(self.kcur);
            let mut k_prev = self.kcur;
            for (m, pt) in dn.pts.iter().enumerate() {
                let mut out = [0.0; 3];
                for r in 0..3 {
                    out[r] = acc[3 * m + r]
                        + rn * pt.inputs[0][r]
                        + inp.tau_d1 * pt.inputs[1][r]
                        + inp.tau_d2 * pt.inputs[2][r]
                        + self.ya * pt.inputs[3][r]
                        + (0..S).map(|i| pt.q[r][i] * psi[i] + pt.qm[r][i] * mu[i]).sum::<f64>();
                }
                // k is non-decreasing (27), the interpolant of k̇ need not be: keep k between the
                // last sample's and the step end's
                let k = if pfc {
                    (self.kcur + h * (0..S).map(|j| pt.quad[j] * gdot[j]).sum::<f64>()).clamp(k_prev, k_end)
                } else {
                    self.kcur
                };
                k_prev = k;
                self.dense.push(Sample { out, ya: self.ya * pt.ey, k });
            }
        }
        // accept: z ← e^{λh} z + h φ₁ g + (y_r − r) Y b_u + β Σ P_i ψ_i
        // (real vector operations over [Re z; Im z]: the free part, then one axpy per input)
        let (d1, d2, ya) = (inp.tau_d1, inp.tau_d2, self.ya);
        let mut scal = [0.0; UPD];
        scal[0] = rn;
        scal[1] = ya;
        scal[2..2 + S].copy_from_slice(&psi);
        scal[2 + S..2 + 2 * S].copy_from_slice(&mu);
        scal[2 + 2 * S] = d1;
        scal[3 + 2 * S] = d2;
        update_modes(&co.upd, &co.e1r[..kk], &co.e1i[..kk], &scal, &mut self.zr[..kk], &mut self.zi[..kk]);
        self.ya *= co.ey[S - 2];
        self.out = outs[S - 2];
        self.psi0 = psi[S - 1];
        self.mu0 = mu[S - 1];
        self.prev = Some((h, psi, mu));
        if pfc {
            self.kcur = kg[S - 1].max(self.kcur);
        }
        Ok(err)
    }

    /// The number of modes (conjugate pairs once).
    pub fn modes(&self) -> usize {
        self.lam.len()
    }
}

/// The two per-mode loops of a step, compiled for the baseline target and, on x86-64, again
/// with AVX2 (four lanes instead of SSE2's two), chosen at run time. Each lane computes the
/// same operations in the same order (no reduction is reordered, no mul-add is fused), so
/// both give the same bits.
macro_rules! dispatch {
    ($(#[$m:meta])* fn $name:ident / $wide:ident ( $($a:ident : $t:ty),* ) $body:block) => {
        $(#[$m])*
        fn $name($($a: $t),*) {
            #[inline(always)]
            fn body($($a: $t),*) $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            unsafe fn $wide($($a: $t),*) {
                body($($a),*)
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above)
                return unsafe { $wide($($a),*) };
            }
            body($($a),*)
        }
    };
}

dispatch! {
    /// acc[q] += Σ_j Re(row_{j,q} z_j) for rows stored mode-major and split (ra/rb[j·w + q], w =
    /// acc.len()): the free responses at the dense-output samples, one pass over the modes.
    fn free_rows / free_rows_avx2(ra: &[f64], rb: &[f64], zr: &[f64], zi: &[f64], acc: &mut [f64]) {
        let w = acc.len();
        for ((a, b), (zr, zi)) in ra.chunks_exact(w).zip(rb.chunks_exact(w)).zip(zr.iter().zip(zi)) {
            for q in 0..w {
                acc[q] += a[q] * zr - b[q] * zi;
            }
        }
    }
}

dispatch! {
    /// [`free_rows`] for the NR stage rows: the accumulators, a fixed dozen, stay in registers
    /// (the general one keeps them in memory, which is slower for these rows).
    fn free_rows_stage / free_rows_stage_avx2(ra: &[f64], rb: &[f64], zr: &[f64], zi: &[f64], out: &mut [f64; NR]) {
        let mut acc = [0.0f64; NR];
        for ((a, b), (zr, zi)) in ra.chunks_exact(NR).zip(rb.chunks_exact(NR)).zip(zr.iter().zip(zi)) {
            for q in 0..NR {
                acc[q] += a[q] * zr - b[q] * zi;
            }
        }
        for q in 0..NR {
            out[q] += acc[q];
        }
    }
}

dispatch! {
    /// z ← e^{λh} z + Σ_q upd_q scal_q over [Re z; Im z] (`upd` holds the UPD inputs' rows, each
    /// 2·kk long, real parts then imaginary): the step-end update, one pass over the modes.
    fn update_modes / update_modes_avx2(upd: &[f64], e1r: &[f64], e1i: &[f64], scal: &[f64; UPD], zr: &mut [f64], zi: &mut [f64]) {
        let kk = zr.len();
        let rows: [&[f64]; UPD] = std::array::from_fn(|q| &upd[q * 2 * kk..(q + 1) * 2 * kk]);
        let (e1r, e1i, zi) = (&e1r[..kk], &e1i[..kk], &mut zi[..kk]);
        for j in 0..kk {
            let (a, b) = (zr[j], zi[j]);
            let mut nr = e1r[j] * a - e1i[j] * b;
            let mut ni = e1r[j] * b + e1i[j] * a;
            for q in 0..UPD {
                nr += rows[q][j] * scal[q];
                ni += rows[q][kk + j] * scal[q];
            }
            zr[j] = nr;
            zi[j] = ni;
        }
    }
}

/// The leading n × n block of a Newton matrix, factored (Gaussian elimination with partial
/// pivoting; the diagonal of U kept as reciprocals), for one or more right-hand sides.
struct Lu {
    a: [[f64; NR]; NR],
    piv: [usize; NR],
    n: usize,
}

impl Lu {
    /// Factors the leading n × n block of `a` in place; `n` is left 0 (nothing factored) on a
    /// zero or non-finite pivot.
    fn factor(&mut self, n: usize) {
        let n = n.min(NR);
        self.n = 0;
        let (a, piv) = (&mut self.a, &mut self.piv);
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
        self.n = n;
    }

    /// x with a x = b in the leading block (the rest of x is 0).
    fn solve(&self, b: &[f64; NR]) -> [f64; NR] {
        let (a, n) = (&self.a, self.n);
        let mut x = *b;
        // the factorization swapped whole rows (multipliers too): P first, then L
        for c in 0..n {
            x.swap(c, self.piv[c]);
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

/// What the driver reports to: the sampler of a run.
pub trait Output {
    /// The interval of the signal grid \[s\].
    fn signal_dt(&self) -> f64;
    /// The time of the signal sample `ahead` samples after the next one (0: the next), or ∞
    /// past the end of the run.
    fn signal_time(&self, ahead: usize) -> f64;
    /// The next time at which a field frame is due, or ∞.
    fn next_field(&self) -> f64;
    /// The next signal sample, inside a modal step that spans it (see [`Modal::dense_outputs`]).
    fn dense(&mut self, omega0: f64, omega_l: f64, o: &LoopOutputs, inp: &Inputs);
    /// An accepted Rodas4 step from (ta, xa, fa) to (tb, xb, fb): samples inside it by
    /// interpolation.
    #[allow(clippy::too_many_arguments)]
    fn interpolated(&mut self, ta: f64, xa: &[f64], fa: &[f64], tb: f64, xb: &[f64], fb: &[f64], inp: &Inputs);
    /// A modal step ended at t: the samples due at t, exactly.
    fn exact(&mut self, t: f64, m: &Modal, inp: &Inputs);
    /// The basis `m` is about to be dropped (a new decomposition, or the run ends): samples
    /// kept in its modal coordinates (the field) must be made now.
    fn flush(&mut self, m: &Modal);
}

/// Integrates the loop from `x` at t = 0 to the last breakpoint with the modal method, and
/// Rodas4 where the gain adapts or the loop has no usable modal basis. Returns the counters
/// (Rodas4's and the modal steps) and, if the state left `bound`, where it did.
pub fn integrate(
    cl: &ClosedLoop,
    sig: &super::signals::Signals,
    x: &mut [f64],
    tol: super::run_types::Tolerances,
    bound: f64,
    out: &mut dyn Output,
    cancel: &dyn Fn() -> bool,
) -> crate::error::Result<(super::run_types::Stats, Option<super::run_types::Divergence>)> {
    use super::integrate::{node_signal, LoopSegment};
    use super::rodas4::{Attempt, Rodas4, MAX_STEPS};
    use super::run_types::Divergence;
    use crate::error::Error;
    // Rodas4 (during adaptation) samples by Hermite interpolation: steps of one signal
    // interval at most (only modal steps span several)
    let dt = out.signal_dt();
    let mut seg = LoopSegment::new(cl, bound);
    let mut rodas = Rodas4::new(&seg, super::run_types::Tolerances { max_step: tol.max_step.min(dt), ..tol }.into());
    let mut modal: Option<Modal> = None;
    // an adaptive loop (λ-tracking) starts in Rodas4: a step of r at t = 0 makes |e| > λ almost
    // at once (scenario 1: at t = 0.053 s), and a decomposition at t = 0 would serve only until
    // then (an O(n²) decomposition for 0.05 s of modal steps); it hands over to the modal method
    // once the gain has held for `hold`, as after any adaptation
    let mut in_modal = !matches!(cl.controller, Controller::Pfc { .. });
    // no modal method before this time: a decomposition failed at a state (a nearly defective
    // eigenvalue at that gain and friction slope), so Rodas4 goes on and the next try comes
    // after `retry_after` (doubled after each failure); infinite if the loop has no modal
    // basis at all
    let mut modal_from = f64::NEG_INFINITY;
    let mut retry_after = 1.0;
    // back from Rodas4 once the gain has held (|e| ≤ λ) this long; doubled when a modal phase
    // ends soon after. A shorter hold goes back to the cheap modal steps sooner, at the risk
    // of a decomposition that the next adaptation makes useless; measured by
    // `pfclab bench --sim scenarios/scenario1-tracking.toml`
    let mut hold = 0.25;
    let mut rodas_since = 0.0;
    let mut modal_since = 0.0;
    let mut t = 0.0;
    // modal steps: up to dt·2^p ≤ max_step (spanning 2^p signal samples, which are made from the
    // step's collocation polynomials), and never past a field frame or a breakpoint
    let hmax = if tol.max_step >= dt {
        let mut hm = dt;
        while 2.0 * hm <= tol.max_step * (1.0 + 1e-9) && hm < MAX_SUB as f64 * dt {
            hm *= 2.0;
        }
        hm
    } else {
        tol.max_step
    };
    let mut h = hmax;
    let (mut msteps, mut mrejected, mut decomps) = (0usize, 0usize, 0usize);
    let mut field = vec![0.0; cl.shaft.n + 1];
    let mut prev_r = sig.at(0.0).r;
    let mut need_decomp = true;
    let mut last_decomp = f64::NEG_INFINITY;
    // the gain as the last modal step left it, when it last moved, and the modal steps taken
    // since (for the decomposition at a settled gain, [`SETTLE_DRIFT`])
    let mut k_seen = f64::NAN;
    let mut k_moved_at = 0.0;
    let mut steps_since_move = 0usize;
    // a decomposition for the settled gain is due, or was refused (until k moves again)
    let (mut settling, mut settle_refused) = (false, false);
    let t_final = sig.breakpoints().last().copied().unwrap_or(0.0);
    let finish = |rodas: &Rodas4, msteps: usize, mrejected: usize, decomps: usize| {
        let mut st = rodas.stats;
        st.steps += msteps;
        st.rejected += mrejected;
        st.modal_steps = msteps;
        st.decompositions = decomps;
        st
    };
    for &t_seg_end in sig.breakpoints() {
        let inp = sig.at(t);
        if let (true, Some(m)) = (in_modal, modal.as_mut()) {
            m.begin_segment(prev_r, &inp);
        } else {
            rodas.begin_segment(seg.at(&inp), x);
        }
        prev_r = inp.r;
        while t < t_seg_end {
            if in_modal {
                // a decomposition for the current gain
                let stale = need_decomp || modal.is_none();
                if stale {
                    need_decomp = false;
                    let decomp_before = std::mem::replace(&mut last_decomp, t);
                    let t_dec = std::time::Instant::now();
                    let made = Modal::new(cl, &inp, x, basis_tolerance(tol.rtol));
                    decomps += 1;
                    if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
                        eprintln!(
                            "modal: decomposition at t = {t:.4} took {:.2} ms",
                            t_dec.elapsed().as_secs_f64() * 1e3
                        );
                    }
                    let for_settled = std::mem::take(&mut settling);
                    match made {
                        Err(e) if for_settled && modal.is_some() => {
                            // the basis in use still serves (κ within DRIFT_LIMIT of its own): keep
                            // it, and try no other for this gain (it is as old as it was)
                            settle_refused = true;
                            last_decomp = decomp_before;
                            if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
                                eprintln!("modal: no decomposition for the settled gain at t = {t}: {}; the one in use goes on", e.reason);
                            }
                        }
                        made => {
                            if let Some(old) = modal.as_ref() {
                                out.flush(old);
                            }
                            modal = match made {
                                Ok(m) => {
                                    retry_after = 1.0;
                                    Some(m)
                                }
                                Err(e) => {
                                    modal_from = if e.permanent { f64::INFINITY } else { t + retry_after };
                                    if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
                                        eprintln!(
                                            "modal: no decomposition at t = {t}: {}; Rodas4 until t = {modal_from}",
                                            e.reason
                                        );
                                    }
                                    retry_after *= 2.0;
                                    None
                                }
                            };
                        }
                    }
                }
                let Some(m) = modal.as_mut() else {
                    in_modal = false;
                    rodas_since = t;
                    rodas.begin_segment(seg.at(&inp), x);
                    continue;
                };
                let ts = out.signal_time(0);
                let tf = out.next_field().min(t_seg_end);
                let mut target = ts.min(tf);
                let rest = target - t;
                let (mut hh, mut to_target) = if h >= rest * (1.0 - 1e-9) { (rest, true) } else { (h, false) };
                // on the signal grid (the sample at t is taken): span 2^p samples if h allows,
                // up to the next frame or breakpoint
                let mut sub = 1;
                if h >= 2.0 * dt * (1.0 - 1e-9) && (ts - t - dt).abs() <= 1e-6 * dt {
                    while (2 * sub) as f64 * dt <= h * (1.0 + 1e-9) && out.signal_time(2 * sub - 1) <= tf + 1e-9 * dt {
                        sub *= 2;
                    }
                    if sub > 1 {
                        target = out.signal_time(sub - 1);
                        (hh, to_target) = (target - t, true);
                    }
                }
                match m.step(cl, &inp, hh, tol.rtol, tol.atol, sub) {
                    Ok(err) => {
                        msteps += 1;
                        // the next step: grow by doubling at most, never beyond the cap
                        let grow = if err == 0.0 { 2.0 } else { (0.9 * err.powf(-1.0 / S as f64)).min(2.0) };
                        if hh >= h * (1.0 - 1e-9) || grow < 1.0 {
                            h = ladder(hh * grow, hmax);
                        }
                        let t_end = if to_target { target } else { t + hh };
                        // the bound is checked before the step's samples are taken: a step that
                        // leaves it (or ends in NaN) adds no row to the trace
                        let (w0, wl) = m.speeds();
                        let diverged = if !(w0.abs() <= bound) {
                            Some((0, w0))
                        } else if !(wl.abs() <= bound) {
                            Some((cl.shaft.n, wl))
                        } else if !(m.speed_bound() <= bound) {
                            m.field(&mut field);
                            field.iter().enumerate().find(|(_, v)| !(v.abs() <= bound)).map(|(i, v)| (i, *v))
                        } else {
                            None
                        };
                        if let Some((i, v)) = diverged {
                            m.write_state(cl, &inp, x);
                            out.flush(m);
                            return Ok((
                                finish(&rodas, msteps, mrejected, decomps),
                                Some(Divergence { signal: node_signal(i, cl.shaft.n), t: t_end, value: v }),
                            ));
                        }
                        for (w0, wl, o) in m.dense_outputs(&inp) {
                            out.dense(w0, wl, &o, &inp);
                        }
                        t = t_end;
                        out.exact(t, m, &inp);
                        steps_since_move += 1;
                        if m.kcur != k_seen {
                            (k_seen, k_moved_at, steps_since_move, settle_refused) = (m.kcur, t, 0, false);
                        }
                        if !settle_refused
                            && settled_pays(
                                m.drift(m.kcur),
                                t - k_moved_at,
                                t - last_decomp,
                                steps_since_move,
                                t_final - t,
                                m.dim,
                            )
                        {
                            if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
                                eprintln!("modal: the gain has held since t = {k_moved_at:.4}, κ {:.3} from the decomposition's: a new one at t = {t:.4}", m.drift(m.kcur));
                            }
                            m.write_state(cl, &inp, x);
                            need_decomp = true;
                            settling = true;
                        }
                        if msteps % 64 == 0 && cancel() {
                            return Err(Error::Cancelled);
                        }
                        if msteps + rodas.stats.steps > MAX_STEPS {
                            return Err(Error::Simulation {
                                t,
                                reason: "more than 2e7 steps; tolerances too tight?".into(),
                            });
                        }
                    }
                    Err(Refusal::Shorter(hn)) => {
                        mrejected += 1;
                        h = ladder(hn, hmax);
                        if h < 1e-12 * (1.0 + t) {
                            return Err(Error::Simulation {
                                t,
                                reason: format!("modal step size underflow (h = {h:.3e} s) at the friction term"),
                            });
                        }
                    }
                    Err(Refusal::Adapting) => {
                        // the gain has moved far from the decomposition's: a new one if the last
                        // is old enough, else Rodas4 through the adaptation
                        m.write_state(cl, &inp, x);
                        if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
                            eprintln!("modal: the gain adapts at t = {t:.4} (decomposition of t = {last_decomp:.4})");
                        }
                        if t - last_decomp >= 1.0 {
                            need_decomp = true;
                            continue;
                        }
                        if t - modal_since < 4.0 * hold {
                            hold = (hold * 2.0).min(5.0);
                        } else {
                            hold = 0.25;
                        }
                        in_modal = false;
                        rodas_since = t;
                        rodas.h = rodas.h.min(h);
                        rodas.begin_segment(seg.at(&inp), x);
                    }
                }
            } else {
                let mut on_step = |ta: f64, xa: &[f64], fa: &[f64], tb: f64, xb: &[f64], fb: &[f64]| {
                    out.interpolated(ta, xa, fa, tb, xb, fb, &inp);
                };
                match rodas.attempt(seg.at(&inp), &mut t, t_seg_end, x, &mut on_step)? {
                    Attempt::Rejected => {}
                    Attempt::Diverged(d) => {
                        if let Some(m) = modal.as_ref() {
                            out.flush(m);
                        }
                        return Ok((finish(&rodas, msteps, mrejected, decomps), Some(d)));
                    }
                    Attempt::Accepted => {
                        if rodas.stats.steps.is_multiple_of(64) && cancel() {
                            return Err(Error::Cancelled);
                        }
                        if msteps + rodas.stats.steps > MAX_STEPS {
                            return Err(Error::Simulation {
                                t,
                                reason: "more than 2e7 steps; tolerances too tight?".into(),
                            });
                        }
                        // back to the modal method once the gain has stopped (|e| ≤ λ) for `hold`
                        if t >= modal_from && t - rodas_since >= hold && t < t_seg_end {
                            let o = cl.outputs(&inp, x);
                            let adapting = match &cl.controller {
                                Controller::Pfc { lambda, .. } => o.e.abs() > *lambda * (1.0 - 1e-9),
                                _ => false,
                            };
                            if !adapting {
                                in_modal = true;
                                modal_since = t;
                                h = ladder(rodas.h.max(1e-6), hmax);
                                // the decomposition serves while κ(k) is within DRIFT_LIMIT of its own
                                let k = cl.gain_index().map_or(0.0, |i| x[i]);
                                match modal.as_mut() {
                                    Some(m) if m.drift(k) <= DRIFT_LIMIT => m.set_state(cl, &inp, x),
                                    _ => need_decomp = true,
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    if let (true, Some(m)) = (in_modal, modal.as_ref()) {
        let inp = sig.at(t);
        m.write_state(cl, &inp, x);
    }
    if let Some(m) = modal.as_ref() {
        out.flush(m);
    }
    if std::env::var_os("PFCLAB_DEBUG_MODAL").is_some() {
        let builds = modal.as_ref().map_or(0, |m| m.coeff_builds);
        eprintln!("modal: {msteps} modal steps ({mrejected} rejected), {} Rodas4 steps, {decomps} decompositions, {builds} coefficient sets in the last", rodas.stats.steps);
    }
    Ok((finish(&rodas, msteps, mrejected, decomps), None))
}

/// Whether a decomposition at the settled gain pays ([`SETTLE_DRIFT`], [`settle_cost`]): κ is
/// `drift` from κ_ref, k has held for `held` seconds over `steps` modal steps, the last
/// decomposition is `age` seconds old and `rest` seconds of the run are left.
fn settled_pays(drift: f64, held: f64, age: f64, steps: usize, rest: f64, dim: usize) -> bool {
    if !(drift > SETTLE_DRIFT && held >= SETTLE_HOLD && age >= SETTLE_HOLD && rest > 0.0) {
        return false;
    }
    let rate = steps as f64 / held;
    0.5 * rate * rest > settle_cost(dim)
}

/// The largest step hmax / 2^j not above h.
fn ladder(h: f64, hmax: f64) -> f64 {
    let mut s = hmax;
    while s > h && s > 1e-14 {
        s *= 0.5;
    }
    s
}

/// The unit tests' basis tolerance, if one is set (none outside them).
#[cfg(not(test))]
fn tolerance_override() -> Option<f64> {
    None
}

#[cfg(test)]
fn tolerance_override() -> Option<f64> {
    tests::BASIS_TOLERANCE.with(|b| b.get())
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        /// A basis tolerance for the tests of this thread (to refuse every basis).
        pub(super) static BASIS_TOLERANCE: std::cell::Cell<Option<f64>> = const { std::cell::Cell::new(None) };
    }

    /// A decomposition the basis check refuses hands the run to Rodas4, and the modal method is
    /// tried again 1, 2, 4 … s later, not given up: with every basis refused (a tolerance no
    /// basis meets) scenario 1 at n = 50 over 20 s is tried at the handover (t = 0.30 s) and
    /// then at ≈ 1.3, 3.3, 7.3 and 15.3 s, and agrees with the Rodas4 run (whose steps are not
    /// cut to the signal grid, so not bit for bit).
    #[test]
    fn a_refused_basis_is_tried_again_later() {
        use crate::scenario::{Method, Scenario};
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join("scenario1-tracking.toml");
        let mut sc = Scenario::from_file(&path).unwrap();
        sc.plant.n = 50;
        sc.sim.t_end = 20.0;
        let ctrl = crate::sim::controller_for(&sc).unwrap();
        BASIS_TOLERANCE.with(|b| b.set(Some(0.0)));
        let refused = crate::sim::simulate(&sc, ctrl.clone(), "refused");
        BASIS_TOLERANCE.with(|b| b.set(None));
        let refused = refused.unwrap();
        assert_eq!((refused.stats.modal_steps, refused.stats.decompositions), (0, 5), "{:?}", refused.stats);
        let mut r4 = sc.clone();
        r4.sim.method = Method::Rodas4;
        let rodas = crate::sim::simulate(&r4, ctrl.clone(), "rodas4").unwrap();
        assert_eq!(refused.trace.t.len(), rodas.trace.t.len());
        let d = |a: &[f64], b: &[f64]| a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let (d0, dl) = (d(&refused.trace.omega0, &rodas.trace.omega0), d(&refused.trace.omega_l, &rodas.trace.omega_l));
        assert!(d0 < 1e-4 && dl < 1e-4, "against Rodas4 alone: φ̇₀ {d0:e}, φ̇_L {dl:e}");
        // and with the check as it is, the same run is modal after the handover
        let modal = crate::sim::simulate(&sc, ctrl, "modal").unwrap();
        assert!(modal.stats.modal_steps > 0 && modal.stats.decompositions >= 1, "{:?}", modal.stats);
    }

    /// The left eigenvectors of a balanced loop, kept as a row scale (w_j = S D⁻² v_j / s_j,
    /// [`Left::Scaled`]), are the dual basis of the right ones: w_jᵀ v_k = δ_jk over the modes
    /// kept (scenario 1's λ-tracking loop at n = 20, k = 8 000), and a state projected onto
    /// them comes back.
    #[test]
    fn the_scaled_left_eigenvectors_are_the_dual_basis() {
        use crate::scenario::Scenario;
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join("scenario1-tracking.toml");
        let mut sc = Scenario::from_file(&path).unwrap();
        sc.plant.n = 20;
        let ctrl = crate::sim::controller_for(&sc).unwrap();
        let cl = ClosedLoop::new(
            crate::model::shaft::Shaft::new(&sc.plant),
            crate::model::friction::Friction::from(&sc.friction),
            ctrl,
        );
        let mut x = cl.initial_state(1.0);
        x[cl.gain_index().unwrap()] = 8000.0;
        let inp = crate::sim::signals::Signals::new(&sc, sc.sim.t_end).at(0.0);
        let m = Modal::new(&cl, &inp, &x, 1e-9).unwrap();
        assert!(matches!(m.left, Left::Scaled { .. }), "scenario 1's loop is balanced");
        let (kk, dim) = (m.lam.len(), m.dim);
        let mut worst = 0.0f64;
        for j in 0..kk {
            for k in 0..kk {
                let p: C64 = (0..dim).map(|i| m.w_at(j, i) * m.v[k * dim + i]).sum();
                worst = worst.max((p - if j == k { 1.0 } else { 0.0 }).norm());
            }
        }
        assert!(worst < 1e-9, "max |w_jᵀ v_k − δ_jk| = {worst:e}");
        let xi: Vec<f64> = (0..dim).map(|i| (0.3 * i as f64).cos()).collect();
        let mut back = Modal::new(&cl, &inp, &x, 1e-9).unwrap();
        back.set_z(&back.project(&xi));
        let e = back.reconstruct().iter().zip(&xi).fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        assert!(e < 1e-10, "the state comes back to {e:e}");
    }

    /// φ_k(z) = Σ_j z^j / (j + k)! by a long series (no cancellation, any |z| here).
    fn phi_series(z: C64, k: usize) -> C64 {
        let mut term = C64::new(1.0 / fact(k), 0.0);
        let mut sum = term;
        for j in 1..80 {
            term = term * z / (j + k) as f64;
            sum += term;
        }
        sum
    }

    /// The interleaved inverse iterations give each eigenvalue's own eigenvector (residual
    /// within the 1e-9·‖T‖ they promise, parallel to the scalar iteration's), for a count of
    /// eigenvalues that is not a multiple of the lanes, on a shaft-like matrix.
    #[test]
    fn interleaved_eigenvectors_match_the_scalar_ones() {
        let m = 61;
        let lower: Vec<f64> = (0..m - 1).map(|i| -1.0 - 0.3 * (i as f64 * 0.37).sin()).collect();
        let upper: Vec<f64> = (0..m - 1).map(|i| 2.0 + 0.5 * (i as f64 * 0.91).cos()).collect();
        let diag: Vec<f64> = (0..m).map(|i| if i % 2 == 0 { -0.02 * (1.0 + (i as f64).sqrt()) } else { 0.0 }).collect();
        let t = Tridiag { lower: lower.clone(), diag: diag.clone(), upper: upper.clone() };
        let lams: Vec<C64> = t.eigenvalues().unwrap().into_iter().filter(|z| z.im >= 0.0).take(2 * LANES + 3).collect();
        assert_eq!(lams.len(), 2 * LANES + 3);
        let norm = 4.0;
        let mut batch = vec![C64::new(0.0, 0.0); lams.len() * m];
        eigvecs_into(&lower, &diag, &upper, &lams, norm, &mut batch).expect("eigenvectors");
        for (lam, v) in lams.iter().zip(batch.chunks(m)) {
            assert!(residual(&lower, &diag, &upper, *lam, v) <= 1e-9 * norm, "λ = {lam}");
            let w = eigvec(&lower, &diag, &upper, *lam, norm).expect("the scalar one");
            // parallel: |vᴴw| = |v| |w|
            let vw = v.iter().zip(&w).fold(C64::new(0.0, 0.0), |a, (x, y)| a + x.conj() * y).norm();
            let (nv, nw) = (
                v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt(),
                w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt(),
            );
            assert!((vw / (nv * nw) - 1.0).abs() < 1e-9, "λ = {lam}: cos = {}", vw / (nv * nw));
        }
    }

    /// The Newton matrix's LU solves a system that needs row swaps at every column (the
    /// largest entry of each column below the diagonal), in the leading block only.
    #[test]
    fn lu_solves_with_pivoting() {
        let n = 8;
        let mut a = [[0.0; NR]; NR];
        for r in 0..n {
            for c in 0..n {
                a[r][c] = 0.1 * ((r * 7 + c * 3) % 5) as f64 + if r == (c + 3) % n { 5.0 } else { 0.0 };
            }
        }
        let b: [f64; NR] = std::array::from_fn(|i| if i < n { 1.0 + i as f64 } else { 7.0 });
        let mut lu = Lu { a, piv: [0; NR], n: 0 };
        lu.factor(n);
        assert_eq!(lu.n, n);
        assert!((0..n).any(|c| lu.piv[c] != c), "the test needs row swaps");
        let x = lu.solve(&b);
        for r in 0..n {
            let ax: f64 = (0..n).map(|c| a[r][c] * x[c]).sum();
            assert!((ax - b[r]).abs() < 1e-12, "row {r}: {ax} vs {}", b[r]);
        }
        assert!(x[n..].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn phi_functions_match_their_series_on_both_branches() {
        // inside |z| < 1 (downward recurrence) and outside (upward), including near the switch
        for &(re, im) in &[(0.3, 0.0), (-0.7, 0.5), (0.0, 0.999), (0.0, 1.001), (-1.5, 2.0), (-3.0, 0.1), (0.9, -0.4)] {
            let z = C64::new(re, im);
            let p = phis(z);
            for k in 0..=S {
                let want = phi_series(z, k);
                let err = (p[k] - want).norm() / want.norm();
                assert!(err < 1e-12, "φ_{k}({z}) = {} vs {want}: relative error {err:e}", p[k]);
            }
        }
    }
}
