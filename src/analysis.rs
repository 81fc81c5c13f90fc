//! The analysis pipeline: linearization (10)-(11), poles and zeros (14)-(15), frequency
//! response, modal truncation, PFC design (20) with ASPR checks, root loci, and the
//! pole–zero sweep over k_fr (Fig. 2 right). Plain structs in, plain structs out.

use crate::design::pfc::{self, AsprCheck, Pfc};
use crate::error::{Error, Result};
use crate::linear::freq::{self, Bode};
use crate::linear::locus::{stable_intervals, Tracker};
use crate::linear::nyquist::GainStability;
use crate::linear::periodic::Corner;
use crate::linear::poly;
use crate::linear::reduce::{modal_truncation, residues, Reduced};
use crate::linear::statespace::{StateSpace, TridiagSiso};
use crate::linear::tf::{Locus, TransferFunction};
use crate::linear::tridiag::{EigMethod, MethodCounts, Tridiag, C64};
use crate::model::friction::Friction;
use crate::model::shaft::{Shaft, VelocityModel};
use crate::scenario::{Linearize, Scenario};
use std::time::Instant;

/// The slope the linearization uses and where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slope {
    /// k_fr of (10)-(11) [N m s].
    pub kfr: f64,
    /// How it was chosen.
    pub source: Linearize,
    /// The operating speed [rad/s] when the slope came from (4).
    pub speed: Option<f64>,
}

/// The slope chosen by the scenario: the design slope or the slope of (4) at a speed
/// ([two meanings of k_fr](crate::model::choices#design-slope-and-tanh-steepness)).
pub fn design_slope(sc: &Scenario) -> Slope {
    match sc.design.linearize {
        Linearize::DesignSlope => Slope { kfr: sc.design.design_slope, source: Linearize::DesignSlope, speed: None },
        Linearize::OperatingSpeed => {
            let w = sc.design.operating_speed;
            Slope { kfr: Friction::from(&sc.friction).slope(w), source: Linearize::OperatingSpeed, speed: Some(w) }
        }
    }
}

/// The PFC design and the reduced ASPR check.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub pfc: Pfc,
    pub aspr_reduced: AsprCheck,
    /// L_d(s) of (20), from the scenario's factors, highest power first.
    pub ld: Vec<f64>,
}

/// What must be recomputed on every parameter change (the fast part: the eigenvalues O(n) by
/// the transfer form, the residues of the reduction O(n²)).
#[derive(Debug, Clone)]
pub struct Core {
    pub slope: Slope,
    pub shaft: Shaft,
    /// Linearized plant (10)-(11), velocity realization (angle mode left out,
    /// [the angle mode](crate::model::choices#the-angle-mode)).
    pub plant: VelocityModel,
    /// Relative degree by (15).
    pub relative_degree: usize,
    /// C B: the plant's high-frequency gain.
    pub hf_gain: f64,
    /// All 2n + 1 poles.
    pub poles: Vec<C64>,
    /// All 2n finite zeros.
    pub zeros: Vec<C64>,
    /// Residues of P at its poles.
    pub residues: Vec<C64>,
    /// Modal truncation to n_r.
    pub reduced: Reduced,
    /// PFC design, or why it failed (the rest of the analysis stands without it).
    pub design: std::result::Result<Design, Error>,
    /// Wall time of this stage \[ms\].
    pub wall_ms: f64,
}

