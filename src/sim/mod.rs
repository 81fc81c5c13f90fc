//! Nonlinear closed-loop simulation (§5, §3.2): plant (8) with friction (4), PFC +
//! λ-tracking (25)-(28) or PI (16), noise, disturbances, parameter variation.

pub mod closed_loop;
pub mod integrate;
pub mod metrics;
pub mod modal;
pub mod rodas4;
pub mod run_types;
pub mod signals;
pub mod verdict;
pub mod wsolve;

use crate::analysis;
use crate::error::{invalid, Error, Result};
use crate::model::friction::Friction;
use crate::model::shaft::Shaft;
use crate::scenario::{limits, ControllerKind, Scenario};
use crate::signal::Signal;
use closed_loop::{ClosedLoop, Controller};
use integrate::hermite;
use metrics::{Oscillation, StepMetrics};
use run_types::{Divergence, Stats, Tolerances};
use signals::Signals;
use std::time::Instant;
use verdict::Stability;

/// Sampled signals of one run (uniform output grid; values from the integrator's cubic
/// Hermite interpolant between accepted steps).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    pub t: Vec<f64>,
    pub r: Vec<f64>,
    pub yr: Vec<f64>,
    pub omega0: Vec<f64>,
    pub omega_l: Vec<f64>,
    pub ytilde: Vec<f64>,
    pub e: Vec<f64>,
    pub u: Vec<f64>,
    pub k: Vec<f64>,
    /// Times of the field snapshots \[s\].
    pub field_t: Vec<f64>,
    /// φ̇(z_i, t) at min(n + 1, `sim.field_nodes`) points evenly spaced from z = 0 to z = L
    /// ([`FieldGrid`]; every node up to n = 100 by default), one vector per snapshot.
    pub field: Vec<Vec<f64>>,
}

impl Trace {
    /// The samples of signal `s` (on [`Trace::t`]).
    pub fn signal(&self, s: Signal) -> &[f64] {
        match s {
            Signal::R => &self.r,
            Signal::Yr => &self.yr,
            Signal::Omega0 => &self.omega0,
            Signal::OmegaL => &self.omega_l,
            Signal::Ytilde => &self.ytilde,
            Signal::E => &self.e,
            Signal::U => &self.u,
            Signal::K => &self.k,
        }
    }
}

/// How many samples to make room for: `want` within `cap`, none if `want` is not finite.
fn room(want: f64, cap: f64) -> usize {
    if want.is_finite() {
        want.clamp(0.0, cap) as usize
    } else {
        0
    }
}

impl Trace {
    /// Empty, with room for `signals` samples and `frames` field frames (a long run's vectors
    /// would otherwise be copied as they grow).
    fn with_capacity(signals: usize, frames: usize) -> Trace {
        let v = || Vec::with_capacity(signals);
        Trace {
            t: v(),
            r: v(),
            yr: v(),
            omega0: v(),
            omega_l: v(),
            ytilde: v(),
            e: v(),
            u: v(),
            k: v(),
            field_t: Vec::with_capacity(frames),
            field: Vec::with_capacity(frames),
        }
    }
}

/// The result of one case.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    pub name: String,
    pub trace: Trace,
    pub stats: Stats,
    pub wall_ms: f64,
    /// Set if the run left the bound (it stopped there).
    pub divergence: Option<Divergence>,
    /// Ripples that do not decay at the end of the run (from `stability.ripples`).
    pub oscillations: Vec<Oscillation>,
    /// Measures after the measured step.
    pub omega0: StepMetrics,
    pub omega_l: StepMetrics,
    /// The time after which |e| ≤ λ (PFC only).
    pub t_adapted: Option<f64>,
    pub k_final: f64,
    /// The verdict and its evidence: λ-tracking, the full-order loop at the end state, the ripple.
    pub stability: Stability,
}

impl CaseResult {
    /// The verdict is [`verdict::Verdict::Stable`].
    pub fn is_stable(&self) -> bool {
        self.stability.verdict.is_stable()
    }
}

