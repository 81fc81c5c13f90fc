//! Stability verdicts of a run, from the physics rather than from an amplitude threshold.
//!
//! Three independent pieces of evidence per case:
//! 1. **λ-tracking** (the paper's success criterion, (27)): whether, and from when, |e| ≤ λ
//!    holds to the end of the run, and the final gain k.
//! 2. **The full-order linear loop at the end state**: the plant (10)-(11) linearized at the
//!    operating point the run ended in (the mean φ̇_L over the ripple window, with the slope
//!    of (4) there, which is not the design slope), closed with the final controller (for
//!    PFC: u = sign·k_final·e on P + F, the F of the design, the full-order model, not the
//!    reduced one). Its eigenvalues come from the tridiagonal closed loop
//!    ([`crate::analysis::pfc_closed_loop`]; O(n) by the transfer form, O(n²) where the QL
//!    is needed); the stable gain intervals, k*_full and the
//!    margin k_final / k*_full from the frequency response ([`crate::linear::nyquist`], O(n)
//!    per frequency). Stable means every closed-loop eigenvalue has Re < 0.
//! 3. **The simulated residual oscillation** ([`super::metrics::ripple`]) of φ̇₀ and φ̇_L over
//!    the last third of the run: dominant frequency, amplitude and the growth rate of its
//!    envelope.
//!
//! The verdict word ([`Verdict`]) combines them:
//! - `diverged`: the run left its bound or the integrator failed;
//! - `limit-cycle`: the simulated oscillation is resolved (above ten times the integrator's
//!   tolerance at that signal level), does not decay (its envelope's σ is not two standard
//!   errors below 0), and either carries the load speed across a change of the loop's
//!   linear stability (linearized at the lowest or the highest φ̇_L of the window, or where
//!   the slope of (4) is steepest in between, the loop's verdict differs from the one at the
//!   mean) or reverses the load (φ̇_L changes sign: the load sticks, and (4) jumps by 2 τ_st
//!   through its tanh). The oscillation then lives on the friction curve's nonlinearity
//!   (stick–slip), not on a linear mode;
//! - otherwise the linear loop at the end state decides:
//!   - unstable, PFC, the fastest-growing mode above the frequency band of the reduced model
//!     the PFC was designed on (its highest pole): `spillover`. The design never saw these
//!     modes, and e is formed from ỹ = y + y_F, which hides them, so λ-tracking does not react;
//!   - unstable otherwise (a mode inside the design band, or PI / no control): `unstable`;
//!   - stable, PFC, |e| > λ at the end: `not-adapted` (the gain is still adapting);
//!   - stable: `stable`.
//!
//! No amplitude threshold decides a verdict: stable/unstable is the sign of the rightmost
//! eigenvalue, "nonlinear" is whether the oscillation reaches where the friction curve
//! changes the linear verdict, "decaying" is a statistical test on the envelope, and the
//! resolution floor only asks whether the simulation resolves the oscillation at all.
//! Beside the dominant ripple, the simulated envelope at the frequency of the fastest
//! predicted unstable mode (`mode_ripple`) shows whether the run grows as predicted.

use super::closed_loop::{ClosedLoop, Controller};
use super::metrics::{self, Ripple};
use super::{Divergence, Trace};
use crate::analysis;
use crate::linear::poly::fmt_g;
use crate::linear::tridiag::C64;
use crate::scenario::Scenario;
use crate::signal::Signal;
use serde::Serialize;

/// The verdict of a case: what the physics says about the end state of a run. Its evidence
/// travels beside it in [`Stability`]; reports, JSON files and maps show it by its
/// [`word`](Verdict::word) (serde reads and writes the same words).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The full-order loop at the end state is stable (and λ-tracking reached its band).
    Stable,
    /// PFC: unstable full-order modes above the design model's band; the ripple grows.
    Spillover,
    /// Unstable at the end state, the oscillation still grows (inside the design band, or PI).
    Unstable,
    /// Unstable at the end state, but the simulated oscillation has saturated.
    LimitCycle,
    /// PFC: |e| > λ at the end of the run; the gain is still adapting.
    NotAdapted,
    /// The run left its bound or failed.
    Diverged,
}