/// Linearize, poles, zeros, reduction, PFC: the per-slider-move analysis.
pub fn core(sc: &Scenario) -> Result<Core> {
    let t0 = Instant::now();
    sc.validate()?;
    let slope = design_slope(sc);
    let shaft = Shaft::new(&sc.plant);
    let plant = shaft.velocity_realization(slope.kfr);
    let relative_degree = plant
        .relative_degree()
        .ok_or_else(|| Error::Degenerate("the plant's transfer function is identically zero".into()))?;
    // one after the other, not side by side (rayon::join): with the transfer-form
    // eigenvalues both are short, and a join costs more than it saves, most of all in the
    // app, whose worker is not a pool thread (the core's time: `pfclab bench`; the app's core
    // and controller: `pfclab bench --gui`)
    let poles = plant.poles()?;
    let zeros = plant.zeros()?;
    let res = residues(plant.b0, &poles, &zeros);
    let reduced = modal_truncation(&poles, &res, sc.design.reduced_order, sc.design.mode_selection)?;
    let ld = pfc::ld_from_factors(&sc.design.ld_factors);
    let designed = match &sc.design.given_pfc {
        Some(g) => pfc::given(
            &poly::scale(&pfc::ld_from_factors(&g.num_factors), g.gain),
            &pfc::ld_from_factors(&g.den_factors),
        ),
        None => pfc::design(&reduced.num, &reduced.den, &ld),
    };
    let design = designed.and_then(|p| {
        let aspr_reduced = pfc::aspr_reduced(&reduced.num, &reduced.den, &p)?;
        Ok(Design { pfc: p, aspr_reduced, ld: ld.clone() })
    });
    Ok(Core {
        slope,
        shaft,
        relative_degree,
        hf_gain: plant.b0,
        plant,
        poles,
        zeros,
        residues: res,
        reduced,
        design,
        wall_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// State space of F(s) (controllable canonical form).
pub fn pfc_statespace(p: &Pfc) -> Result<StateSpace> {
    StateSpace::from_tf(&p.num, &p.den)
}

/// The full-order augmented plant P + F (dense), F from the reduced design.
pub fn augmented_full(core: &Core, p: &Pfc) -> Result<StateSpace> {
    Ok(core.plant.to_dense().parallel(&pfc_statespace(p)?))
}

/// ASPR check of the full-order P + F with the same F: the zeros of (19) as the eigenvalues
/// of the tridiagonal zero dynamics ([`pfc_zero_dynamics`], O(n)); where F has no tridiagonal
/// form or the high-frequency gain C B̃ = b₀ + h nearly cancels, the dense zeros of P + F
/// (O(n³)) instead ([`aspr_full_with_method`] says which).
pub fn aspr_full(core: &Core, p: &Pfc) -> Result<AsprCheck> {
    aspr_full_with_method(core, p).map(|(c, _)| c)
}

/// [`aspr_full`] and how its zeros were found: the method of the tridiagonal eigenvalues, or
/// [`EigMethod::Dense`] for the dense zeros of P + F.
pub fn aspr_full_with_method(core: &Core, p: &Pfc) -> Result<(AsprCheck, EigMethod)> {
    let f = pfc_statespace(p)?;
    if let Ok(tf) = f.tridiagonal_form() {
        if let Some((z, nu, hf)) = pfc_zero_dynamics(&core.plant, &tf) {
            let (zeros, how) = z.eigenvalues_with_method()?;
            return Ok((AsprCheck::new(zeros, nu, hf), how));
        }
    }
    let ss = core.plant.to_dense().parallel(&f);
    // the zeros: a QR factorization and a Schur decomposition, ≈ two eigenvalue problems
    dense_budget("the full-order ASPR check", core.shaft.n, ss.order(), 2)?;
    let nu = ss.relative_degree().ok_or_else(|| Error::Degenerate("P + F is identically zero".into()))?;
    let hf = ss.hf_gain().unwrap_or(0.0);
    Ok((AsprCheck::new(ss.zeros()?, nu, hf), EigMethod::Dense))
}

/// The zero dynamics of P̃ = P + F (19) as a tridiagonal matrix, with the relative degree ν
/// and the high-frequency gain of P̃; its eigenvalues are the zeros of P̃ (14).
///
/// P has B = b₀ e₀ and C = e₀ (ω₀), F its tridiagonal form, realized as ẋ_F = T x_F + e_m u,
/// y_F = h x_F,m + D_F u. With D_F ≠ 0 (ν = 0) the zeros are the poles of the loop closed by
/// u = −(ω₀ + h x_F,m)/D_F, [`pfc_closed_loop`] in its limit κ = 1/D_F, tridiagonal in the
/// ordering x_F, ω₀, θ₀, ω₁, …. With D_F = 0, ν = 1 and C B̃ = b₀ + h: holding
/// ỹ = ω₀ + h x_F,m ≡ 0 takes u = −(a₀₀ ω₀ + a₀₁ θ₀ + h (t_{m,m−1} x_F,m−1 + t_mm x_F,m)) / (b₀ + h)
/// and ω₀ = −h x_F,m, so that on the states x_F, θ₀, ω₁, … (ω₀ eliminated) the dynamics are
/// tridiagonal again: F's rows but the last, the row of x_F,m
/// (b₀ t_{m,m−1}, (b₀ t_mm + h a₀₀), −a₀₁)/(b₀ + h), the row of θ₀ (−h a₁₀, a₁₁, a₁₂), and
/// A's rows from ω₁ on. `None` if C B̃ vanishes against its parts (|b₀ + h| ≤ 1e-10 (|b₀| + |h|):
/// a relative degree above 1, left to the dense zeros).
pub fn pfc_zero_dynamics(plant: &VelocityModel, f: &TridiagSiso) -> Option<(Tridiag, usize, f64)> {
    let a = &plant.a;
    let m = f.t.dim();
    let np = a.dim();
    if np < 2 || !plant.b0.is_finite() || !f.h.is_finite() || !f.d.is_finite() {
        return None;
    }
    if f.d != 0.0 {
        // u = −κ (ω₀ + h x_F,m) with κ = 1/D_F: the loop of `pfc_closed_loop` at g → ∞
        return Some((closed_loop_at(plant, f, 1.0 / f.d), 0, f.d));
    }
    let (b0, h) = (plant.b0, f.h);
    let cb = b0 + h;
    if !(cb.abs() > 1e-10 * (b0.abs() + h.abs())) || m == 0 {
        return None;
    }
    let t = &f.t;
    // x_F,1 … x_F,m−1: T's rows; x_F,m; θ₀; ω₁ …
    let mut diag = Vec::with_capacity(m + np - 1);
    let mut lower = Vec::with_capacity(m + np - 2);
    let mut upper = Vec::with_capacity(m + np - 2);
    diag.extend_from_slice(&t.diag[..m - 1]);
    lower.extend_from_slice(&t.lower[..m.saturating_sub(2)]);
    upper.extend_from_slice(&t.upper[..m - 1]);
    if m > 1 {
        lower.push(b0 * t.lower[m - 2] / cb);
    }
    diag.push((b0 * t.diag[m - 1] + h * a.diag[0]) / cb);
    upper.push(-a.upper[0] / cb);
    lower.push(-h * a.lower[0]);
    diag.extend_from_slice(&a.diag[1..]);
    upper.extend_from_slice(&a.upper[1..]);
    lower.extend_from_slice(&a.lower[1..]);
    Some((Tridiag { lower, diag, upper }, 1, cb))
}

/// Largest real part.
pub fn abscissa(v: &[C64]) -> f64 {
    v.iter().map(|x| x.re).fold(f64::NEG_INFINITY, f64::max)
}

/// Closed-loop state matrix of the PI loop (16) on the full linear model, tridiagonal in the
/// ordering x_I, ω₀, θ₀, ω₁, …: u = k_P (e + x_I / T_I), ẋ_I = e, e = r − y.
pub fn pi_closed_loop(plant: &VelocityModel, kp: f64, ti: f64) -> Tridiag {
    let a = &plant.a;
    let mut diag = Vec::with_capacity(a.dim() + 1);
    diag.push(0.0);
    diag.extend_from_slice(&a.diag);
    diag[1] -= kp * plant.b0;
    let mut upper = vec![-1.0];
    upper.extend_from_slice(&a.upper);
    let mut lower = vec![kp * plant.b0 / ti];
    lower.extend_from_slice(&a.lower);
    Tridiag { lower, diag, upper }
}

/// Closed-loop state matrix of λ-tracking at a constant gain on the full-order augmented
/// plant (19): u = sign·k·e, e = y_r − ỹ, ỹ = y + F u (25)-(26), with F in its tridiagonal
/// form ([`StateSpace::tridiagonal_form`]). With y = ω₀ and F fed by u, the loop couples F's
/// last state to ω₀ only, so in the ordering x_F, ω₀, θ₀, ω₁, … the matrix is tridiagonal
/// and its eigenvalues cost O(n) (O(n²) where the QL is needed). With κ = sign·k/(1 + sign·k·D_F):
/// u = κ (y_r − ω₀ − x_F,m), so ẋ_F = T x_F + h e_m u and ω̇₀ gets b₀ u.
pub fn pfc_closed_loop(plant: &VelocityModel, f: &TridiagSiso, sign: f64, k: f64) -> Result<Tridiag> {
    let g = sign * k;
    let den = 1.0 + g * f.d;
    if den == 0.0 || !den.is_finite() {
        return Err(Error::Degenerate(format!(
            "the loop u = sign·k·e with k = {k} has no solution for u (1 + sign·k·D_F = 0)"
        )));
    }
    Ok(closed_loop_at(plant, f, g / den))
}

/// The state matrix of [`pfc_closed_loop`] for u = κ (y_r − ω₀ − h x_F,m), in the ordering
/// x_F, ω₀, θ₀, ω₁, … (tridiagonal).
fn closed_loop_at(plant: &VelocityModel, f: &TridiagSiso, kappa: f64) -> Tridiag {
    let a = &plant.a;
    let m = f.t.dim();
    let mut diag = f.t.diag.clone();
    if let Some(last) = diag.last_mut() {
        *last -= kappa * f.h;
    }
    diag.extend_from_slice(&a.diag);
    diag[m] -= plant.b0 * kappa;
    let mut lower = f.t.lower.clone();
    let mut upper = f.t.upper.clone();
    if m > 0 {
        lower.push(-plant.b0 * kappa); // row ω₀, column x_F,m
        upper.push(-kappa * f.h); // row x_F,m, column ω₀
    }
    lower.extend_from_slice(&a.lower);
    upper.extend_from_slice(&a.upper);
    Tridiag { lower, diag, upper }
}

/// The parameter in which the characteristic polynomial of [`pfc_closed_loop`] is linear:
/// κ = sign·k/(1 + sign·k·D_F) (det(sI − A_cl) = D(s) + κ N(s)).
fn pfc_kappa(f: &TridiagSiso, sign: f64, k: f64) -> f64 {
    let g = sign * k;
    g / (1.0 + g * f.d)
}

/// The spectra of the full-order λ-tracking loop u = sign·k·e on P + F over `gains`
/// (ascending), with how they were found: with F's tridiagonal form each continued from the
/// last ([`Tracker`], O(n) per gain); if F has none (Lanczos breakdown), the dense closed loop
/// A − sign·k·B C of P + F at each gain (O(n³) each, counted as [`EigMethod::Dense`]).
/// `check` runs before each gain.
pub fn pfc_spectra(
    plant: &VelocityModel,
    f: &StateSpace,
    sign: f64,
    gains: &[f64],
    check: &dyn Fn() -> Result<()>,
) -> Result<(Locus, MethodCounts)> {
    let mut poles = Vec::with_capacity(gains.len());
    match f.tridiagonal_form() {
        Ok(tf) => {
            let mut tr = Tracker::new();
            for &k in gains {
                check()?;
                poles.push(tr.spectrum(pfc_kappa(&tf, sign, k), &pfc_closed_loop(plant, &tf, sign, k)?)?);
            }
            Ok((Locus { gains: gains.to_vec(), poles }, tr.counts))
        }
        Err(_) => {
            let ss = plant.to_dense().parallel(f);
            dense_budget("the full-order root locus", plant.a.dim() / 2, ss.order(), gains.len())?;
            let mut counts = MethodCounts::default();
            for &k in gains {
                check()?;
                poles.push(crate::linear::tridiag::conjugate_pairs(crate::linear::tridiag::dense_eigenvalues(
                    &ss.closed_loop_a(sign * k),
                )?));
                counts.add(EigMethod::Dense);
            }
            Ok((Locus { gains: gains.to_vec(), poles }, counts))
        }
    }
}

/// The spectra of the PI loop (16) on the full model over the k_P of `gains` (ascending),
/// each continued from the last ([`Tracker`]; the characteristic polynomial is linear in k_P).
/// `check` runs before each gain.
pub fn pi_spectra(
    plant: &VelocityModel,
    ti: f64,
    gains: &[f64],
    check: &dyn Fn() -> Result<()>,
) -> Result<(Locus, MethodCounts)> {
    let mut tr = Tracker::new();
    let mut poles = Vec::with_capacity(gains.len());
    for &k in gains {
        check()?;
        poles.push(tr.spectrum(k, &pi_closed_loop(plant, k, ti))?);
    }
    Ok((Locus { gains: gains.to_vec(), poles }, tr.counts))
}

/// The eigenvalues of the full-order λ-tracking loop at the gain k ([`pfc_closed_loop`]), for
/// F given as a state space: O(n) through the tridiagonal form; if F has none (Lanczos
/// breakdown), the dense closed loop A − sign·k·B C of P + F (O(n³)).
pub(crate) fn pfc_closed_loop_poles(plant: &VelocityModel, f: &StateSpace, sign: f64, k: f64) -> Result<Vec<C64>> {
    match f.tridiagonal_form() {
        Ok(tf) => pfc_closed_loop(plant, &tf, sign, k)?.eigenvalues(),
        Err(_) => crate::linear::tridiag::dense_eigenvalues(&plant.to_dense().parallel(f).closed_loop_a(sign * k)),
    }
}

/// Closed-loop poles of the PI loop (16) on the full model for each k_P (root locus of Fig. 4;
/// [`pi_spectra`] for ascending gains, each gain by itself otherwise).
pub(crate) fn rlocus_pi(plant: &VelocityModel, ti: f64, gains: &[f64]) -> Result<Locus> {
    if gains.windows(2).all(|w| w[0] < w[1]) {
        return pi_spectra(plant, ti, gains, &|| Ok(())).map(|(l, _)| l);
    }
    Locus::new(gains, |k| pi_closed_loop(plant, k, ti).eigenvalues())
}

/// The reduced augmented plant P̃_r = P_r + F (19) as one transfer function N/Dn.
pub(crate) fn reduced_augmented(core: &Core, d: &Design) -> TransferFunction {
    pfc::augmented(&core.reduced.num, &core.reduced.den, &d.pfc)
}

/// Closed-loop poles of the reduced P̃ under u = sign·k·e for each gain (Fig. 9): the roots
/// of Dn + sign·k·N ([`TransferFunction::closed_loop`]).
pub(crate) fn rlocus_pfc_reduced(core: &Core, d: &Design, gains: &[f64]) -> Result<Locus> {
    reduced_augmented(core, d).locus(d.aspr_reduced.feedback_sign(), gains)
}

/// Stable k intervals of the reduced λ-tracking loop on P̃_r (root-locus scan over
/// `analysis.k_range`; roots of Dn + sign·k·N).
pub(crate) fn reduced_k_stable(sc: &Scenario, core: &Core, d: &Design) -> Result<Vec<(f64, f64)>> {
    let ap = &sc.analysis;
    let sign = d.aspr_reduced.feedback_sign();
    let p_tilde = reduced_augmented(core, d);
    stable_intervals(ap.k_range[0], ap.k_range[1], ap.locus_points_per_decade, &mut |k| {
        Ok(abscissa(&p_tilde.closed_loop(k, sign).poles()?))
    })
}

/// Gain thresholds from the root loci (items 7a, 7b).
#[derive(Debug, Clone, PartialEq)]
pub struct Thresholds {
    /// Stable k_P intervals of the PI loop (16) with T_I, within the scanned range.
    pub pi_kp_stable: Vec<(f64, f64)>,
    /// Stable k intervals of the reduced λ-tracking loop (sign from the design).
    pub k_stable_reduced: Vec<(f64, f64)>,
    /// Stable k intervals of the full-order plant + F.
    pub k_stable_full: Vec<(f64, f64)>,
    /// k*: lower end of the stable interval that reaches the top of the scan (reduced).
    pub k_star_reduced: Option<f64>,
    /// k* for the full-order plant with the same F.
    pub k_star_full: Option<f64>,
    /// Scanned ranges.
    pub kp_range: [f64; 2],
    pub k_range: [f64; 2],
    /// How the PI intervals were found.
    pub method_pi: IntervalMethod,
    /// How the full-order intervals were found ([`IntervalMethod::None`] without a design).
    pub method_full: IntervalMethod,
    /// Wall times \[ms\].
    pub wall_ms_pi: f64,
    pub wall_ms_reduced: f64,
    pub wall_ms_full: f64,
}

/// How the stable gain intervals of a full-order loop were found.
#[derive(Debug, Clone, PartialEq)]
pub enum IntervalMethod {
    /// The gains at which the frequency response puts a closed-loop pole on the imaginary axis
    /// ([`crate::linear::nyquist`], exact up to the crossings' bisection in ω to 1e-13), each
    /// interval confirmed by the closed loop's eigenvalues at every gain of the root locus
    /// (`confirmed` gains; those within 1e-6 of an interval's end are not counted).
    Nyquist { confirmed: usize },
    /// The eigenvalue scan of `linear::locus::stable_intervals` over the range (`locus_points_per_decade`,
    /// changes bisected to 1e-7), where the frequency response did not give intervals the
    /// eigenvalues confirm (`why`); `spectra`: how the scan's eigenvalues were found.
    Scan { why: String, spectra: MethodCounts },
    /// The frequency response's crossings, not confirmed: the root locus whose eigenvalues
    /// would confirm them failed (`why`), and an eigenvalue scan would fail the same way.
    Unconfirmed { why: String },
    /// Not computed (no PFC design).
    None,
}

impl IntervalMethod {
    /// A dense eigenvalue problem was solved on the way.
    pub fn used_dense(&self) -> bool {
        matches!(self, IntervalMethod::Scan { spectra, .. } if spectra.dense > 0)
    }

    /// A short description for reports.
    pub fn describe(&self) -> String {
        match self {
            IntervalMethod::Nyquist { confirmed } => {
                format!("Nyquist crossings, confirmed by the eigenvalues at {confirmed} locus gains")
            }
            IntervalMethod::Scan { why, spectra } => {
                format!("eigenvalue scan ({} spectra, {} dense) because {why}", spectra.total(), spectra.dense)
            }
            IntervalMethod::Unconfirmed { why } => {
                format!("Nyquist crossings, NOT confirmed by eigenvalues (the root locus failed: {why})")
            }
            IntervalMethod::None => "not computed".into(),
        }
    }

    /// The name in JSON.
    pub fn name(&self) -> &'static str {
        match self {
            IntervalMethod::Nyquist { .. } => "nyquist",
            IntervalMethod::Scan { .. } => "eigenvalue_scan",
            IntervalMethod::Unconfirmed { .. } => "nyquist_unconfirmed",
            IntervalMethod::None => "none",
        }
    }
}

/// k*: the lower end of the stable interval in `iv` that reaches the top `hi` of the scan.
pub fn k_star(iv: &[(f64, f64)], hi: f64) -> Option<f64> {
    iv.last().filter(|x| x.1 >= hi).map(|x| x.0)
}

/// Log-spaced gains or frequencies, `per_decade` per decade (one grid for the library and the app).
pub use crate::linear::freq::log_gains;

/// The gains of the PI root locus over `analysis.kp_range` (Fig. 4): 6 per decade.
fn pi_locus_gains(sc: &Scenario) -> Vec<f64> {
    log_gains(sc.analysis.kp_range[0], sc.analysis.kp_range[1], 6)
}

/// The gains of the P̃ root loci over `analysis.k_range` (Fig. 9): 8 per decade.
fn pfc_locus_gains(sc: &Scenario) -> Vec<f64> {
    log_gains(sc.analysis.k_range[0], sc.analysis.k_range[1], 8)
}

/// The intervals of `stable` (over (0, ∞)) within [lo, hi], clipped there as the scans of
/// [`stable_intervals`] clip theirs.
fn clip_intervals(stable: &[(f64, f64)], lo: f64, hi: f64) -> Vec<(f64, f64)> {
    stable.iter().filter(|iv| iv.1 > lo && iv.0 < hi).map(|iv| (iv.0.max(lo), iv.1.min(hi))).collect()
}

/// The intervals `iv` against the spectra of `locus`: the number of gains at which the
/// eigenvalues agree (stable, spectral abscissa < 0, exactly inside an interval), or the first
/// gain at which they do not. Gains within 1e-6 of an interval's end are skipped, and so are
/// gains whose spectral abscissa is within 1e-10 of the spectrum's largest modulus of zero:
/// there the eigenvalues' own rounding (ε times the matrix's norm, which at very high gains
/// dwarfs the lightly damped modes' real parts) cannot tell the sign.
fn confirm(iv: &[(f64, f64)], locus: &Locus) -> std::result::Result<usize, f64> {
    let near_end = |g: f64| iv.iter().any(|&(a, b)| (g / a - 1.0).abs() < 1e-6 || (g / b - 1.0).abs() < 1e-6);
    let mut confirmed = 0;
    for (&g, p) in locus.gains.iter().zip(&locus.poles) {
        let ab = abscissa(p);
        let scale = p.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if near_end(g) || ab.abs() <= 1e-10 * scale {
            continue;
        }
        let inside = iv.iter().any(|&(a, b)| g > a && g < b);
        if (ab < 0.0) != inside {
            return Err(g);
        }
        confirmed += 1;
    }
    Ok(confirmed)
}

/// Refuses `count` dense eigenvalue problems of order `m` (the fallback where F has no
/// tridiagonal form) whose estimated time exceeds the analysis budget, with the stage named.
fn dense_budget(what: &str, n: usize, m: usize, count: usize) -> Result<()> {
    use crate::scenario::limits;
    let est = limits::DENSE_EIG_S_PER_M3 * (m as f64).powi(3) * count as f64;
    if est <= limits::ANALYSIS_BUDGET_S {
        return Ok(());
    }
    Err(Error::Invalid {
        key: "plant.n".into(),
        value: n.to_string(),
        reason: format!(
            "F has no tridiagonal form, so {what} needs {count} dense eigenvalue problems of order {m}: ≈ {est:.0} s (budget {:.0} s); lower plant.n",
            limits::ANALYSIS_BUDGET_S
        ),
    })
}

/// Stable intervals of a full-order loop within [lo, hi]: the frequency response's `margins`
/// confirmed by the spectra of `locus` ([`IntervalMethod::Nyquist`]), or, where they fail or are
/// not confirmed, the eigenvalue scan of [`stable_intervals`] with `spectrum(k)` (its eigenvalues
/// and how they were found).
fn confirmed_intervals(
    margins: Result<GainStability>,
    locus: std::result::Result<&Locus, &Error>,
    [lo, hi]: [f64; 2],
    per_decade: usize,
    spectrum: &mut dyn FnMut(f64) -> Result<(Vec<C64>, EigMethod)>,
) -> Result<(Vec<(f64, f64)>, IntervalMethod)> {
    let why = match (margins, locus) {
        (Ok(gs), Ok(l)) => {
            let iv = clip_intervals(&gs.stable, lo, hi);
            match confirm(&iv, l) {
                Ok(confirmed) => return Ok((iv, IntervalMethod::Nyquist { confirmed })),
                Err(g) => {
                    format!("the eigenvalues at k = {} contradict the crossings", crate::linear::poly::fmt_g(g, 6))
                }
            }
        }
        (Ok(gs), Err(e)) => {
            return Ok((clip_intervals(&gs.stable, lo, hi), IntervalMethod::Unconfirmed { why: e.to_string() }))
        }
        (Err(e), _) => format!("the frequency response gave no intervals ({e})"),
    };
    tracing::debug!(%why, "stable intervals by an eigenvalue scan");
    let mut spectra = MethodCounts::default();
    let iv = stable_intervals(lo, hi, per_decade, &mut |k| {
        let (v, how) = spectrum(k)?;
        spectra.add(how);
        Ok(abscissa(&v))
    })?;
    Ok((iv, IntervalMethod::Scan { why, spectra }))
}

/// `matrix(k)`'s eigenvalues at the gains of a scan, each continued from the spectrum at the
/// gain before ([`Tridiag::eigenvalues_continued`]: the scan's grid ascends and its bisections
/// halve their steps, so the last spectrum is always a near one).
fn continued_spectra<'a>(
    matrix: impl Fn(f64) -> Result<Tridiag> + 'a,
) -> impl FnMut(f64) -> Result<(Vec<C64>, EigMethod)> + 'a {
    let mut last: Option<Vec<C64>> = None;
    move |k| {
        let t = matrix(k)?;
        let (v, how) = match &last {
            Some(g) => t.eigenvalues_continued(g)?,
            None => t.eigenvalues_with_method()?,
        };
        last = Some(v.clone());
        Ok((v, how))
    }
}