/// The controller of a scenario: for PFC the design is made on `design` (the nominal
/// scenario) and the sign of the adaptive law is taken from the designed P̃
/// ([the gain sign](crate::model::choices#the-sign-of-the-adaptive-gain)).
pub fn controller_for(design: &Scenario) -> Result<Controller> {
    match design.controller.kind {
        ControllerKind::Pfc => controller_from_core(design, &analysis::core(design)?),
        _ => controller_from_core_opt(design, None),
    }
}

/// [`controller_for`] with the analysis core already computed for `design`.
pub(crate) fn controller_from_core(design: &Scenario, core: &analysis::Core) -> Result<Controller> {
    controller_from_core_opt(design, Some(core))
}

fn controller_from_core_opt(design: &Scenario, core: Option<&analysis::Core>) -> Result<Controller> {
    let c = &design.controller;
    Ok(match c.kind {
        ControllerKind::Pi => Controller::Pi { kp: c.kp, ti: c.ti },
        ControllerKind::None => Controller::None,
        ControllerKind::Pfc => {
            let core = core.ok_or_else(|| Error::Usage("the PFC controller needs the analysis".into()))?;
            let d = core.design.as_ref().map_err(|e| Error::NeedsDesign {
                what: "the PFC controller needs a design".into(),
                source: Box::new(e.clone()),
            })?;
            let sign = d.aspr_reduced.feedback_sign();
            Controller::Pfc {
                f: analysis::pfc_statespace(&d.pfc)?,
                sign,
                lambda: c.lambda,
                xi: c.xi,
                k0: initial_gain(design, core, d)?,
                band: core.reduced.poles.iter().map(|p| p.norm()).fold(0.0, f64::max),
            }
        }
    })
}

/// k(0) of λ-tracking: k0, or with a gain floor m > 0 max(k0, m · k*_full), k*_full of the
/// full-order P + F at the design's linearization (from the frequency response).
pub(crate) fn initial_gain(design: &Scenario, core: &analysis::Core, d: &analysis::Design) -> Result<f64> {
    let c = &design.controller;
    if c.gain_floor <= 0.0 {
        return Ok(c.k0);
    }
    let gs = analysis::pfc_margins(&core.plant, &core.poles, &core.zeros, &d.pfc, d.aspr_reduced.feedback_sign())?;
    let ks = gs.k_star().ok_or_else(|| {
        invalid(
            "controller.gain_floor",
            c.gain_floor,
            &format!(
                "the full-order P + F has no k* (no gain stabilizes it for all larger gains; {} RHP zeros)",
                gs.z_inf
            ),
        )
    })?;
    Ok(c.k0.max(c.gain_floor * ks))
}

/// Simulates the plant of `plant_sc` with `controller`, inputs and settings of `plant_sc`.
pub fn simulate(plant_sc: &Scenario, controller: Controller, name: &str) -> Result<CaseResult> {
    let shaft = Shaft::new(&plant_sc.plant);
    let cl = ClosedLoop::new(shaft, Friction::from(&plant_sc.friction), controller);
    let x0 = cl.initial_state(plant_sc.sim.initial_speed);
    simulate_loop(plant_sc, &cl, x0, name)
}

/// [`simulate`] that stops with [`Error::Cancelled`] as soon as `cancel()` says so.
pub fn simulate_cancellable(
    plant_sc: &Scenario,
    controller: Controller,
    name: &str,
    cancel: &dyn Fn() -> bool,
) -> Result<CaseResult> {
    Ok(integrate_case_frames(plant_sc, controller, name, cancel, 1)?.evaluate())
}

/// Simulates a prepared loop from `x0`.
pub fn simulate_loop(sc: &Scenario, cl: &ClosedLoop, x: Vec<f64>, name: &str) -> Result<CaseResult> {
    let (trace, stats, wall_ms, divergence) = integrate_loop(sc, cl, x, &|| false, 1)?;
    Ok(evaluate(sc, cl, name, trace, stats, wall_ms, divergence))
}

