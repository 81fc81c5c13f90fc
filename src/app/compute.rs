//! What the worker threads compute for the app: plain structs, ready to draw, made from a
//! [`Scenario`] by the library's pipeline. Nothing here knows egui (except the field image,
//! which is a plain RGBA pixel buffer); every function can be called from a test or a bench.

use crate::analysis::{self, Core};
use crate::design::pfc;
use crate::error::{Error, Result};
use crate::linear::freq::{self, Bode};
use crate::linear::poly;
use crate::linear::tridiag::C64;
use crate::model::friction::Friction;
use crate::scenario::{ControllerKind, Linearize, Scenario};
use crate::sim::closed_loop::Controller;
use crate::sim::verdict::Verdict;
use crate::sim::{self, CaseResult};
use std::time::Instant;

/// Poles and zeros farther from the origin than this are left out of the map \[rad/s\].
pub(crate) const MAP_RADIUS: f64 = 30.0;

/// The linear analysis of one parameter set (the fast part, ≈ 10 ms at n = 100).
#[derive(Debug, Clone)]
pub struct AnalysisView {
    /// k_fr of the linearization [N m s] and whether it came from the design slope.
    pub kfr: f64,
    pub linearize: Linearize,
    /// Grid intervals n.
    pub n: usize,
    /// Plant poles and zeros with |s| < `MAP_RADIUS`.
    pub poles: Vec<C64>,
    pub zeros: Vec<C64>,
    /// Largest real part of all zeros / poles (not only the shown ones).
    pub zero_abscissa: f64,
    pub pole_abscissa: f64,
    /// Number of zeros / poles in the closed RHP.
    pub rhp_zeros: usize,
    pub rhp_poles: usize,
    /// Reduced model P_r (modal truncation).
    pub reduced_order: usize,
    pub reduced_poles: Vec<C64>,
    pub reduced_zeros: Vec<C64>,
    /// The PFC design, or why there is none.
    pub pfc: std::result::Result<PfcView, String>,
    /// What the simulation of these parameters takes from the analysis.
    pub plan: SimPlan,
    /// Bode data on a common grid: full and reduced.
    pub bode_full: Bode,
    pub bode_reduced: Bode,
    /// Root locus of the reduced P̃ under u = sign·k·e: (k, closed-loop poles).
    pub locus_reduced: Vec<(f64, Vec<C64>)>,
    /// Closed-loop poles of the full linear PI loop at the current k_P, T_I (|s| < MAP_RADIUS).
    pub pi_poles_now: Vec<C64>,
    /// PI loop at the current k_P stable?
    pub pi_stable_now: bool,
    /// The friction curve (4) and the operating point.
    pub friction: FrictionView,
    /// Wall time of `analysis::core` \[ms\] and of the whole stage \[ms\].
    pub core_ms: f64,
    pub stage_ms: f64,
}

/// What a simulation takes from the analysis (`sim_plan`): made from `analysis::core`
/// alone, so the simulation can start before the rest of the [`AnalysisView`].
#[derive(Debug, Clone)]
pub struct SimPlan {
    /// The controller a simulation uses (`sim::controller_from_core`), or why there is none.
    pub controller: Result<Controller>,
    /// PFC: the reduced P̃_r = num/den and the gain sign, for the closed-loop poles at a gain.
    ptilde: Option<(Vec<f64>, Vec<f64>, f64)>,
}

/// The [`SimPlan`] of `sc` from its analysis core.
pub(crate) fn sim_plan(sc: &Scenario, core: &Core) -> SimPlan {
    let ptilde = core.design.as_ref().ok().map(|d| {
        let (num, den) = pfc::augmented_tf(&core.reduced.num, &core.reduced.den, &d.pfc);
        (num, den, d.aspr_reduced.feedback_sign())
    });
    SimPlan { controller: sim::controller_from_core(sc, core), ptilde }
}