impl Verdict {
    /// The word used in reports, JSON and maps.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Stable => "stable",
            Verdict::Spillover => "spillover",
            Verdict::Unstable => "unstable",
            Verdict::LimitCycle => "limit-cycle",
            Verdict::NotAdapted => "not-adapted",
            Verdict::Diverged => "diverged",
        }
    }

    /// The loop works as intended.
    pub fn is_stable(self) -> bool {
        self == Verdict::Stable
    }

    /// The verdict of a word ([`Verdict::word`]), None for any other text.
    pub fn from_word(word: &str) -> Option<Verdict> {
        Verdict::ALL.into_iter().find(|v| v.word() == word)
    }

    /// The verdict's place in [`Verdict::ALL`] (0 stable … 5 diverged), the value the maps and
    /// recordings plot.
    pub fn index(self) -> usize {
        Verdict::ALL.iter().position(|&v| v == self).unwrap_or(Verdict::ALL.len())
    }

    /// All verdicts, in the order of the maps' colour scale (best first).
    pub const ALL: [Verdict; 6] = [
        Verdict::Stable,
        Verdict::NotAdapted,
        Verdict::Spillover,
        Verdict::Unstable,
        Verdict::LimitCycle,
        Verdict::Diverged,
    ];
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.word())
    }
}

/// λ-tracking's own criterion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LambdaTracking {
    /// The time after which |e| ≤ λ holds to the end \[s\] (None: |e| > λ at the end).
    pub held_from: Option<f64>,
    /// k at the end of the run [N m s/rad].
    pub k_final: f64,
    /// λ [rad/s].
    pub lambda: f64,
}

/// The full-order closed loop, linearized at the end state of the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FullOrder {
    /// All closed-loop eigenvalues have Re < 0.
    pub stable: bool,
    /// Load speed φ̇_L of the operating point (mean over the ripple window) [rad/s].
    pub speed: f64,
    /// Slope of (4) there, the k_fr of (10)-(11) [N m s].
    pub slope: f64,
    /// Lowest and highest φ̇_L over the ripple window [rad/s].
    pub speed_range: [f64; 2],
    /// The loop linearized at the lowest φ̇_L, at the speed of the steepest negative (or
    /// least positive) slope of (4) in between, and at the highest: [speed, slope, stable];
    /// empty when the ripple is unresolved or decays (then they cannot change the verdict).
    pub range_checks: Vec<(f64, f64, bool)>,
    /// φ̇_L changes sign over the window (the load sticks and reverses).
    pub load_reverses: bool,
    /// The loop gain: k_final (PFC) or k_P (PI) [N m s/rad]; 0 without a controller.
    pub gain: f64,
    /// Number of unstable closed-loop modes (a complex pair counts once).
    pub unstable_modes: usize,
    /// The rightmost eigenvalues (upper half plane, up to 8, by descending Re) [1/s, rad/s].
    pub rightmost: Vec<[f64; 2]>,
    /// Gain intervals of the loop with no RHP pole (the last may end at +∞, shown as None).
    pub stable_gains: Vec<(f64, Option<f64>)>,
    /// k*: the lower end of the stable interval that reaches k = ∞ (PFC).
    pub k_star: Option<f64>,
    /// k_final / k*_full (PFC): below 1 the adapted gain is too small for the full-order loop.
    pub margin: Option<f64>,
    /// The highest frequency the design model represents (largest |pole| of the reduced
    /// model P_r) [rad/s] (PFC).
    pub design_band: Option<f64>,
    /// Why the gain intervals are missing, if they are.
    pub error: Option<String>,
    /// All closed-loop eigenvalues (for maps; not in the JSON).
    #[serde(skip)]
    pub poles: Vec<C64>,
}

impl FullOrder {
    /// The rightmost eigenvalue (σ, ω).
    pub fn fastest(&self) -> Option<[f64; 2]> {
        self.rightmost.first().copied()
    }
}