/// One case integrated, its verdict not yet made: the time responses are ready, the
/// end-state verdict ([`Run::evaluate`], the full-order loop at the end state, as long as
/// the integration at n = 100) is left to the caller. The app shows the traces first.
#[derive(Debug, Clone)]
pub struct Run {
    /// The case's scenario and closed loop (the verdict needs them).
    pub sc: Scenario,
    pub cl: ClosedLoop,
    pub name: String,
    pub trace: Trace,
    pub stats: Stats,
    /// Wall time of the integration \[ms\].
    pub wall_ms: f64,
    pub divergence: Option<Divergence>,
}

/// The step measures of a run (cheap: no eigenvalues).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measures {
    pub omega0: StepMetrics,
    pub omega_l: StepMetrics,
    /// The time after which |e| ≤ λ (PFC only).
    pub t_adapted: Option<f64>,
    pub k_final: f64,
}

impl Run {
    /// The step measures (as [`CaseResult`] has them).
    pub fn measures(&self) -> Measures {
        measures(&self.sc, &self.cl, &self.trace)
    }

    /// The case's result with its verdict (`verdict::assess`); exactly what
    /// [`simulate`] returns.
    pub fn evaluate(self) -> CaseResult {
        evaluate(&self.sc, &self.cl, &self.name, self.trace, self.stats, self.wall_ms, self.divergence)
    }
}

/// Integrates the plant of `plant_sc` with `controller` (as [`simulate_cancellable`]) and
/// stops before the verdict, keeping every `field_every`-th field frame (1: all; frame
/// k·field_every at the scenario's rate; the frames left out still end the integrator's
/// steps, so the steps, signals and measures are bit for bit those with all frames: fewer
/// frames is less output, not another run). The frames kept agree with the full run's to rounding (not
/// always to the bit: the modal method makes its frames in batches, and nalgebra multiplies
/// a batch of up to 5 frames by another kernel than a larger one).
pub fn integrate_case_frames(
    plant_sc: &Scenario,
    controller: Controller,
    name: &str,
    cancel: &dyn Fn() -> bool,
    field_every: usize,
) -> Result<Run> {
    let shaft = Shaft::new(&plant_sc.plant);
    let cl = ClosedLoop::new(shaft, Friction::from(&plant_sc.friction), controller);
    let x0 = cl.initial_state(plant_sc.sim.initial_speed);
    let (trace, stats, wall_ms, divergence) = integrate_loop(plant_sc, &cl, x0, cancel, field_every.max(1))?;
    Ok(Run { sc: plant_sc.clone(), cl, name: name.into(), trace, stats, wall_ms, divergence })
}

fn integrate_loop(
    sc: &Scenario,
    cl: &ClosedLoop,
    mut x: Vec<f64>,
    cancel: &dyn Fn() -> bool,
    field_every: usize,
) -> Result<(Trace, Stats, f64, Option<Divergence>)> {
    let t0 = Instant::now();
    let s = &sc.sim;
    let sig = Signals::new(sc, s.t_end);
    let tol = Tolerances { rtol: s.rtol, atol: s.atol, max_step: s.max_step };
    let mut sink = Sampler::new(cl, s, field_every);
    sink.first(&x, &sig.at(0.0));
    let (stats, divergence) = match s.method {
        crate::scenario::Method::Rodas4 => {
            let mut on_step =
                |ta: f64, xa: &[f64], fa: &[f64], tb: f64, xb: &[f64], fb: &[f64], inp: &signals::Inputs| {
                    modal::Output::interpolated(&mut sink, ta, xa, fa, tb, xb, fb, inp);
                };
            integrate::integrate(cl, &sig, &mut x, &tol.into(), s.divergence_bound, &mut on_step, Some(cancel))?
        }
        crate::scenario::Method::Modal => {
            modal::integrate(cl, &sig, &mut x, tol, s.divergence_bound, &mut sink, cancel)?
        }
    };
    let wall_ms = t0.elapsed().as_secs_f64() * 1e3;
    Ok((sink.tr, stats, wall_ms, divergence))
}