/// The designed F(s) and the augmented plant P̃ = P_r + F.
#[derive(Debug, Clone)]
pub struct PfcView {
    pub gain: f64,
    pub poles: Vec<C64>,
    pub zeros: Vec<C64>,
    /// Zeros of the reduced P̃ (should be the roots of L_d).
    pub ptilde_zeros: Vec<C64>,
    pub aspr: bool,
    pub minimum_phase: bool,
    pub relative_degree: usize,
    pub hf_gain: f64,
    /// Sign of the λ-tracking law ([the gain sign](crate::model::choices#the-sign-of-the-adaptive-gain)).
    pub sign: f64,
    pub sylvester_cond: f64,
    /// F in state space, for the simulation.
    pub f_ss: crate::linear::statespace::StateSpace,
}

/// The friction curve (4) with the operating point.
#[derive(Debug, Clone)]
pub struct FrictionView {
    /// (φ̇_L, τ_fr) samples.
    pub curve: Vec<[f64; 2]>,
    /// Intervals of negative slope.
    pub negative: Vec<(f64, f64)>,
    /// Operating speed, torque and slope of (4) there.
    pub op: [f64; 3],
    /// Where (4) has the design slope (first speed from 0 up), if it does.
    pub design_point: Option<[f64; 2]>,
}

/// One simulated case, reduced to what the app shows.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseView {
    pub name: String,
    /// The step measures, φ̇₀'s and φ̇_L's, the adaptation time and the final gain.
    pub measures: sim::Measures,
    pub steps: usize,
    pub wall_ms: f64,
    /// The end-state verdict; None while it is computed (it follows the time responses).
    pub verdict: Option<VerdictView>,
}

/// The end-state verdict of a case (`sim::verdict::assess`) as the app shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct VerdictView {
    /// The verdict and its sentence (the evidence, as `pfclab run` prints it).
    pub verdict: Verdict,
    pub text: String,
    /// Full-order loop at the end state: k*_full there and k_final / k*_full (PFC).
    pub k_star_end: Option<f64>,
    pub margin: Option<f64>,
    /// Unstable full-order modes at the end state, and the rightmost (σ, ω).
    pub unstable_modes: usize,
    pub fastest: Option<[f64; 2]>,
    /// Dominant ripple: signal, ω \[rad/s\], amplitude \[rad/s\], growth rate σ \[1/s\].
    pub ripple: Option<(String, f64, f64, Option<f64>)>,
    /// Full-order closed-loop poles at the end state for the map: stable ones with
    /// |s| < MAP_RADIUS, unstable ones with |s| < `CL_UNSTABLE_RADIUS`.
    pub cl_poles: Vec<C64>,
}

/// Unstable closed-loop poles are drawn on the map up to this |s| \[rad/s\] (the spillover
/// modes of the paper's design lie at 26–66 rad/s).
pub(crate) const CL_UNSTABLE_RADIUS: f64 = 80.0;

/// The field φ̇(z, t) as an RGBA image: columns are times, rows the frame's points, evenly
/// spaced over the shaft (row 0 = load end).
#[derive(Debug, Clone)]
pub struct FieldImage {
    pub width: usize,
    pub height: usize,
    pub rgba: Vec<u8>,
    pub t_range: [f64; 2],
    pub length: f64,
    pub v_range: [f64; 2],
}

/// Which tolerances a simulation ran with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tol {
    /// The live ones (fast preview while a slider is dragged, see [`super::TolMode`]).
    Live,
    /// The scenario's own `sim.rtol`, `sim.atol`.
    Accurate,
}

impl Tol {
    /// The word the UI and the export show.
    pub fn label(self) -> &'static str {
        match self {
            Tol::Live => "live",
            Tol::Accurate => "accurate",
        }
    }
}

/// The simulation of one parameter set.
#[derive(Debug, Clone)]
pub struct SimView {
    /// Exactly the scenario that was simulated (tolerances included): the export writes it.
    pub scenario: Scenario,
    /// The tolerances it ran with (the scenario's own or the live ones).
    pub tol: Tol,
    pub cases: Vec<CaseView>,
    /// Signals of the first case, thinned for drawing: t, r, φ̇₀, φ̇_L, ỹ, k.
    pub t: Vec<f64>,
    pub r: Vec<f64>,
    pub omega0: Vec<f64>,
    pub omega_l: Vec<f64>,
    pub ytilde: Vec<f64>,
    pub k: Vec<f64>,
    /// φ̇₀ of every further case (name, values on the same thinned grid; Fig. 16).
    pub omega0_cases: Vec<(String, Vec<f64>)>,
    pub field: Option<FieldImage>,
    /// Closed-loop poles of the reduced P̃ at the final gain of the first case (PFC).
    pub poles_at_k: Vec<C64>,
    /// Wall time of the stage up to the time responses \[ms\] and of the verdicts (once in).
    pub stage_ms: f64,
    pub verdict_ms: Option<f64>,
    /// Why the verdicts failed, if they did.
    pub verdict_error: Option<String>,
}