/// Stable k_P intervals of the PI loop (16) with T_I on the full model within
/// `analysis.kp_range`: the crossings of the frequency response ([`pi_margins`]) confirmed by
/// the eigenvalues of the root locus ([`pi_spectra`]), an eigenvalue scan where they are not
/// ([`IntervalMethod`]); `check` runs before each eigenvalue problem (an `Err` stops it).
pub fn pi_kp_stable(sc: &Scenario, core: &Core, check: &dyn Fn() -> Result<()>) -> Result<Vec<(f64, f64)>> {
    let (locus, _) = pi_spectra(&core.plant, sc.controller.ti, &pi_locus_gains(sc), check)?;
    pi_intervals(sc, core, Ok(&locus), check).map(|(iv, _)| iv)
}

/// [`pi_kp_stable`] with the root locus given (or its error) and the method.
fn pi_intervals(
    sc: &Scenario,
    core: &Core,
    locus: std::result::Result<&Locus, &Error>,
    check: &dyn Fn() -> Result<()>,
) -> Result<(Vec<(f64, f64)>, IntervalMethod)> {
    let ti = sc.controller.ti;
    let margins = pi_margins_by(&plant_response(&core.plant), &core.poles, &core.zeros, ti);
    let mut spectrum = continued_spectra(|k| {
        check()?;
        Ok(pi_closed_loop(&core.plant, k, ti))
    });
    confirmed_intervals(margins, locus, sc.analysis.kp_range, sc.analysis.locus_points_per_decade, &mut spectrum)
}