/// Collects the samples of a run on its output grids (signals every `output_dt`, the field
/// at `field_fps`, each frame at the signal sample nearest to its time): by cubic Hermite
/// interpolation inside Rodas4 steps, exactly at the ends of modal steps (which land on the
/// grids).
struct Sampler<'a> {
    cl: &'a ClosedLoop,
    tr: Trace,
    dt: f64,
    fdt: f64,
    t_end: f64,
    next_out: usize,
    next_field: usize,
    /// keep frame k only if k is a multiple of this (≥ 1)
    field_every: usize,
    buf: Vec<f64>,
    /// field frames taken in the current modal basis, made in one product per batch (of
    /// [`FIELD_BATCH`] frames, or when the basis is dropped): their indices in `tr.field`
    /// and their snapshots, one after the other
    pending: Vec<usize>,
    snaps: Vec<f64>,
    /// the signals need ω₀, ω_L and the controller states; the field the speeds of the nodes
    /// its points lie between
    signal_states: Vec<usize>,
    field_states: Vec<usize>,
    grid: FieldGrid,
}

impl<'a> Sampler<'a> {
    fn new(cl: &'a ClosedLoop, s: &crate::scenario::SimParams, field_every: usize) -> Self {
        let n = cl.shaft.n;
        let grid = FieldGrid::new(n, s.field_points(n));
        Sampler {
            cl,
            // room for the whole run, within the validated memory limit (an unvalidated
            // scenario, with NaN or huge times, gets less room, not a huge allocation; a field
            // frame costs its nodes and a Vec header and a time)
            tr: Trace::with_capacity(
                room(s.t_end / s.output_dt + 2.0, limits::MAX_TRACE_BYTES / 72.0),
                room(
                    s.t_end * s.field_fps / field_every as f64 + 2.0,
                    limits::MAX_TRACE_BYTES / (8.0 * (grid.points() as f64 + 1.0) + 32.0),
                ),
            ),
            dt: s.output_dt,
            fdt: 1.0 / s.field_fps,
            t_end: s.t_end,
            next_out: 1,
            next_field: 1,
            field_every,
            buf: vec![0.0; cl.dim()],
            pending: Vec::new(),
            snaps: Vec::new(),
            signal_states: [0, cl.idx_load()].into_iter().chain(cl.np()..cl.dim()).collect(),
            field_states: grid.nodes().into_iter().map(Shaft::idx_omega).collect(),
            grid,
        }
    }

    /// The t = 0 samples.
    fn first(&mut self, x: &[f64], inp: &signals::Inputs) {
        let cl = self.cl;
        push(&mut self.tr, 0.0, x[0], x[cl.idx_load()], &cl.outputs(inp, x), inp);
        self.tr.field_t.push(0.0);
        self.tr.field.push(self.grid.sample(|i| x[Shaft::idx_omega(i)]));
    }

    fn t_out(&self) -> f64 {
        self.next_out as f64 * self.dt
    }