/// The slow part (root-locus thresholds, k_fr sweep, full-order ASPR): tens of milliseconds at
/// n = 100.
#[derive(Debug, Clone, Default)]
pub struct SlowView {
    pub pi_kp_stable: Option<Vec<(f64, f64)>>,
    pub k_star_reduced: Option<Option<f64>>,
    pub k_star_full: Option<Option<f64>>,
    pub aspr_full: Option<std::result::Result<(bool, f64), String>>,
    pub zero_crossing_kfr: Option<Option<f64>>,
    pub real_pole_crossing_kfr: Option<Option<f64>>,
    pub complex_pole_crossing_kfr: Option<Option<f64>>,
    /// PI root locus on the full model: (k_P, closed-loop poles with |s| < MAP_RADIUS).
    pub locus_pi: Option<Vec<(f64, Vec<C64>)>>,
    pub ms: f64,
}

fn near(v: &[C64]) -> Vec<C64> {
    v.iter().copied().filter(|z| z.norm() < MAP_RADIUS).collect()
}

/// The friction curve view of a scenario.
pub(crate) fn friction_view(sc: &Scenario, kfr: f64) -> FrictionView {
    let f = Friction::from(&sc.friction);
    let w_max = 5.0f64.max(sc.design.operating_speed * 1.5);
    let curve = (0..=600)
        .map(|i| {
            let w = -0.5 + (w_max + 0.5) * i as f64 / 600.0;
            [w, f.torque(w)]
        })
        .collect();
    let w = sc.design.operating_speed;
    let (tau, slope) = f.torque_and_slope(w);
    // where (4) has the design slope: scan down from w_max for the first sign change of
    // slope − kfr (the Stribeck branch, not the steep tanh region near 0)
    let mut design_point = None;
    let g = |x: f64| f.slope(x) - kfr;
    let npts = 2000;
    let mut b = w_max;
    for i in (0..npts).rev() {
        let a = 1e-3 + (w_max - 1e-3) * i as f64 / npts as f64;
        if g(a).signum() != g(b).signum() {
            let x = crate::linear::bisect(g, a, b, 60);
            design_point = Some([x, f.torque(x)]);
            break;
        }
        b = a;
    }
    FrictionView { curve, negative: f.negative_slope_intervals(w_max), op: [w, tau, slope], design_point }
}