/// Stable k intervals of the full-order plant + F under u = sign·k·e within
/// `analysis.k_range`: the crossings of the frequency response ([`pfc_margins`]) confirmed by
/// the eigenvalues of the root locus ([`pfc_spectra`]), an eigenvalue scan where they are not;
/// `check` runs before each eigenvalue problem.
pub fn full_k_stable(
    sc: &Scenario,
    core: &Core,
    d: &Design,
    check: &dyn Fn() -> Result<()>,
) -> Result<Vec<(f64, f64)>> {
    let f = pfc_statespace(&d.pfc)?;
    let (locus, _) = pfc_spectra(&core.plant, &f, d.aspr_reduced.feedback_sign(), &pfc_locus_gains(sc), check)?;
    full_intervals(sc, core, d, Ok(&locus), check).map(|(iv, _)| iv)
}

/// [`full_k_stable`] with the root locus given (or its error) and the method.
fn full_intervals(
    sc: &Scenario,
    core: &Core,
    d: &Design,
    locus: std::result::Result<&Locus, &Error>,
    check: &dyn Fn() -> Result<()>,
) -> Result<(Vec<(f64, f64)>, IntervalMethod)> {
    let sign = d.aspr_reduced.feedback_sign();
    let f = pfc_statespace(&d.pfc)?;
    let tf = f.tridiagonal_form().ok();
    let dense = if tf.is_none() { Some(core.plant.to_dense().parallel(&f)) } else { None };
    let f_tf = d.pfc.tf();
    let margins = pfc_margins_by(
        &plant_response(&core.plant),
        &core.poles,
        &core.zeros,
        &|s| Ok(f_tf.eval(s)),
        &d.pfc.poles,
        &d.pfc.zeros,
        sign,
    );
    let (lo_hi, per_decade) = (sc.analysis.k_range, sc.analysis.locus_points_per_decade);
    match (&tf, &dense) {
        (Some(tf), _) => {
            let mut spectrum = continued_spectra(|k| {
                check()?;
                pfc_closed_loop(&core.plant, tf, sign, k)
            });
            confirmed_intervals(margins, locus, lo_hi, per_decade, &mut spectrum)
        }
        (None, Some(ss)) => confirmed_intervals(margins, locus, lo_hi, per_decade, &mut |k| {
            // only a scan (the crossings not confirmed) gets here
            let pts = crate::scenario::log_scan_points(lo_hi, per_decade) + 75.0;
            dense_budget("the full-order threshold scan", sc.plant.n, ss.order(), pts as usize)?;
            check()?;
            Ok((crate::linear::tridiag::dense_eigenvalues(&ss.closed_loop_a(sign * k))?, EigMethod::Dense))
        }),
        (None, None) => Err(Error::Degenerate("no closed loop of P + F".into())),
    }
}