    /// The next field frame's time: frame k at k / field_fps, moved to the nearest signal
    /// sample when frames are no denser than samples. Frames and signals then share one grid,
    /// so the modal method's steps, which end on both, stay on the signal grid and keep their
    /// coefficients (frames between samples would cut every step short and need new step
    /// coefficients at almost every step). `field_t` holds the times taken.
    fn t_field(&self) -> f64 {
        let t = self.next_field as f64 * self.fdt;
        if self.fdt >= self.dt {
            (t / self.dt).round() * self.dt
        } else {
            t
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn hermite_into(
        &mut self,
        which_field: bool,
        tq: f64,
        t0: f64,
        x0: &[f64],
        f0: &[f64],
        t1: f64,
        x1: &[f64],
        f1: &[f64],
    ) {
        let idx = if which_field { &self.field_states } else { &self.signal_states };
        for &i in idx {
            self.buf[i] = if tq >= t1 { x1[i] } else { hermite(t0, x0[i], f0[i], t1, x1[i], f1[i], tq) };
        }
        // k is monotone between steps; a cubic may overshoot, so keep it in [k0, k1]
        if let Some(ik) = self.cl.gain_index() {
            self.buf[ik] = self.buf[ik].clamp(x0[ik], x1[ik].max(x0[ik]));
        }
    }
}

impl modal::Output for Sampler<'_> {
    fn signal_dt(&self) -> f64 {
        self.dt
    }

    fn signal_time(&self, ahead: usize) -> f64 {
        let t = (self.next_out + ahead) as f64 * self.dt;
        if t <= self.t_end + 1e-9 {
            t
        } else {
            f64::INFINITY
        }
    }

    fn next_field(&self) -> f64 {
        if self.t_field() <= self.t_end + 1e-9 {
            self.t_field()
        } else {
            f64::INFINITY
        }
    }

    fn dense(&mut self, omega0: f64, omega_l: f64, o: &closed_loop::LoopOutputs, inp: &signals::Inputs) {
        let tq = self.t_out();
        push(&mut self.tr, tq, omega0, omega_l, o, inp);
        self.next_out += 1;
    }

    fn interpolated(
        &mut self,
        ta: f64,
        xa: &[f64],
        fa: &[f64],
        tb: f64,
        xb: &[f64],
        fb: &[f64],
        inp: &signals::Inputs,
    ) {
        let cl = self.cl;
        loop {
            let tq = self.t_out();
            if tq > tb + 1e-9 * self.dt || tq > self.t_end + 1e-9 {
                break;
            }
            self.hermite_into(false, tq, ta, xa, fa, tb, xb, fb);
            let o = cl.outputs(inp, &self.buf);
            push(&mut self.tr, tq, self.buf[0], self.buf[cl.idx_load()], &o, inp);
            self.next_out += 1;
        }
        loop {
            let tq = self.t_field();
            if tq > tb + 1e-9 * self.fdt || tq > self.t_end + 1e-9 {
                break;
            }
            if self.next_field.is_multiple_of(self.field_every) {
                self.hermite_into(true, tq, ta, xa, fa, tb, xb, fb);
                self.tr.field_t.push(tq);
                self.tr.field.push(self.grid.sample(|i| self.buf[Shaft::idx_omega(i)]));
            }
            self.next_field += 1;
        }
    }

    fn exact(&mut self, t: f64, m: &modal::Modal, inp: &signals::Inputs) {
        let tq = self.t_out();
        if (tq - t).abs() <= 1e-9 * self.dt && tq <= self.t_end + 1e-9 {
            let (w0, wl) = m.speeds();
            push(&mut self.tr, tq, w0, wl, &m.outputs(inp), inp);
            self.next_out += 1;
        }
        let tq = self.t_field();
        if (tq - t).abs() <= 1e-9 * self.fdt && tq <= self.t_end + 1e-9 {
            if self.next_field.is_multiple_of(self.field_every) {
                self.pending.push(self.tr.field.len());
                m.snapshot_into(&mut self.snaps);
                self.tr.field_t.push(tq);
                self.tr.field.push(Vec::new());
            }
            self.next_field += 1;
            if self.pending.len() >= FIELD_BATCH {
                modal::Output::flush(self, m);
            }
        }
    }

    fn flush(&mut self, m: &modal::Modal) {
        if self.pending.is_empty() {
            return;
        }
        let f = m.fields(&self.snaps, &self.grid);
        for (c, &i) in self.pending.iter().enumerate() {
            self.tr.field[i] = f.column(c).as_slice().to_vec();
        }
        self.pending.clear();
        self.snaps.clear();
    }
}

/// Field frames per matrix product (a batch's snapshots and frames stay in the cache).
const FIELD_BATCH: usize = 64;

/// The points of a field frame ([`crate::scenario::SimParams::field_nodes`]): N points evenly
/// spaced from z = 0 to z = L on a grid of n intervals, point k at k·n/(N − 1) grid intervals,
/// its speed linear between the two nodes around it (the node's own speed when it falls on
/// one: every point when N − 1 divides n, and N = n + 1 is every node).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldGrid {
    /// the node at or below each point, and the weight of the node above it (0 on a node)
    lo: Vec<usize>,
    w: Vec<f64>,
    n: usize,
}