/// Everything the verdict of one case is made of.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stability {
    pub verdict: Verdict,
    /// PFC only.
    pub lambda_tracking: Option<LambdaTracking>,
    /// None if the run diverged or the linearization failed (then `text` says why).
    pub full_order: Option<FullOrder>,
    /// Ripples of φ̇₀ and φ̇_L (those that could be measured).
    pub ripples: Vec<Ripple>,
    /// The dominant ripple's index in `ripples` (the larger amplitude).
    pub dominant: Option<usize>,
    /// The simulated envelope at the fastest predicted unstable mode (its frequency ± 2 %),
    /// of whichever of φ̇₀ and φ̇_L carries it more (None if the loop is stable).
    pub mode_ripple: Option<Ripple>,
    /// One sentence for a control engineer.
    pub text: String,
}

impl Stability {
    /// The verdict of a run whose full-order loop is not known (it diverged, or it could not
    /// be linearized at its end state).
    fn without_full_order(
        verdict: Verdict,
        lambda_tracking: Option<LambdaTracking>,
        ripples: Vec<Ripple>,
        dominant: Option<usize>,
        text: String,
    ) -> Stability {
        Stability { verdict, lambda_tracking, full_order: None, ripples, dominant, mode_ripple: None, text }
    }

    /// The dominant ripple (larger amplitude of φ̇₀ and φ̇_L).
    pub fn ripple(&self) -> Option<&Ripple> {
        self.dominant.and_then(|i| self.ripples.get(i))
    }
}

/// The ripple window of a run that ended at `t_end`: its last third.
pub(crate) fn ripple_window_start(t_end: f64) -> f64 {
    t_end * 2.0 / 3.0
}

/// The closed-loop eigenvalues with the plant linearized at load speed `speed`, and the loop gain.
fn closed_loop_eigs(cl: &ClosedLoop, speed: f64, k_final: f64) -> crate::Result<(Vec<C64>, f64, Option<f64>, f64)> {
    let slope = cl.friction.slope(speed);
    let plant = cl.shaft.velocity_realization(slope);
    let (eig, gain, band) = match &cl.controller {
        Controller::Pfc { f, sign, band, .. } => {
            (analysis::pfc_closed_loop_poles(&plant, f, *sign, k_final)?, k_final, Some(*band))
        }
        Controller::Pi { kp, ti } => (analysis::pi_closed_loop(&plant, *kp, *ti).eigenvalues()?, *kp, None),
        Controller::None => (plant.poles()?, 0.0, None),
    };
    Ok((eig, gain, band, slope))
}

/// The full-order loop at the end state; the loop at the ends of the speed range (and at the
/// steepest slope in between) only if `check_range` (a resolved ripple that does not decay,
/// the only case in which they can change the verdict).
fn linear_end_state(
    cl: &ClosedLoop,
    speed: f64,
    speed_range: [f64; 2],
    k_final: f64,
    check_range: bool,
) -> crate::Result<FullOrder> {
    let (eig, gain, design_band, slope) = closed_loop_eigs(cl, speed, k_final)?;
    let plant = cl.shaft.velocity_realization(slope);
    let stable_at = |w: f64| -> crate::Result<(f64, f64, bool)> {
        let (e, _, _, sl) = closed_loop_eigs(cl, w, k_final)?;
        Ok((w, sl, e.iter().all(|z| z.re < 0.0)))
    };
    let [lo, hi] = speed_range;
    // the steepest (most negative) slope of (4) over the range, on a grid of 400 speeds
    let steepest = (0..=400).map(|i| lo + (hi - lo) * i as f64 / 400.0).fold((lo, f64::INFINITY), |best, w| {
        let sl = cl.friction.slope(w);
        if sl < best.1 {
            (w, sl)
        } else {
            best
        }
    });
    let range_checks =
        if check_range && hi > lo { vec![stable_at(lo)?, stable_at(steepest.0)?, stable_at(hi)?] } else { vec![] };
    let mut upper: Vec<C64> = eig.iter().copied().filter(|z| z.im >= 0.0).collect();
    upper.sort_by(|a, b| b.re.total_cmp(&a.re));
    let unstable_modes = upper.iter().filter(|z| z.re >= 0.0).count();
    let rightmost: Vec<[f64; 2]> = upper.iter().take(8).map(|z| [z.re, z.im]).collect();
    let mut fo = FullOrder {
        stable: unstable_modes == 0,
        speed,
        slope,
        speed_range,
        range_checks,
        load_reverses: lo < 0.0 && hi > 0.0,
        gain,
        unstable_modes,
        rightmost,
        stable_gains: vec![],
        k_star: None,
        margin: None,
        design_band,
        error: None,
        poles: eig,
    };
    let margins = match &cl.controller {
        Controller::Pfc { f, sign, .. } => {
            let (poles, zeros) = (plant.poles()?, plant.zeros()?);
            let (fp, fz) = (f.poles()?, f.zeros()?);
            let fe = |s: C64| f.eval(s);
            Some(analysis::pfc_margins_with(&plant, &poles, &zeros, &fe, &fp, &fz, *sign))
        }
        Controller::Pi { ti, .. } => {
            let (poles, zeros) = (plant.poles()?, plant.zeros()?);
            Some(analysis::pi_margins(&plant, &poles, &zeros, *ti))
        }
        Controller::None => None,
    };
    match margins {
        Some(Ok(gs)) => {
            fo.stable_gains = gs.stable.iter().map(|&(a, b)| (a, b.is_finite().then_some(b))).collect();
            if matches!(cl.controller, Controller::Pfc { .. }) {
                fo.k_star = gs.k_star();
                fo.margin = fo.k_star.map(|ks| k_final / ks);
            }
        }
        Some(Err(e)) => fo.error = Some(e.to_string()),
        None => {}
    }
    Ok(fo)
}