/// The [`AnalysisView`] of `sc` from its core and plan (`t0`: when the stage began).
pub(crate) fn analysis_view_of(sc: &Scenario, core: &Core, plan: SimPlan, t0: Instant) -> Result<AnalysisView> {
    let pfc = match &core.design {
        Ok(d) => Ok(PfcView {
            gain: d.pfc.gain,
            poles: d.pfc.poles.clone(),
            zeros: d.pfc.zeros.clone(),
            ptilde_zeros: d.aspr_reduced.zeros.clone(),
            aspr: d.aspr_reduced.aspr,
            minimum_phase: d.aspr_reduced.minimum_phase,
            relative_degree: d.aspr_reduced.relative_degree,
            hf_gain: d.aspr_reduced.hf_gain,
            sign: d.aspr_reduced.feedback_sign(),
            sylvester_cond: d.pfc.sylvester_cond,
            f_ss: analysis::pfc_statespace(&d.pfc)?,
        }),
        Err(e) => Err(e.to_string()),
    };
    let omega = freq::log_grid(1e-2, 1e3, 400);
    let analysis::Bodes { full: bode_full, reduced: bode_reduced } = analysis::bode_full_reduced(core, &omega)?;
    let mut locus_reduced = Vec::new();
    if let (Ok(d), Ok(_)) = (&core.design, &pfc) {
        // gain by gain: a gain whose roots fail is left out, not the whole locus
        for k in analysis::log_gains(sc.analysis.k_range[0], sc.analysis.k_range[1], 12) {
            if let Some(r) = analysis::rlocus_pfc_reduced(core, d, &[k]).ok().and_then(|mut v| v.poles.pop()) {
                locus_reduced.push((k, r));
            }
        }
    }
    // the PI loop at the current gains (a 2n+2 tridiagonal eigenproblem): only when PI runs
    let (pi, pi_stable_now) = if sc.controller.kind == ControllerKind::Pi {
        let p = analysis::pi_closed_loop(&core.plant, sc.controller.kp, sc.controller.ti).eigenvalues()?;
        let st = analysis::abscissa(&p) < 0.0;
        (p, st)
    } else {
        (Vec::new(), false)
    };
    Ok(AnalysisView {
        kfr: core.slope.kfr,
        linearize: core.slope.source,
        n: sc.plant.n,
        poles: near(&core.poles),
        zeros: near(&core.zeros),
        zero_abscissa: analysis::abscissa(&core.zeros),
        pole_abscissa: analysis::abscissa(&core.poles),
        rhp_zeros: core.zeros.iter().filter(|z| z.re >= 0.0).count(),
        rhp_poles: core.poles.iter().filter(|z| z.re >= 0.0).count(),
        reduced_order: sc.design.reduced_order,
        reduced_poles: core.reduced.poles.clone(),
        reduced_zeros: core.reduced.zeros.clone(),
        pfc,
        plan,
        bode_full,
        bode_reduced,
        locus_reduced,
        pi_poles_now: near(&pi),
        pi_stable_now,
        friction: friction_view(sc, core.slope.kfr),
        core_ms: core.wall_ms,
        stage_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// A finished case as the app shows it once its verdict is in.
pub fn case_view(c: &CaseResult) -> CaseView {
    CaseView {
        name: c.name.clone(),
        measures: sim::Measures { omega0: c.omega0, omega_l: c.omega_l, t_adapted: c.t_adapted, k_final: c.k_final },
        steps: c.stats.steps,
        wall_ms: c.wall_ms,
        verdict: Some(verdict_view(c)),
    }
}

/// The measures of an integrated case, its verdict pending.
fn pending_case_view(r: &sim::Run) -> CaseView {
    CaseView { name: r.name.clone(), measures: r.measures(), steps: r.stats.steps, wall_ms: r.wall_ms, verdict: None }
}

/// The verdict of a case as the app shows it.
pub(crate) fn verdict_view(c: &CaseResult) -> VerdictView {
    let fo = c.stability.full_order.as_ref();
    VerdictView {
        verdict: c.stability.verdict,
        text: c.stability.text.clone(),
        k_star_end: fo.and_then(|f| f.k_star),
        margin: fo.and_then(|f| f.margin),
        unstable_modes: fo.map_or(0, |f| f.unstable_modes),
        fastest: fo.and_then(|f| f.fastest()),
        ripple: c.stability.ripple().map(|r| (r.signal.clone(), r.freq, r.amplitude, r.growth_rate)),
        cl_poles: fo.map_or_else(Vec::new, |f| {
            f.poles
                .iter()
                .copied()
                .filter(|z| z.norm() < if z.re >= 0.0 { CL_UNSTABLE_RADIUS } else { MAP_RADIUS })
                .collect()
        }),
    }
}

/// Thins a signal to at most `max` points (keeps the ends).
fn thin(v: &[f64], stride: usize) -> Vec<f64> {
    let mut out: Vec<f64> = v.iter().step_by(stride).copied().collect();
    if let Some(&l) = v.last() {
        if !(v.len() - 1).is_multiple_of(stride) {
            out.push(l);
        }
    }
    out
}

/// A perceptual colour map (viridis-like), x in [0, 1].
pub(crate) fn colormap(x: f64) -> [u8; 3] {
    const C: [[u8; 3]; 6] =
        [[68, 1, 84], [65, 68, 135], [42, 120, 142], [34, 168, 132], [122, 209, 81], [253, 231, 37]];
    let x = if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 };
    let f = x * (C.len() - 1) as f64;
    let i = (f.floor() as usize).min(C.len() - 2);
    let w = f - i as f64;
    let mut o = [0u8; 3];
    for k in 0..3 {
        o[k] = (f64::from(C[i][k]) * (1.0 - w) + f64::from(C[i + 1][k]) * w).round() as u8;
    }
    o
}

/// Time columns of the field image at most (the app's simulations make no more frames).
pub(crate) const FIELD_COLUMNS: usize = 800;

/// [`colormap`] at 1024 levels, made once (the field image looks each pixel up).
fn colormap_lut() -> &'static [[u8; 3]; 1024] {
    static LUT: std::sync::OnceLock<[[u8; 3]; 1024]> = std::sync::OnceLock::new();
    LUT.get_or_init(|| std::array::from_fn(|i| colormap(i as f64 / 1023.0)))
}

fn field_image(tr: &sim::Trace, length: f64) -> Option<FieldImage> {
    let nt = tr.field.len();
    if nt < 2 {
        return None;
    }
    let height = tr.field[0].len();
    let stride = nt.div_ceil(FIELD_COLUMNS);
    let cols: Vec<usize> = (0..nt).step_by(stride).collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &c in &cols {
        for &v in &tr.field[c] {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !(hi > lo) {
        hi = lo + 1.0;
    }
    let width = cols.len();
    let scale = 1023.0 / (hi - lo);
    // the colour levels in the image's layout first (a frame is a column: read in order,
    // written a row apart), then the pixels row by row: pixel by pixel a column at a time
    // would cost a write per cache line (the simulation stage that makes the image is timed
    // by `pfclab bench --gui`)
    let mut level = vec![0u16; width * height];
    for (x, &c) in cols.iter().enumerate() {
        let frame = &tr.field[c];
        for node in 0..height {
            let v = frame.get(node).copied().unwrap_or(f64::NAN);
            // NaN → level 0, as colormap does; x + 0.5 truncated is x rounded for x ≥ 0
            let l = if v.is_finite() { ((v - lo) * scale).clamp(0.0, 1023.0) + 0.5 } else { 0.0 };
            level[(height - 1 - node) * width + x] = l as u16; // row 0 = load end z = L at the top
        }
    }
    let lut = colormap_lut();
    let mut rgba = Vec::with_capacity(width * height * 4);
    for &l in &level {
        let [r, g, b] = lut[usize::from(l).min(1023)];
        rgba.extend_from_slice(&[r, g, b, 255]);
    }
    Some(FieldImage {
        width,
        height,
        rgba,
        t_range: [tr.field_t[0], tr.field_t[cols[cols.len() - 1]]],
        length,
        v_range: [lo, hi],
    })
}

/// The simulation stage up to the time responses: every case of the scenario integrated
/// ([`sim::integrate_cases_frames`], in parallel, only the field frames the image shows) with
/// the controller of `plan` (made from `sc`), the traces thinned, the field image and the step
/// measures; the verdicts pending. Returns
/// the view and the runs for [`verdicts`]. Gives up with [`Error::Cancelled`] once
/// `cancel()` says so (checked every 64 integrator steps of every case).
pub(crate) fn sim_runs(
    sc: &Scenario,
    plan: &SimPlan,
    tol: Tol,
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<(SimView, Vec<sim::Run>)> {
    let t0 = Instant::now();
    sc.validate()?;
    let ctrl = plan.controller.clone()?;
    // the field image has FIELD_COLUMNS time columns at most: only every m-th frame is
    // made (the run itself is the scenario's, bit for bit: the exported TOML reproduces it)
    let frames = (sc.sim.t_end * sc.sim.field_fps + 1e-9).floor() + 1.0;
    let every =
        if frames > FIELD_COLUMNS as f64 { (frames / FIELD_COLUMNS as f64).ceil().min(1e6) as usize } else { 1 };
    let runs = sim::integrate_cases_frames(sc, ctrl, cancel, every)?;
    let first = &runs[0];
    let tr = &first.trace;
    let k_final = first.measures().k_final;
    let stride = tr.t.len().div_ceil(1200).max(1);
    let mut poles_at_k = Vec::new();
    if sc.controller.kind == ControllerKind::Pfc {
        if let Some((num, den, sign)) = &plan.ptilde {
            poles_at_k = poly::roots(&poly::add(den, &poly::scale(num, sign * k_final))).unwrap_or_default();
        }
    }
    let view = SimView {
        scenario: sc.clone(),
        tol,
        cases: runs.iter().map(pending_case_view).collect(),
        t: thin(&tr.t, stride),
        r: thin(&tr.r, stride),
        omega0: thin(&tr.omega0, stride),
        omega_l: thin(&tr.omega_l, stride),
        ytilde: thin(&tr.ytilde, stride),
        k: thin(&tr.k, stride),
        omega0_cases: runs.iter().skip(1).map(|c| (c.name.clone(), thin(&c.trace.omega0, stride))).collect(),
        field: field_image(tr, sc.plant.l),
        poles_at_k,
        stage_ms: t0.elapsed().as_secs_f64() * 1e3,
        verdict_ms: None,
        verdict_error: None,
    };
    Ok((view, runs))
}

/// The end-state verdicts of `runs` ([`sim::Run::evaluate`], the cases in parallel, in
/// their order); [`Error::Cancelled`] once `cancel()` says so (checked before each case).
pub fn verdicts(runs: Vec<sim::Run>, cancel: &(dyn Fn() -> bool + Sync)) -> Result<Verdicts> {
    use rayon::prelude::*;
    let t0 = Instant::now();
    let cases = runs
        .into_par_iter()
        .map(|r| if cancel() { Err(Error::Cancelled) } else { Ok(verdict_view(&r.evaluate())) })
        .collect::<Result<_>>()?;
    Ok(Verdicts { cases, ms: t0.elapsed().as_secs_f64() * 1e3 })
}

/// The verdicts of a simulation's cases, and their wall time \[ms\].
#[derive(Debug, Clone)]
pub struct Verdicts {
    pub cases: Vec<VerdictView>,
    pub ms: f64,
}

impl SimView {
    /// Fills in the verdicts (in the cases' order).
    pub fn fill_verdicts(&mut self, v: Verdicts) {
        for (c, v) in self.cases.iter_mut().zip(v.cases) {
            c.verdict = Some(v);
        }
        self.verdict_ms = Some(v.ms);
    }

    /// True while a case waits for its verdict (and none failed).
    pub fn verdict_pending(&self) -> bool {
        self.verdict_error.is_none() && self.cases.iter().any(|c| c.verdict.is_none())
    }
}

/// The error a cancelled slow computation returns.
pub fn superseded() -> Error {
    Error::Superseded
}

/// The slow stage, piece by piece; `emit` receives each finished piece, `cancelled` is
/// polled between eigenvalue problems (returns `Err(superseded())` when it says so).
/// `cached_sweep` is the k_fr sweep of the same plant (it depends on the plant only) or None
/// to compute it; a newly computed sweep is put into `new_sweep` as soon as it is done.
pub(crate) fn slow_view(
    sc: &Scenario,
    core: &Core,
    cached_sweep: Option<&analysis::Sweep>,
    new_sweep: &mut Option<analysis::Sweep>,
    cancelled: &dyn Fn() -> bool,
    emit: &mut dyn FnMut(&SlowView),
) -> Result<()> {
    // the same time budget as `pfclab analyze` (docs/src/limits.md)
    sc.check_analysis_budget()?;
    let t0 = Instant::now();
    let mut v = SlowView::default();
    let ap = &sc.analysis;
    let check = || if cancelled() { Err(superseded()) } else { Ok(()) };
    // reduced k* (≈ 1 ms) and the full-order ASPR check (< 1 ms, the tridiagonal zero dynamics)
    if let Ok(d) = &core.design {
        v.k_star_reduced = Some(analysis::k_star(&analysis::reduced_k_stable(sc, core, d)?, ap.k_range[1]));
        check()?;
        v.aspr_full = Some(
            analysis::aspr_full(core, &d.pfc)
                .map(|c| (c.aspr, analysis::abscissa(&c.zeros)))
                .map_err(|e| e.to_string()),
        );
        v.ms = t0.elapsed().as_secs_f64() * 1e3;
        emit(&v);
    }
    // PI stable interval on the full model (a few ms: the frequency response's crossings,
    // confirmed by the locus' spectra)
    check()?;
    v.pi_kp_stable = Some(analysis::pi_kp_stable(sc, core, &check)?);
    // PI locus points for the plot (PI controller only), each spectrum continued from the last
    if sc.controller.kind == ControllerKind::Pi {
        let gains = analysis::log_gains(ap.kp_range[0], ap.kp_range[1], 6);
        let (l, _) = analysis::pi_spectra(&core.plant, sc.controller.ti, &gains, &check)?;
        v.locus_pi = Some(l.gains.iter().zip(&l.poles).map(|(&k, p)| (k, near(p))).collect());
    }
    v.ms = t0.elapsed().as_secs_f64() * 1e3;
    emit(&v);
    // the k_fr sweep (≈ 15 ms at n = 100, cached: it depends on the plant only)
    if cached_sweep.is_none() {
        check()?;
        *new_sweep = Some(analysis::sweep(sc)?);
    }
    if let Some(sw) = new_sweep.as_ref().or(cached_sweep) {
        v.zero_crossing_kfr = Some(sw.zero_crossing_kfr);
        v.real_pole_crossing_kfr = Some(sw.real_pole_crossing_kfr);
        v.complex_pole_crossing_kfr = Some(sw.complex_pole_crossing_kfr);
        v.ms = t0.elapsed().as_secs_f64() * 1e3;
        emit(&v);
    }
    // full-order k* (a few ms: the frequency response's crossings, confirmed by the spectra
    // of the full-order locus)
    if let Ok(d) = &core.design {
        check()?;
        v.k_star_full = Some(analysis::k_star(&analysis::full_k_stable(sc, core, d, &check)?, ap.k_range[1]));
        v.ms = t0.elapsed().as_secs_f64() * 1e3;
        emit(&v);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field image puts the load end (the last point) in row 0 and frame c in column
    /// c / stride, each pixel the colour map at its level in [min, max]; a NaN is level 0.
    #[test]
    fn the_field_image_is_the_colour_map_of_the_frames() {
        let (frames, points) = (2 * FIELD_COLUMNS + 1, 7);
        let mut tr = sim::Trace::default();
        for c in 0..frames {
            tr.field_t.push(c as f64 * 0.04);
            tr.field.push((0..points).map(|i| (c as f64 * 0.37 + i as f64 * 1.3).sin()).collect());
        }
        tr.field[4][2] = f64::NAN;
        let img = field_image(&tr, 2.5).unwrap();
        // 1601 frames, every third (stride ⌈1601 / 800⌉ = 3): 534 columns
        assert_eq!((img.width, img.height), (534, points));
        assert_eq!(img.t_range, [0.0, tr.field_t[3 * 533]]);
        let (lo, hi) = (img.v_range[0], img.v_range[1]);
        assert!(lo < -0.99 && hi > 0.99 && lo >= -1.0 && hi <= 1.0);
        let px = |x: usize, row: usize| &img.rgba[4 * (row * img.width + x)..4 * (row * img.width + x) + 4];
        for x in [0, 1, 200, 533] {
            for node in 0..points {
                let v = tr.field[3 * x][node];
                let want = if v.is_finite() {
                    colormap(((v - lo) / (hi - lo) * 1023.0).round() / 1023.0)
                } else {
                    colormap(0.0)
                };
                let got = px(x, points - 1 - node);
                assert_eq!(&got[..3], &want[..], "column {x}, point {node}");
                assert_eq!(got[3], 255);
            }
        }
        // the NaN of frame 4 is not in a kept column; put one in frame 3 (column 1)
        tr.field[3][2] = f64::NAN;
        let img = field_image(&tr, 2.5).unwrap();
        assert_eq!(&img.rgba[4 * ((points - 1 - 2) * img.width + 1)..][..3], &colormap(0.0)[..]);
    }
}