/// Root-locus thresholds: PI interval on the full model; k* for reduced and full P̃.
pub fn thresholds(sc: &Scenario, core: &Core) -> Result<Thresholds> {
    loci_and_thresholds(sc, core).map(|(_, t)| t)
}

/// The root loci and the thresholds together, the full-order loci's eigenvalues confirming the
/// frequency response's intervals ([`IntervalMethod`]). An error of a locus is the [`Loci`]'s
/// (the thresholds then come from an eigenvalue scan); an error of the thresholds is returned.
pub fn loci_and_thresholds(sc: &Scenario, core: &Core) -> Result<(Result<Loci>, Thresholds)> {
    let ap = &sc.analysis;
    let none = || Ok(());
    let t = Instant::now();
    let pi = pi_spectra(&core.plant, sc.controller.ti, &pi_locus_gains(sc), &none);
    let (pi_kp_stable, method_pi) = pi_intervals(sc, core, pi.as_ref().map(|l| &l.0), &none)?;
    let wall_ms_pi = t.elapsed().as_secs_f64() * 1e3;
    let (mut k_stable_reduced, mut k_stable_full) = (vec![], vec![]);
    let (mut wall_ms_reduced, mut wall_ms_full) = (0.0, 0.0);
    let mut method_full = IntervalMethod::None;
    let (mut p_tilde_reduced, mut p_tilde_full) = (Ok(None), Ok(None));
    if let Ok(d) = &core.design {
        let t = Instant::now();
        k_stable_reduced = reduced_k_stable(sc, core, d)?;
        p_tilde_reduced = rlocus_pfc_reduced(core, d, &pfc_locus_gains(sc)).map(Some);
        wall_ms_reduced = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let full = pfc_statespace(&d.pfc)
            .and_then(|f| pfc_spectra(&core.plant, &f, d.aspr_reduced.feedback_sign(), &pfc_locus_gains(sc), &none));
        let (iv, how) = full_intervals(sc, core, d, full.as_ref().map(|l| &l.0), &none)?;
        k_stable_full = iv;
        method_full = how;
        p_tilde_full = full.map(Some);
        wall_ms_full = t.elapsed().as_secs_f64() * 1e3;
    }
    let loci = match (pi, p_tilde_reduced, p_tilde_full) {
        (Ok((pi, pi_methods)), Ok(p_tilde_reduced), Ok(full)) => {
            let (p_tilde_full, p_tilde_full_methods) = full.map_or((None, None), |(l, m)| (Some(l), Some(m)));
            Ok(Loci { pi, pi_methods, p_tilde_reduced, p_tilde_full, p_tilde_full_methods })
        }
        (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => Err(e),
    };
    let thresholds = Thresholds {
        k_star_reduced: k_star(&k_stable_reduced, ap.k_range[1]),
        k_star_full: k_star(&k_stable_full, ap.k_range[1]),
        pi_kp_stable,
        k_stable_reduced,
        k_stable_full,
        kp_range: ap.kp_range,
        k_range: ap.k_range,
        method_pi,
        method_full,
        wall_ms_pi,
        wall_ms_reduced,
        wall_ms_full,
    };
    Ok((loci, thresholds))
}

/// Frequency features (|Im|, |Re|) of poles and zeros, where the phase of L(jω) turns.
fn features(sets: &[&[C64]]) -> Vec<(f64, f64)> {
    sets.iter().flat_map(|v| v.iter()).filter(|z| z.im > 0.0).map(|z| (z.im, z.re.abs())).collect()
}

fn omega_range(sets: &[&[C64]]) -> (f64, f64) {
    let mags = sets.iter().flat_map(|v| v.iter()).map(|z| z.norm()).filter(|m| *m > 0.0 && m.is_finite());
    let (lo, hi) = mags.fold((f64::INFINITY, 0.0f64), |(a, b), m| (a.min(m), b.max(m)));
    if hi == 0.0 {
        (1e-4, 1e4)
    } else {
        ((1e-3 * lo).max(1e-8), 100.0 * hi)
    }
}

fn rhp(v: &[C64]) -> i32 {
    v.iter().filter(|z| z.re > 0.0).count() as i32
}

/// Stable k_P of the PI loop (16) on the full linear model, from the frequency response
/// ([`crate::linear::nyquist`]): L(s) = (1 + 1/(T_I s)) P(s). `poles`, `zeros` are P's.
/// For small k_P the integrator's pole leaves s = 0 to the right if P(0)/T_I < 0.
pub fn pi_margins(
    plant: &VelocityModel,
    poles: &[C64],
    zeros: &[C64],
    ti: f64,
) -> Result<crate::linear::nyquist::GainStability> {
    pi_margins_by(&|s| plant.eval(s), poles, zeros, ti)
}

/// [`pi_margins`] with P(s) from `p_eval`.
fn pi_margins_by(
    p_eval: &dyn Fn(C64) -> Result<C64>,
    poles: &[C64],
    zeros: &[C64],
    ti: f64,
) -> Result<crate::linear::nyquist::GainStability> {
    let p0 = p_eval(C64::new(0.0, 0.0))?.re;
    let z0 = rhp(poles) + i32::from(p0 / ti < 0.0);
    let (lo, hi) = omega_range(&[poles, zeros]);
    let mut l = |w: f64| -> Result<C64> {
        if w == 0.0 {
            return Ok(C64::new(f64::INFINITY, 0.0));
        }
        let s = C64::new(0.0, w);
        Ok((C64::new(1.0, 0.0) + C64::new(1.0, 0.0) / (s * ti)) * p_eval(s)?)
    };
    crate::linear::nyquist::gain_stability(&mut l, &features(&[poles, zeros]), lo, hi, z0)
}

/// P(s) of the full model in O(1) work per s through the transfer form of its periodic middle
/// ([`Corner`]), the continued fraction ([`VelocityModel::eval`], O(n)) where it has none or
/// the closed form is not finite: the frequency response of the analysis' margins.
fn plant_response(plant: &VelocityModel) -> impl Fn(C64) -> Result<C64> + '_ {
    let corner = Corner::new(&plant.a);
    move |s| match corner.as_ref().and_then(|c| c.eval(s)) {
        Some(v) => Ok(v * plant.b0),
        None => plant.eval(s),
    }
}