/// The verdict of a finished (or diverged) run.
pub(crate) fn assess(sc: &Scenario, cl: &ClosedLoop, trace: &Trace, divergence: Option<&Divergence>) -> Stability {
    let t_end = trace.t.last().copied().unwrap_or(0.0);
    let from = ripple_window_start(t_end);
    let mut ripples = Vec::new();
    if divergence.is_none() {
        for sig in Signal::SPEEDS {
            if let Some(r) = metrics::ripple(sig.name(), &trace.t, trace.signal(sig), from) {
                ripples.push(r);
            }
        }
    }
    let dominant = (0..ripples.len()).max_by(|&a, &b| ripples[a].amplitude.total_cmp(&ripples[b].amplitude));
    let k_final = trace.k.last().copied().unwrap_or(0.0);
    let lambda_tracking = match cl.controller {
        Controller::Pfc { lambda, .. } => {
            Some(LambdaTracking { held_from: metrics::adapted_time(&trace.t, &trace.e, lambda), k_final, lambda })
        }
        _ => None,
    };
    if let Some(d) = divergence {
        let text = format!("diverged: {} = {} at t = {:.2} s", d.signal, fmt_g(d.value, 3), d.t);
        return Stability::without_full_order(Verdict::Diverged, lambda_tracking, ripples, dominant, text);
    }
    let i0 = trace.t.iter().position(|&t| t >= from).unwrap_or(0);
    let tail = &trace.omega_l[i0.min(trace.omega_l.len())..];
    let speed = if tail.is_empty() { 0.0 } else { tail.iter().sum::<f64>() / tail.len() as f64 };
    let range = tail.iter().fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], &v| [a.min(v), b.max(v)]);
    let range = if range[0] <= range[1] { range } else { [speed, speed] };
    // resolution of the simulated signals: ten times the integrator's tolerance there
    let resolved = |r: &Ripple| {
        let level = trace.signal(Signal::from_name(&r.signal).unwrap_or(Signal::OmegaL)).last().copied().unwrap_or(0.0);
        r.amplitude > 10.0 * (sc.sim.atol + sc.sim.rtol * level.abs())
    };
    let rip = dominant.map(|i| &ripples[i]);
    let sustained = rip.is_some_and(|r| resolved(r) && !r.decaying());
    let full_order = match linear_end_state(cl, speed, range, k_final, sustained) {
        Ok(fo) => fo,
        Err(e) => {
            let text = format!("unknown: the loop could not be linearized at the end state ({e})");
            // without the linear verdict only the simulation speaks: call it what it shows
            let verdict = match dominant.map(|i| &ripples[i]) {
                Some(r) if r.growing() => Verdict::Unstable,
                _ => Verdict::Stable,
            };
            return Stability::without_full_order(verdict, lambda_tracking, ripples, dominant, text);
        }
    };
    // the simulated envelope at the fastest predicted unstable mode
    let mode_ripple = match full_order.fastest() {
        Some([sg, w]) if sg >= 0.0 && w > 0.0 => {
            let band = Some([0.98 * w, 1.02 * w]);
            let [a, b] =
                Signal::SPEEDS.map(|sig| metrics::ripple_near(sig.name(), &trace.t, trace.signal(sig), from, band));
            match (a, b) {
                (Some(a), Some(b)) => Some(if b.amplitude > a.amplitude { b } else { a }),
                (a, b) => a.or(b),
            }
        }
        _ => None,
    };
    let crosses = full_order.range_checks.iter().any(|c| c.2 != full_order.stable) || full_order.load_reverses;
    let nonlinear = crosses && sustained;
    let is_pfc = matches!(cl.controller, Controller::Pfc { .. });
    let verdict = if nonlinear {
        Verdict::LimitCycle
    } else if !full_order.stable {
        let above_band = match (full_order.fastest(), full_order.design_band) {
            (Some([_, w]), Some(band)) => w > band,
            _ => false,
        };
        if is_pfc && above_band {
            Verdict::Spillover
        } else {
            Verdict::Unstable
        }
    } else if is_pfc && lambda_tracking.as_ref().is_some_and(|l| l.held_from.is_none()) {
        Verdict::NotAdapted
    } else {
        Verdict::Stable
    };
    let text =
        describe(verdict, lambda_tracking.as_ref(), &full_order, rip, rip.is_some_and(&resolved), mode_ripple.as_ref());
    Stability { verdict, lambda_tracking, full_order: Some(full_order), ripples, dominant, mode_ripple, text }
}