impl FieldGrid {
    /// N = `points` (clamped to 2 … n + 1) points on a grid of `n` ≥ 1 intervals.
    pub fn new(n: usize, points: usize) -> Self {
        let n = n.max(1);
        let den = points.clamp(2, n + 1) - 1;
        let (lo, w) = (0..=den)
            .map(|k| {
                // integer arithmetic: a point on a node gets weight 0 exactly
                let (q, r) = ((k * n) / den, (k * n) % den);
                (q, r as f64 / den as f64)
            })
            .unzip();
        FieldGrid { lo, w, n }
    }

    /// Points per frame.
    pub fn points(&self) -> usize {
        self.lo.len()
    }

    /// Every node, in order (a frame is then the node speeds themselves).
    pub fn is_all_nodes(&self) -> bool {
        self.lo.len() == self.n + 1
    }

    /// The grid nodes the points need, ascending.
    pub fn nodes(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.weights().flatten().filter(|&(_, w)| w != 0.0).map(|(i, _)| i).collect();
        v.dedup();
        v
    }

    /// A frame from the node speeds `node(i)` (a point on a node is that node's speed exactly).
    pub fn sample(&self, node: impl Fn(usize) -> f64) -> Vec<f64> {
        self.weights().map(|[(i, a), (j, b)]| if b == 0.0 { node(i) } else { a * node(i) + b * node(j) }).collect()
    }

    /// The (node, weight) pairs of each point (one or two), for a linear map from node values.
    pub(crate) fn weights(&self) -> impl Iterator<Item = [(usize, f64); 2]> + '_ {
        self.lo
            .iter()
            .zip(&self.w)
            .map(|(&i, &w)| if w > 0.0 { [(i, 1.0 - w), (i + 1, w)] } else { [(i, 1.0), (i, 0.0)] })
    }
}

fn push(tr: &mut Trace, t: f64, omega0: f64, omega_l: f64, o: &closed_loop::LoopOutputs, inp: &signals::Inputs) {
    tr.t.push(t);
    tr.r.push(inp.r);
    tr.yr.push(o.yr);
    tr.omega0.push(omega0);
    tr.omega_l.push(omega_l);
    tr.ytilde.push(o.ytilde);
    tr.e.push(o.e);
    tr.u.push(o.u);
    tr.k.push(o.k);
}

fn measures(sc: &Scenario, cl: &ClosedLoop, trace: &Trace) -> Measures {
    let t_step = sc.measure_from();
    let r_final = sc.reference.steps.last().map_or(0.0, |p| p[1]);
    // the step measures end where the first disturbance after the step begins
    let t_stop = sc.disturbances.iter().map(|d| d.start).filter(|&t| t > t_step).fold(f64::INFINITY, f64::min);
    let m = trace.t.iter().position(|&t| t >= t_stop).unwrap_or(trace.t.len());
    let omega0 = metrics::step_metrics(&trace.t[..m], &trace.omega0[..m], t_step, r_final);
    let omega_l = metrics::step_metrics(&trace.t[..m], &trace.omega_l[..m], t_step, r_final);
    let t_adapted = match cl.controller {
        Controller::Pfc { lambda, .. } => metrics::adapted_time(&trace.t, &trace.e, lambda),
        _ => None,
    };
    let k_final = trace.k.last().copied().unwrap_or(0.0);
    Measures { omega0, omega_l, t_adapted, k_final }
}

fn evaluate(
    sc: &Scenario,
    cl: &ClosedLoop,
    name: &str,
    trace: Trace,
    stats: Stats,
    wall_ms: f64,
    divergence: Option<Divergence>,
) -> CaseResult {
    let Measures { omega0, omega_l, t_adapted, k_final } = measures(sc, cl, &trace);
    let stability = verdict::assess(sc, cl, &trace, divergence.as_ref());
    let oscillations = stability
        .ripples
        .iter()
        .filter(|r| !r.decaying() && !stability.verdict.is_stable())
        .map(|r| Oscillation { signal: r.signal.clone(), amplitude: r.amplitude, from: r.window[0] })
        .collect();
    CaseResult {
        name: name.into(),
        trace,
        stats,
        wall_ms,
        divergence,
        oscillations,
        omega0,
        omega_l,
        t_adapted,
        k_final,
        stability,
    }
}