/// Stable k of the λ-tracking loop u = sign·k·e on the full-order P̃ = P + F, from the
/// frequency response: L(s) = sign (P(s) + F(s)). `poles`, `zeros` are P's; the RHP poles
/// of L are those of P and of F. Its `z_inf` counts the RHP zeros of P̃ (relative degree 1
/// with sign·CB̃ > 0), so `z_inf == 0` is the minimum-phase verdict without computing the zeros.
pub fn pfc_margins(
    plant: &VelocityModel,
    poles: &[C64],
    zeros: &[C64],
    f: &Pfc,
    sign: f64,
) -> Result<crate::linear::nyquist::GainStability> {
    let f_tf = f.tf();
    let fe = |s: C64| Ok(f_tf.eval(s));
    pfc_margins_with(plant, poles, zeros, &fe, &f.poles, &f.zeros, sign)
}

/// [`pfc_margins`] for any F given by its frequency response `f_eval`, poles and zeros.
pub(crate) fn pfc_margins_with(
    plant: &VelocityModel,
    poles: &[C64],
    zeros: &[C64],
    f_eval: &dyn Fn(C64) -> Result<C64>,
    f_poles: &[C64],
    f_zeros: &[C64],
    sign: f64,
) -> Result<crate::linear::nyquist::GainStability> {
    pfc_margins_by(&|s| plant.eval(s), poles, zeros, f_eval, f_poles, f_zeros, sign)
}

/// [`pfc_margins_with`] with P(s) from `p_eval`.
fn pfc_margins_by(
    p_eval: &dyn Fn(C64) -> Result<C64>,
    poles: &[C64],
    zeros: &[C64],
    f_eval: &dyn Fn(C64) -> Result<C64>,
    f_poles: &[C64],
    f_zeros: &[C64],
    sign: f64,
) -> Result<crate::linear::nyquist::GainStability> {
    let z0 = rhp(poles) + rhp(f_poles);
    let (lo, hi) = omega_range(&[poles, zeros, f_poles, f_zeros]);
    let mut l = |w: f64| -> Result<C64> {
        let s = C64::new(0.0, w);
        Ok((p_eval(s)? + f_eval(s)?) * sign)
    };
    crate::linear::nyquist::gain_stability(&mut l, &features(&[poles, zeros, f_poles, f_zeros]), lo, hi, z0)
}

/// Pole–zero sweep over k_fr (Fig. 2 right).
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Slopes [N m s], ascending.
    pub kfr: Vec<f64>,
    /// Poles with |λ| below `cutoff` at each slope.
    pub low_poles: Vec<Vec<C64>>,
    /// Zeros with |z| below `cutoff` at each slope.
    pub low_zeros: Vec<Vec<C64>>,
    /// The frequency cutoff of the lists [rad/s].
    pub cutoff: f64,
    /// Largest k_fr below which a zero is in the RHP (the low-frequency pair; paper: −5).
    pub zero_crossing_kfr: Option<f64>,
    /// Largest k_fr below which a real pole is in the RHP (paper: −15).
    pub real_pole_crossing_kfr: Option<f64>,
    /// Largest k_fr below which a complex pole pair is in the RHP (the paper does not say).
    pub complex_pole_crossing_kfr: Option<f64>,
    /// Wall time \[ms\].
    pub wall_ms: f64,
}

fn real_abscissa(v: &[C64]) -> f64 {
    v.iter().filter(|x| x.im == 0.0).map(|x| x.re).fold(f64::NEG_INFINITY, f64::max)
}

fn complex_abscissa(v: &[C64]) -> f64 {
    v.iter().filter(|x| x.im != 0.0).map(|x| x.re).fold(f64::NEG_INFINITY, f64::max)
}