fn signal_label(s: &str) -> &'static str {
    Signal::from_name(s).unwrap_or(Signal::OmegaL).label()
}

/// σ as text with its standard error.
fn growth_text(r: &Ripple) -> String {
    match (r.growth_rate, r.growth_se) {
        (Some(g), Some(se)) => format!("σ = {g:+.4} ± {se:.4} 1/s"),
        _ => "growth not measurable (window too short)".into(),
    }
}

fn describe(
    v: Verdict,
    lt: Option<&LambdaTracking>,
    fo: &FullOrder,
    rip: Option<&Ripple>,
    resolved: bool,
    mode: Option<&Ripple>,
) -> String {
    let at = format!("at φ̇_L = {:.3} rad/s (slope of (4) {:+.2} N m s)", fo.speed, fo.slope);
    let gain = if lt.is_some() {
        format!("k = {}", fmt_g(fo.gain, 4))
    } else if fo.gain > 0.0 {
        format!("k_P = {}", fmt_g(fo.gain, 4))
    } else {
        "no control".into()
    };
    let fastest = fo.fastest().map_or(String::new(), |[s, w]| format!("σ = {s:+.4} 1/s at ω = {w:.2} rad/s"));
    let kstar = match (fo.k_star, fo.margin) {
        (Some(ks), Some(m)) => format!("; it needs k > k*_full = {} (margin k/k* = {:.3})", fmt_g(ks, 4), m),
        _ => String::new(),
    };
    let ripple = match rip {
        Some(r) if resolved => format!(
            "; simulated {} ripple ±{} rad/s at {:.2} rad/s, {}",
            signal_label(&r.signal),
            fmt_g(r.amplitude, 3),
            r.freq,
            growth_text(r)
        ),
        _ => "; no resolved ripple in the last third of the run".into(),
    };
    let mode = match mode {
        Some(m) => format!(
            "; at the fastest mode the simulated {} envelope is ±{} rad/s at {:.2} rad/s, {}",
            signal_label(&m.signal),
            fmt_g(m.amplitude, 3),
            m.freq,
            growth_text(m)
        ),
        None => String::new(),
    };
    let held = match lt {
        Some(l) => match l.held_from {
            Some(t) => format!("|e| ≤ λ = {} from t = {:.1} s, ", l.lambda, t),
            None => format!("|e| > λ = {} at the end, ", l.lambda),
        },
        None => String::new(),
    };
    let word = |s: bool| if s { "stable" } else { "unstable" };
    match v {
        Verdict::Stable => format!("stable: {held}the full-order loop {at} with {gain} has all poles in the LHP (rightmost {fastest}){kstar}{ripple}"),
        Verdict::Spillover => format!(
            "spillover: {held}but the full-order loop {at} with {gain} has {} unstable mode(s) above the design model's {:.2} rad/s, fastest {fastest}{kstar}{mode}{ripple}",
            fo.unstable_modes,
            fo.design_band.unwrap_or(f64::NAN)
        ),
        Verdict::Unstable => format!("unstable: {held}the full-order loop {at} with {gain} has {} unstable mode(s), fastest {fastest}{kstar}{mode}{ripple}", fo.unstable_modes),
        Verdict::LimitCycle => {
            let [lo, hi] = fo.speed_range;
            let checks: Vec<String> = fo.range_checks.iter().map(|(w, sl, st)| format!("{} at φ̇_L = {w:.3} (slope {sl:+.1})", word(*st))).collect();
            let rev = if fo.load_reverses { "; the load reverses (sticks) within the window" } else { "" };
            format!(
                "limit-cycle: {held}φ̇_L oscillates over {lo:.3} … {hi:.3} rad/s and does not decay; linearized with {gain} the loop is {} at the mean φ̇_L = {:.3} rad/s, {}{rev}: the oscillation lives on the friction nonlinearity{ripple}",
                word(fo.stable),
                fo.speed,
                checks.join(", "),
            )
        }
        Verdict::NotAdapted => format!("not-adapted: {held}k = {} is still adapting; the full-order loop at that gain is stable (rightmost {fastest}){kstar}{ripple}", fmt_g(fo.gain, 4)),
        Verdict::Diverged => "diverged".into(),
    }
}