/// All cases of a scenario: the nominal plant if it lists no `[[case]]`, else each case's
/// plant, always with the controller designed for the nominal scenario.
///
/// # Example
///
/// Ten seconds of scenario 1: λ-tracking (27) only ever raises the gain, and the verdict
/// comes with its evidence.
///
/// ```
/// use pfclab::scenario::bundled;
/// use std::path::Path;
///
/// let (mut sc, _) = bundled::resolve(Path::new("scenario1-tracking"))?;
/// sc.sim.t_end = 10.0;
/// let cases = pfclab::sim::run_scenario(&sc)?;
/// let c = &cases[0];
/// assert!(c.k_final >= sc.controller.k0);
/// println!("{}: {} ({})", c.name, c.stability.verdict, c.stability.text);
/// # Ok::<(), pfclab::Error>(())
/// ```
pub fn run_scenario(sc: &Scenario) -> Result<Vec<CaseResult>> {
    run_scenario_cancellable(sc, &|| false)
}

/// [`run_scenario`] that stops with [`Error::Cancelled`] as soon as `cancel()` says so (it
/// is asked every few integration steps of every case).
pub fn run_scenario_cancellable(sc: &Scenario, cancel: &(dyn Fn() -> bool + Sync)) -> Result<Vec<CaseResult>> {
    sc.validate()?;
    run_cases(sc, controller_for(sc)?, cancel)
}

/// The cases of a (validated) scenario as [`run_scenario`] runs them, with the controller
/// `ctrl` designed beforehand (e.g. by [`controller_from_core`]); the cases run in parallel
/// (rayon; the results in the cases' order) and every run stops with [`Error::Cancelled`]
/// as soon as `cancel()` says so.
pub(crate) fn run_cases(
    sc: &Scenario,
    ctrl: Controller,
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<CaseResult>> {
    for_cases(sc, ctrl, &|c, ctrl, name| simulate_cancellable(c, ctrl, name, cancel))
}

/// [`run_cases`] without the verdicts, keeping every `field_every`-th field frame
/// ([`integrate_case_frames`]): the integrated cases, each to be finished by [`Run::evaluate`].
#[cfg_attr(not(feature = "gui"), allow(dead_code))]
pub(crate) fn integrate_cases_frames(
    sc: &Scenario,
    ctrl: Controller,
    cancel: &(dyn Fn() -> bool + Sync),
    field_every: usize,
) -> Result<Vec<Run>> {
    for_cases(sc, ctrl, &|c, ctrl, name| integrate_case_frames(c, ctrl, name, cancel, field_every))
}

/// `f(case scenario, controller, name)` for every case of `sc` (the nominal plant if it lists
/// no `[[case]]`), in parallel, the results in the cases' order.
fn for_cases<T: Send>(
    sc: &Scenario,
    ctrl: Controller,
    f: &(dyn Fn(&Scenario, Controller, &str) -> Result<T> + Sync),
) -> Result<Vec<T>> {
    use rayon::prelude::*;
    if sc.cases.is_empty() {
        return Ok(vec![f(sc, ctrl, &sc.name)?]);
    }
    sc.cases
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            let name = if c.name.is_empty() { format!("case {}", i + 1) } else { c.name.clone() };
            f(&sc.with_case(c), ctrl.clone(), &name)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{Signal, Trace};

    #[test]
    fn each_signal_reads_its_own_column_of_a_trace() {
        let mut tr = Trace::default();
        for (i, v) in
            [&mut tr.r, &mut tr.yr, &mut tr.omega0, &mut tr.omega_l, &mut tr.ytilde, &mut tr.e, &mut tr.u, &mut tr.k]
                .into_iter()
                .enumerate()
        {
            v.push(i as f64);
        }
        for (i, s) in Signal::TRACE.into_iter().enumerate() {
            assert_eq!(tr.signal(s), &[i as f64]);
        }
    }
}