/// Scans k_fr from the top of the range down and bisects the first change of sign of f
/// from negative (stable) to non-negative; returns the crossing slope.
fn crossing(kfr: &[f64], vals: &[f64], f: &mut dyn FnMut(f64) -> Result<f64>) -> Result<Option<f64>> {
    for i in (1..kfr.len()).rev() {
        if vals[i] < 0.0 && vals[i - 1] >= 0.0 {
            let (mut lo, mut hi) = (kfr[i - 1], kfr[i]);
            while hi - lo > 1e-7 * (1.0 + hi.abs()) {
                let m = 0.5 * (lo + hi);
                if f(m)? < 0.0 {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            return Ok(Some(0.5 * (lo + hi)));
        }
        if vals[i] >= 0.0 {
            return Ok(None); // already in the RHP at the top of the scanned range
        }
    }
    Ok(None)
}

/// The pole–zero sweep over `sc.analysis.kfr_sweep` with the crossings bisected.
pub fn sweep(sc: &Scenario) -> Result<Sweep> {
    let t0 = Instant::now();
    let shaft = Shaft::new(&sc.plant);
    let [lo, hi] = sc.analysis.kfr_sweep;
    let np = sc.analysis.sweep_points;
    let kfr: Vec<f64> = (0..np).map(|i| lo + (hi - lo) * i as f64 / (np - 1) as f64).collect();
    let cutoff = 25.0;
    let (mut low_poles, mut low_zeros) = (Vec::with_capacity(np), Vec::with_capacity(np));
    let (mut za, mut ra, mut ca) = (vec![], vec![], vec![]);
    // k_fr enters one diagonal entry (the load node's damping): the characteristic polynomials
    // of A and of its zero dynamics are affine in it, and the spectra continue from slope to
    // slope ([`Tracker`])
    let (mut pole_tr, mut zero_tr) = (Tracker::new(), Tracker::new());
    for &k in &kfr {
        let vm = shaft.velocity_realization(k);
        let p = pole_tr.spectrum(k, &vm.a)?;
        let z = zero_tr.spectrum(k, &vm.a.without_first())?;
        za.push(abscissa(&z));
        ra.push(real_abscissa(&p));
        ca.push(complex_abscissa(&p));
        low_poles.push(p.into_iter().filter(|x| x.norm() < cutoff).collect());
        low_zeros.push(z.into_iter().filter(|x| x.norm() < cutoff).collect());
    }
    // the bisections: each spectrum continued from the one before (the steps halve)
    let shaft = &shaft;
    let continued = |zeros: bool| {
        let mut last: Option<Vec<C64>> = None;
        move |k: f64| -> Result<Vec<C64>> {
            let a = shaft.velocity_realization(k).a;
            let t = if zeros { a.without_first() } else { a };
            let v = match &last {
                Some(g) => t.eigenvalues_continued(g)?.0,
                None => t.eigenvalues()?,
            };
            last = Some(v.clone());
            Ok(v)
        }
    };
    let mut zeros_at = continued(true);
    let zero_crossing_kfr = crossing(&kfr, &za, &mut |k| Ok(abscissa(&zeros_at(k)?)))?;
    let mut poles_at = continued(false);
    let real_pole_crossing_kfr = crossing(&kfr, &ra, &mut |k| Ok(real_abscissa(&poles_at(k)?)))?;
    let mut poles_at = continued(false);
    let complex_pole_crossing_kfr = crossing(&kfr, &ca, &mut |k| Ok(complex_abscissa(&poles_at(k)?)))?;
    Ok(Sweep {
        kfr,
        low_poles,
        low_zeros,
        cutoff,
        zero_crossing_kfr,
        real_pole_crossing_kfr,
        complex_pole_crossing_kfr,
        wall_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// Bode data of the full model and of its modal truncation on one grid (Fig. 8).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Bodes {
    /// The full model P (10)-(11).
    pub full: Bode,
    /// The reduced model P_r.
    pub reduced: Bode,
}

/// Bode data of the full and the reduced model on a common grid (Fig. 8).
pub(crate) fn bode_full_reduced(core: &Core, omega: &[f64]) -> Result<Bodes> {
    let full = freq::bode(omega, |s| core.plant.eval(s))?;
    let reduced = freq::bode(omega, |s| Ok(core.reduced.eval(s)))?;
    Ok(Bodes { full, reduced })
}

/// Everything `pfclab analyze` reports.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub core: Core,
    /// The root loci of Figs. 4 and 9 (an error if an eigenvalue problem failed).
    pub loci: Result<Loci>,
    pub aspr_full: Option<std::result::Result<AsprCheck, Error>>,
    /// How the zeros of the full-order ASPR check were found (None without it).
    pub aspr_full_method: Option<EigMethod>,
    pub thresholds: Thresholds,
    pub sweep: Sweep,
    pub bode: Bodes,
    pub friction_negative_slope: Vec<(f64, f64)>,
    /// The friction curve (4), (φ̇_L, τ_fr) at 250 speeds over (0, max(5, 2·operating
    /// speed)] rad/s (Fig. 2 left).
    pub friction_curve: Vec<[f64; 2]>,
    pub wall_ms_aspr_full: f64,
    /// Wall time of the root loci and the thresholds together \[ms\].
    pub wall_ms_loci: f64,
}

impl Analysis {
    /// The stages that solved a dense eigenvalue problem (O(n³)) instead of a structured one:
    /// empty unless the structured closed loop was not available (F without a tridiagonal
    /// form, a QL breakdown, a high-frequency gain that cancels).
    pub fn dense_fallbacks(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if let Ok(l) = &self.loci {
            if l.pi_methods.dense > 0 {
                v.push("PI root locus");
            }
            if l.p_tilde_full_methods.is_some_and(|m| m.dense > 0) {
                v.push("full-order P̃ root locus");
            }
        }
        if self.thresholds.method_pi.used_dense() {
            v.push("PI k_P intervals");
        }
        if self.thresholds.method_full.used_dense() {
            v.push("full-order k intervals");
        }
        if self.aspr_full_method == Some(EigMethod::Dense) {
            v.push("full-order ASPR zeros");
        }
        v
    }
}

/// The root loci of an analysis, on the gain ranges of `[analysis]`.
#[derive(Debug, Clone)]
pub struct Loci {
    /// PI (16) on the full model over k_P (Fig. 4), 6 gains per decade of `kp_range`: every
    /// closed-loop pole at each gain.
    pub pi: Locus,
    /// How the spectra of `pi` were found.
    pub pi_methods: MethodCounts,
    /// u = ∓k e on the reduced P̃_r over k (Fig. 9), 8 gains per decade of `k_range`; None
    /// without a design.
    pub p_tilde_reduced: Option<Locus>,
    /// u = ∓k e on the full-order P̃ = P + F with the same F, on the gains of
    /// `p_tilde_reduced`: every closed-loop pole at each gain; None without a design.
    pub p_tilde_full: Option<Locus>,
    /// How the spectra of `p_tilde_full` were found.
    pub p_tilde_full_methods: Option<MethodCounts>,
}

/// The root loci of [`Loci`] for the scenario's gain ranges ([`loci_and_thresholds`] without
/// the thresholds).
pub fn loci(sc: &Scenario, core: &Core) -> Result<Loci> {
    let none = || Ok(());
    let (pi, pi_methods) = pi_spectra(&core.plant, sc.controller.ti, &pi_locus_gains(sc), &none)?;
    let (p_tilde_reduced, full) = match &core.design {
        Ok(d) => {
            let f = pfc_statespace(&d.pfc)?;
            let gains = pfc_locus_gains(sc);
            (
                Some(rlocus_pfc_reduced(core, d, &gains)?),
                Some(pfc_spectra(&core.plant, &f, d.aspr_reduced.feedback_sign(), &gains, &none)?),
            )
        }
        Err(_) => (None, None),
    };
    let (p_tilde_full, p_tilde_full_methods) = full.map_or((None, None), |(l, m)| (Some(l), Some(m)));
    Ok(Loci { pi, pi_methods, p_tilde_reduced, p_tilde_full, p_tilde_full_methods })
}

/// Runs the whole analysis; a scenario whose dense stages would exceed the time budget is
/// refused first ([`Scenario::check_analysis_budget`]).
///
/// # Example
///
/// The paper's nominal design at n = 100: the PFC (20) makes P̃ = P_r + F ASPR (up to the
/// sign of its high-frequency gain), and the full-order loop with that F is stable above k*_full.
///
/// ```
/// use pfclab::scenario::Scenario;
///
/// let a = pfclab::analysis::analyze(&Scenario::paper())?;
/// let design = a.core.design.as_ref().expect("the paper's PFC design");
/// assert!(design.aspr_reduced.aspr && design.aspr_reduced.minimum_phase);
/// let k_star = a.thresholds.k_star_full.expect("a full-order threshold in the scanned range");
/// println!("F(s): high-frequency gain {:.4}, k*_full = {k_star:.3e}", design.pfc.gain);
/// assert!(k_star > a.thresholds.k_star_reduced.unwrap_or(0.0));
/// # Ok::<(), pfclab::Error>(())
/// ```
pub fn analyze(sc: &Scenario) -> Result<Analysis> {
    sc.check_analysis_budget()?;
    let core = core(sc)?;
    let t = Instant::now();
    let aspr = core.design.as_ref().ok().map(|d| aspr_full_with_method(&core, &d.pfc));
    let aspr_full_method = aspr.as_ref().and_then(|r| r.as_ref().ok()).map(|r| r.1);
    let aspr_full = aspr.map(|r| r.map(|r| r.0));
    let wall_ms_aspr_full = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let (loci, thresholds) = loci_and_thresholds(sc, &core)?;
    let wall_ms_loci = t.elapsed().as_secs_f64() * 1e3;
    let sweep = sweep(sc)?;
    let bode = bode_full_reduced(&core, &freq::log_grid(1e-2, 1e3, 600))?;
    let friction = Friction::from(&sc.friction);
    let friction_negative_slope = friction.negative_slope_intervals(20.0);
    let w_max = 5.0_f64.max(2.0 * sc.design.operating_speed);
    let friction_curve = (0..250)
        .map(|i| {
            let w = w_max * (i as f64 + 0.5) / 250.0;
            [w, friction.torque(w)]
        })
        .collect();
    Ok(Analysis {
        core,
        loci,
        aspr_full,
        aspr_full_method,
        thresholds,
        sweep,
        bode,
        friction_negative_slope,
        friction_curve,
        wall_ms_aspr_full,
        wall_ms_loci,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::GivenPfc;

    fn paper_at(n: usize) -> (Scenario, Core) {
        let mut sc = Scenario::paper();
        sc.plant.n = n;
        let core = core(&sc).unwrap();
        (sc, core)
    }

    /// The zeros of P + F from the tridiagonal zero dynamics are the dense zeros of the
    /// state space P + F (zero dynamics projected on ker C, nalgebra's Schur), for our F, the
    /// paper's F(24) and an F with feedthrough (ν = 0), within 1e-9 of the spectrum's scale.
    #[test]
    fn the_tridiagonal_zero_dynamics_has_the_dense_zeros() {
        let (_, core) = paper_at(60);
        let ours = core.design.as_ref().unwrap().pfc.clone();
        // (24): −0.02 s (s + 17.12)(s² − 2.5 s + 3.4) / …, the factor s besides the printed ones
        let num = poly::mul(&[1.0, 0.0], &pfc::ld_from_factors(&crate::paper::PFC_NUM_FACTORS));
        let f24 = pfc::given(
            &poly::scale(&num, crate::paper::PFC_GAIN),
            &pfc::ld_from_factors(&crate::paper::PFC_DEN_FACTORS),
        )
        .unwrap();
        // proper, not strictly: F = 0.01 (s + 2)(s + 5) / ((s + 1)(s + 3))
        let biproper = pfc::given(&[0.01, 0.07, 0.1], &[1.0, 4.0, 3.0]).unwrap();
        for (name, f, nu) in [("ours", &ours, 1), ("F(24)", &f24, 1), ("D_F ≠ 0", &biproper, 0)] {
            let (got, how) = aspr_full_with_method(&core, f).unwrap();
            assert_eq!(how, EigMethod::TransferForm, "{name}");
            let ss = core.plant.to_dense().parallel(&pfc_statespace(f).unwrap());
            let want = ss.zeros().unwrap();
            assert_eq!(got.relative_degree, nu, "{name}");
            assert_eq!(ss.relative_degree(), Some(nu), "{name}");
            assert!((got.hf_gain / ss.hf_gain().unwrap() - 1.0).abs() < 1e-12, "{name}");
            assert_eq!(got.zeros.len(), want.len(), "{name}");
            let scale = want.iter().map(|z| z.norm()).fold(0.0, f64::max);
            let near = |z: &C64, set: &[C64]| set.iter().map(|w| (w - z).norm()).fold(f64::INFINITY, f64::min);
            let e = got
                .zeros
                .iter()
                .map(|z| near(z, &want))
                .chain(want.iter().map(|z| near(z, &got.zeros)))
                .fold(0.0, f64::max);
            assert!(e < 1e-9 * scale, "{name}: {e:e} of {scale:e}");
        }
    }

    /// Intervals the eigenvalues of the locus contradict are not taken: the eigenvalue scan
    /// replaces them, and says why.
    #[test]
    fn contradicted_crossings_give_way_to_a_scan() {
        let (sc, core) = paper_at(40);
        let ti = sc.controller.ti;
        let gains = pi_locus_gains(&sc);
        let (locus, _) = pi_spectra(&core.plant, ti, &gains, &|| Ok(())).unwrap();
        let mut right = pi_margins(&core.plant, &core.poles, &core.zeros, ti).unwrap();
        let spectrum = &mut |k: f64| pi_closed_loop(&core.plant, k, ti).eigenvalues_with_method();
        let (iv, how) = confirmed_intervals(Ok(right.clone()), Ok(&locus), sc.analysis.kp_range, 8, spectrum).unwrap();
        assert!(matches!(how, IntervalMethod::Nyquist { confirmed } if confirmed == gains.len()), "{how:?}");
        // a stable interval twice as wide as the true one
        let (a, b) = right.stable[0];
        right.stable = vec![(a / 2.0, b * 2.0)];
        let (wrong_iv, how) = confirmed_intervals(Ok(right), Ok(&locus), sc.analysis.kp_range, 8, spectrum).unwrap();
        match how {
            IntervalMethod::Scan { why, spectra } => {
                assert!(why.contains("contradict"), "{why}");
                assert!(spectra.total() > 50 && spectra.dense == 0, "{spectra:?}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(wrong_iv.len(), iv.len());
        for (x, y) in wrong_iv.iter().zip(&iv) {
            assert!((x.0 / y.0 - 1.0).abs() < 1e-6 && (x.1 / y.1 - 1.0).abs() < 1e-6, "{x:?} vs {y:?}");
        }
        // no frequency response at all: the scan too
        let err = Err(Error::Degenerate("none".into()));
        let (_, how) = confirmed_intervals(err, Ok(&locus), sc.analysis.kp_range, 8, spectrum).unwrap();
        assert!(matches!(how, IntervalMethod::Scan { ref why, .. } if why.contains("none")), "{how:?}");
    }

    /// An F without a tridiagonal form (C B = 0: relative degree 2, the Lanczos process breaks
    /// down at once) leaves the full-order locus, its intervals and the ASPR zeros to dense
    /// eigenvalue problems, and the analysis says so: in [`Analysis::dense_fallbacks`], the
    /// JSON's `methods.dense_fallback` and the text report.
    #[test]
    fn a_dense_fallback_is_reported() {
        let mut sc = Scenario::paper();
        sc.plant.n = 20;
        sc.analysis.k_range = [1.0, 1e4];
        // F = −0.001 s / ((s + 1)(s + 2)(s + 3))
        sc.design.given_pfc = Some(GivenPfc {
            gain: -0.001,
            num_factors: vec![vec![1.0, 0.0]],
            den_factors: vec![vec![1.0, 1.0], vec![1.0, 2.0], vec![1.0, 3.0]],
        });
        let a = analyze(&sc).unwrap();
        let f = &a.core.design.as_ref().unwrap().pfc;
        assert!(pfc_statespace(f).unwrap().tridiagonal_form().is_err(), "no tridiagonal form");
        let loci = a.loci.as_ref().unwrap();
        let m = loci.p_tilde_full_methods.unwrap();
        assert_eq!((m.dense, m.total()), (loci.p_tilde_full.as_ref().unwrap().len(), m.dense), "{m:?}");
        assert_eq!(loci.pi_methods.dense, 0);
        assert_eq!(a.aspr_full_method, Some(EigMethod::Dense));
        let fallbacks = a.dense_fallbacks();
        assert!(
            fallbacks.contains(&"full-order P̃ root locus") && fallbacks.contains(&"full-order ASPR zeros"),
            "{fallbacks:?}"
        );
        assert!(!fallbacks.contains(&"PI root locus"), "{fallbacks:?}");
        let json = crate::report::analysis_json(&sc, &a);
        let listed = json["methods"]["dense_fallback"].as_array().unwrap();
        assert_eq!(listed.len(), fallbacks.len());
        let text = crate::report::analysis_text(&sc, &a);
        assert!(text.contains("DENSE FALLBACK") && text.contains("full-order P̃ root locus"), "{text}");
        // the paper's design has none
        let a = analyze(&Scenario { plant: sc.plant.clone(), ..Scenario::paper() }).unwrap();
        assert!(a.dense_fallbacks().is_empty(), "{:?}", a.dense_fallbacks());
        assert!(crate::report::analysis_text(&Scenario::paper(), &a).contains("no dense fallback"));
    }
}