/// The verdicts and measures of one run, flat (a point of an atlas, a row of the mesh study;
/// the field names are the keys of the atlas files, kept as they are).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SimVerdict {
    /// The verdict of the run, written as its word (stable, not-adapted, spillover,
    /// unstable, limit-cycle, diverged).
    pub verdict: Verdict,
    /// Stability margin k_final / k*_full of the full-order loop at the run's end state
    /// (`null`: no k*_full; > 1: the adapted gain is beyond the full-order loop's threshold).
    pub margin: Option<f64>,
    /// The run stayed within the divergence bound.
    pub bounded: bool,
    /// The verdict is `stable` (kept as a column of the atlas files; always equal to
    /// `verdict.is_stable()`).
    pub stable: bool,
    /// Where it diverged or what oscillates.
    pub note: Option<String>,
    pub omega0_t_rise: Option<f64>,
    pub omega0_t_settle: Option<f64>,
    pub omega0_overshoot_pct: f64,
    pub omegal_t_rise: Option<f64>,
    pub omegal_t_settle: Option<f64>,
    pub omegal_overshoot_pct: f64,
    /// Time after which |e| ≤ λ (PFC).
    pub t_adapted: Option<f64>,
    pub k_final: f64,
    /// Integrator steps.
    pub steps: usize,
}

/// The verdicts and measures of a run (what an atlas point and a mesh-study row keep): the
/// verdict word of [`crate::sim::verdict`] and the margin k_final / k*_full of the
/// full-order loop at the run's end state (the atlas falls back to the design point's k*).
pub fn sim_verdict(r: &super::CaseResult) -> SimVerdict {
    let note = (!r.is_stable()).then(|| r.stability.text.clone());
    SimVerdict {
        verdict: r.stability.verdict,
        // k_final / k*_full of the full-order loop at the run's end state
        margin: r.stability.full_order.as_ref().and_then(|f| f.margin),
        bounded: r.divergence.is_none(),
        stable: r.is_stable(),
        note,
        omega0_t_rise: r.omega0.t_rise,
        omega0_t_settle: r.omega0.t_settle,
        omega0_overshoot_pct: r.omega0.overshoot_pct,
        omegal_t_rise: r.omega_l.t_rise,
        omegal_t_settle: r.omega_l.t_settle,
        omegal_overshoot_pct: r.omega_l.overshoot_pct,
        t_adapted: r.t_adapted,
        k_final: r.k_final,
        steps: r.stats.steps,
    }
}
