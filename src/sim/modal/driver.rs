//! The run: modal steps where the gain holds, Rodas4 where it adapts or no basis serves, the
//! step sizes of the modal method (halvings of the largest step, landing on the signal and
//! field grids) and the decompositions (at the handover, after an adaptation, at a settled
//! gain).

use super::collocation::step_factor;
use super::settle::SettleWatch;
use super::{basis_tolerance, Modal, Output, Refusal, DRIFT_LIMIT, MAX_SPAN};
use crate::error::{Error, Result};
use crate::sim::closed_loop::{ClosedLoop, Controller};
use crate::sim::integrate::{node_signal, LoopSegment};
use crate::sim::rodas4::{Attempt, Rodas4, MAX_STEPS};
use crate::sim::run_types::{Divergence, Stats, Tolerances};
use crate::sim::signals::{Inputs, Signals};

/// The first hold \[s\]: a Rodas4 phase lasts at least this long, and hands back to the modal
/// method at its first accepted step after that at which |e| ≤ λ (the gain is not adapting
/// at that instant). A shorter hold goes back to the cheap modal steps sooner, at the risk of
/// a decomposition that the next adaptation makes useless; measured by
/// `pfclab bench --sim scenarios/scenario1-tracking.toml --n 50,100,200`.
const HOLD_START: f64 = 0.25;
/// The hold at most \[s\] (it doubles when a modal phase ends soon after it began).
const HOLD_MAX: f64 = 5.0;
/// A modal phase shorter than this many holds doubles the hold.
const SHORT_PHASE_HOLDS: f64 = 4.0;
/// A decomposition at least this old \[s\] is redone when the gain adapts; a younger one hands
/// the adaptation to Rodas4.
const REDECOMPOSE_AGE: f64 = 1.0;
/// The first wait \[s\] after a refused decomposition before the next try (doubled after each
/// refusal).
const RETRY_START: f64 = 1.0;
/// Accepted steps between two questions to the cancel request.
const CANCEL_EVERY: usize = 64;
/// The factor a modal step grows by at most after an acceptance (to the next halving up).
const GROW_MAX: f64 = 2.0;
/// The first modal step after Rodas4 is at least this \[s\] (before the rounding to a halving).
const HANDOVER_STEP_MIN: f64 = 1e-6;
/// The smallest modal step, relative to 1 + t: below, the run stops with an underflow.
const MIN_STEP: f64 = 1e-12;

/// Integrates the loop from `x` at t = 0 to the last breakpoint with the modal method, and
/// Rodas4 where the gain adapts or the loop has no usable modal basis. Returns the counters
/// (Rodas4's and the modal steps) and, if the state left `bound`, where it did.
pub fn integrate(
    cl: &ClosedLoop,
    sig: &Signals,
    x: &mut [f64],
    tol: Tolerances,
    bound: f64,
    out: &mut dyn Output,
    cancel: &dyn Fn() -> bool,
) -> Result<(Stats, Option<Divergence>)> {
    let setup = RunSetup { cl, sig, tol, basis_tol: basis_tolerance(tol.rtol), bound, cancel };
    Driver::new(setup, x, out).run()
}

/// The largest modal step: dt·2^p ≤ max_step (spanning 2^p signal samples, at most
/// [`MAX_SPAN`]), or max_step below one signal interval.
fn largest_modal_step(dt: f64, max_step: f64) -> f64 {
    if max_step >= dt {
        let mut hm = dt;
        while 2.0 * hm <= max_step * (1.0 + 1e-9) && hm < MAX_SPAN as f64 * dt {
            hm *= 2.0;
        }
        hm
    } else {
        max_step
    }
}

/// The largest step h_max / 2^j not above h (the modal steps are halvings of the largest, so
/// that few step lengths, and few coefficient sets, serve a run).
fn round_down_to_halving(h: f64, h_max: f64) -> f64 {
    let mut s = h_max;
    while s > h && s > 1e-14 {
        s *= 0.5;
    }
    s
}

/// The next modal step: its length, its end, and the signal intervals it spans.
#[derive(Debug, Clone, Copy)]
struct StepSpan {
    /// the step's length \[s\]
    length: f64,
    /// the time it ends at (on a grid point exactly when it lands on one) \[s\]
    end: f64,
    /// the signal intervals it spans (a power of two; 1 for a step inside one)
    intervals: usize,
}

/// What a run is given: the loop, its inputs, the limits and the cancel request.
#[derive(Clone, Copy)]
struct RunSetup<'a> {
    cl: &'a ClosedLoop,
    sig: &'a Signals,
    tol: Tolerances,
    /// what a decomposition's basis must reproduce a state to ([`basis_tolerance`])
    basis_tol: f64,
    /// the divergence bound of the node speeds \[rad/s\]
    bound: f64,
    cancel: &'a dyn Fn() -> bool,
}

/// The state of a run between its steps.
struct Driver<'a> {
    setup: RunSetup<'a>,
    /// the simulation's state x: Rodas4's, and the modal method's at its handovers and at the end
    x: &'a mut [f64],
    out: &'a mut dyn Output,
    /// the loop on the current segment, as Rodas4's problem
    seg: LoopSegment<'a>,
    /// Rodas4, which samples by Hermite interpolation: steps of one signal interval at most
    rodas: Rodas4,
    /// the decomposition in use, if any
    modal: Option<Modal>,
    /// the run is in the modal method (else in Rodas4)
    in_modal: bool,
    /// no modal method before this time: a decomposition failed at a state (a nearly
    /// defective eigenvalue at that gain and friction slope), so Rodas4 goes on and the next
    /// try comes after `retry_after` (doubled after each failure); infinite if the loop has
    /// no modal basis at all
    modal_from: f64,
    /// the wait before the next try after a refused decomposition \[s\]
    retry_after: f64,
    /// the shortest Rodas4 phase \[s\]: back to the modal method at an accepted step at least
    /// this long after `rodas_since` at which |e| ≤ λ
    hold: f64,
    /// when the Rodas4 phase began
    rodas_since: f64,
    /// when the modal phase began
    modal_since: f64,
    t: f64,
    /// the signal interval
    dt: f64,
    /// the largest modal step ([`largest_modal_step`])
    h_max: f64,
    /// the next modal step's length, a halving of `h_max`
    h: f64,
    /// the modal steps accepted and rejected, and the decompositions made (refused ones too)
    modal_steps: usize,
    modal_rejected: usize,
    decompositions: usize,
    /// the node speeds, for the divergence check
    field: Vec<f64>,
    /// a decomposition is due before the next modal step
    need_decomposition: bool,
    /// the time of the basis in use
    last_decomposition: f64,
    /// the gain's history for a decomposition at a settled gain
    settle: SettleWatch,
    /// the end of the run (the last breakpoint) \[s\]
    t_final: f64,
}

impl<'a> Driver<'a> {
    fn new(setup: RunSetup<'a>, x: &'a mut [f64], out: &'a mut dyn Output) -> Self {
        let RunSetup { cl, sig, tol, bound, .. } = setup;
        let dt = out.signal_dt();
        let seg = LoopSegment::new(cl, bound);
        let rodas = Rodas4::new(&seg, Tolerances { max_step: tol.max_step.min(dt), ..tol }.into());
        let h_max = largest_modal_step(dt, tol.max_step);
        Driver {
            setup,
            x,
            out,
            seg,
            rodas,
            modal: None,
            // an adaptive loop (λ-tracking) starts in Rodas4: a step of r at t = 0 makes
            // |e| > λ almost at once (scenario 1: at t = 0.053 s), and a decomposition at t = 0
            // would serve only until then (an O(n²) decomposition for 0.05 s of modal steps);
            // it hands over to the modal method once the gain has held for `hold`, as after
            // any adaptation
            in_modal: !matches!(cl.controller, Controller::Pfc { .. }),
            modal_from: f64::NEG_INFINITY,
            retry_after: RETRY_START,
            hold: HOLD_START,
            rodas_since: 0.0,
            modal_since: 0.0,
            t: 0.0,
            dt,
            h_max,
            h: h_max,
            modal_steps: 0,
            modal_rejected: 0,
            decompositions: 0,
            field: vec![0.0; cl.shaft.n + 1],
            need_decomposition: true,
            last_decomposition: f64::NEG_INFINITY,
            settle: SettleWatch::new(),
            t_final: sig.breakpoints().last().copied().unwrap_or(0.0),
        }
    }

    /// The run over every segment of constant inputs.
    fn run(mut self) -> Result<(Stats, Option<Divergence>)> {
        let sig = self.setup.sig;
        let mut prev_r = sig.at(0.0).r;
        for &t_seg_end in sig.breakpoints() {
            let inp = sig.at(self.t);
            match (self.in_modal, self.modal.as_mut()) {
                (true, Some(m)) => m.begin_segment(prev_r, &inp),
                _ => self.rodas.begin_segment(self.seg.at(&inp), self.x),
            }
            prev_r = inp.r;
            while self.t < t_seg_end {
                let stop = if self.in_modal {
                    self.modal_attempt(&inp, t_seg_end)?
                } else {
                    self.rodas_attempt(&inp, t_seg_end)?
                };
                if let Some(d) = stop {
                    return Ok((self.stats(), Some(d)));
                }
            }
        }
        if let (true, Some(m)) = (self.in_modal, self.modal.as_ref()) {
            m.write_state(self.setup.cl, &sig.at(self.t), self.x);
        }
        if let Some(m) = self.modal.as_ref() {
            self.out.flush(m);
        }
        tracing::debug!(
            modal_steps = self.modal_steps,
            rejected = self.modal_rejected,
            rodas_steps = self.rodas.stats.steps,
            decompositions = self.decompositions,
            coefficient_sets_last_basis = self.modal.as_ref().map_or(0, |m| m.coefficient_builds()),
            "run done"
        );
        Ok((self.stats(), None))
    }

    /// The counters: Rodas4's with the modal steps added.
    fn stats(&self) -> Stats {
        let mut st = self.rodas.stats;
        st.steps += self.modal_steps;
        st.rejected += self.modal_rejected;
        st.modal_steps = self.modal_steps;
        st.decompositions = self.decompositions;
        st
    }

    /// The cancel request (every [`CANCEL_EVERY`] steps of the kind that counts `steps`) and
    /// the step limit.
    fn check_limits(&self, steps: usize) -> Result<()> {
        if steps.is_multiple_of(CANCEL_EVERY) && (self.setup.cancel)() {
            return Err(Error::Cancelled);
        }
        if self.modal_steps + self.rodas.stats.steps > MAX_STEPS {
            return Err(Error::Simulation { t: self.t, reason: "more than 2e7 steps; tolerances too tight?".into() });
        }
        Ok(())
    }

    /// Rodas4 from here on (the state is in x).
    fn switch_to_rodas(&mut self, inp: &Inputs) {
        self.in_modal = false;
        self.rodas_since = self.t;
        self.rodas.begin_segment(self.seg.at(inp), self.x);
    }

    /// A modal step attempt (after a decomposition, if one is due); `Some` if the run diverged.
    fn modal_attempt(&mut self, inp: &Inputs, t_seg_end: f64) -> Result<Option<Divergence>> {
        if self.need_decomposition || self.modal.is_none() {
            self.decompose(inp);
        }
        let span = self.step_span(t_seg_end);
        let Some(m) = self.modal.as_mut() else {
            self.switch_to_rodas(inp);
            return Ok(None);
        };
        match m.step(self.setup.cl, inp, span.length, self.setup.tol.rtol, self.setup.tol.atol, span.intervals) {
            Ok(err) => self.after_modal_step(inp, err, span),
            Err(Refusal::Shorter(hn)) => {
                self.modal_rejected += 1;
                self.h = round_down_to_halving(hn, self.h_max);
                if self.h < MIN_STEP * (1.0 + self.t) {
                    let reason = format!("modal step size underflow (h = {:.3e} s) at the friction term", self.h);
                    return Err(Error::Simulation { t: self.t, reason });
                }
                Ok(None)
            }
            Err(Refusal::Adapting) => {
                self.on_adapting(inp);
                Ok(None)
            }
        }
    }

    /// A decomposition for the current gain. If it is refused, the basis in use goes on when
    /// the new one was meant for a settled gain, else Rodas4 until the next attempt.
    fn decompose(&mut self, inp: &Inputs) {
        self.need_decomposition = false;
        let t = self.t;
        let decomposed_before = std::mem::replace(&mut self.last_decomposition, t);
        let clock = std::time::Instant::now();
        let made = Modal::new(self.setup.cl, inp, self.x, self.setup.basis_tol);
        self.decompositions += 1;
        tracing::debug!(t = %format_args!("{t:.4}"), ms = %format_args!("{:.2}", clock.elapsed().as_secs_f64() * 1e3), "decomposition");
        let for_settled = std::mem::take(&mut self.settle.due);
        match made {
            Err(e) if for_settled && self.modal.is_some() => {
                // the basis in use still serves (κ within DRIFT_LIMIT of its own): keep it, and
                // try no other for this gain (its age stays that of the basis in use)
                self.settle.refused = true;
                self.last_decomposition = decomposed_before;
                tracing::debug!(
                    t,
                    reason = %e.reason,
                    "no decomposition for the settled gain; the one in use goes on"
                );
            }
            made => {
                if let Some(old) = self.modal.as_ref() {
                    self.out.flush(old);
                }
                self.modal = match made {
                    Ok(m) => {
                        self.retry_after = RETRY_START;
                        Some(m)
                    }
                    Err(e) => {
                        self.modal_from = if e.permanent { f64::INFINITY } else { t + self.retry_after };
                        let rodas_until = self.modal_from;
                        tracing::debug!(t, reason = %e.reason, rodas_until, "no decomposition");
                        self.retry_after *= 2.0;
                        None
                    }
                };
            }
        }
    }

    /// The next modal step's length: h, or up to the next signal sample or field frame or the
    /// segment's end if h reaches it; from a step on the signal grid (the sample at t is
    /// taken), 2^p signal intervals if h allows, up to the next frame or breakpoint.
    fn step_span(&self, t_seg_end: f64) -> StepSpan {
        let (t, h, dt, out) = (self.t, self.h, self.dt, &*self.out);
        let ts = out.signal_time(0);
        let tf = out.next_field().min(t_seg_end);
        let mut target = ts.min(tf);
        let rest = target - t;
        let (mut length, mut to_target) = if h >= rest * (1.0 - 1e-9) { (rest, true) } else { (h, false) };
        let mut intervals = 1;
        if h >= 2.0 * dt * (1.0 - 1e-9) && (ts - t - dt).abs() <= 1e-6 * dt {
            while (2 * intervals) as f64 * dt <= h * (1.0 + 1e-9)
                && out.signal_time(2 * intervals - 1) <= tf + 1e-9 * dt
            {
                intervals *= 2;
            }
            if intervals > 1 {
                target = out.signal_time(intervals - 1);
                (length, to_target) = (target - t, true);
            }
        }
        StepSpan { length, end: if to_target { target } else { t + length }, intervals }
    }

    /// After an accepted modal step: the next step size, the divergence check, the samples,
    /// the settled-gain check and the limits.
    fn after_modal_step(&mut self, inp: &Inputs, err: f64, span: StepSpan) -> Result<Option<Divergence>> {
        self.modal_steps += 1;
        // the next step: grow by doubling at most, never beyond the cap
        let grow = if err == 0.0 { GROW_MAX } else { step_factor(err).min(GROW_MAX) };
        if span.length >= self.h * (1.0 - 1e-9) || grow < 1.0 {
            self.h = round_down_to_halving(span.length * grow, self.h_max);
        }
        let Some(m) = self.modal.as_mut() else { return Ok(None) };
        // the bound is checked before the step's samples are taken: a step that leaves it (or
        // ends in NaN) adds no row to the trace
        if let Some((i, v)) = m.node_beyond(self.setup.bound, &mut self.field) {
            m.write_state(self.setup.cl, inp, self.x);
            self.out.flush(m);
            return Ok(Some(Divergence { signal: node_signal(i, self.setup.cl.shaft.n), t: span.end, value: v }));
        }
        for (w0, wl, o) in m.dense_outputs(inp) {
            self.out.dense(w0, wl, &o, inp);
        }
        self.t = span.end;
        self.out.exact(self.t, m, inp);
        let (t, k) = (self.t, m.gain());
        if self.settle.after_step(k, t, m.drift(k), t - self.last_decomposition, self.t_final - t, m.dim) {
            tracing::debug!(
                t = %format_args!("{t:.4}"),
                held_since = %format_args!("{:.4}", self.settle.moved_at),
                drift = %format_args!("{:.3}", m.drift(k)),
                "the gain has held: a decomposition for it"
            );
            m.write_state(self.setup.cl, inp, self.x);
            self.need_decomposition = true;
            self.settle.due = true;
        }
        self.check_limits(self.modal_steps)?;
        Ok(None)
    }

    /// The gain has moved far from the decomposition's: a new one if the last is old enough,
    /// else Rodas4 through the adaptation.
    fn on_adapting(&mut self, inp: &Inputs) {
        if let Some(m) = self.modal.as_ref() {
            m.write_state(self.setup.cl, inp, self.x);
        }
        tracing::debug!(t = self.t, decomposed_at = self.last_decomposition, "the gain adapts");
        if self.t - self.last_decomposition >= REDECOMPOSE_AGE {
            self.need_decomposition = true;
            return;
        }
        if self.t - self.modal_since < SHORT_PHASE_HOLDS * self.hold {
            self.hold = (self.hold * 2.0).min(HOLD_MAX);
        } else {
            self.hold = HOLD_START;
        }
        self.rodas.h = self.rodas.h.min(self.h);
        self.switch_to_rodas(inp);
    }

    /// A Rodas4 step attempt, and the handover to the modal method once the gain has held;
    /// `Some` if the run diverged.
    fn rodas_attempt(&mut self, inp: &Inputs, t_seg_end: f64) -> Result<Option<Divergence>> {
        let out = &mut *self.out;
        let mut on_step = |ta: f64, xa: &[f64], fa: &[f64], tb: f64, xb: &[f64], fb: &[f64]| {
            out.interpolated(ta, xa, fa, tb, xb, fb, inp);
        };
        match self.rodas.attempt(self.seg.at(inp), &mut self.t, t_seg_end, self.x, &mut on_step)? {
            Attempt::Rejected => Ok(None),
            Attempt::Diverged(d) => {
                if let Some(m) = self.modal.as_ref() {
                    self.out.flush(m);
                }
                Ok(Some(d))
            }
            Attempt::Accepted => {
                self.check_limits(self.rodas.stats.steps)?;
                if self.t >= self.modal_from && self.t - self.rodas_since >= self.hold && self.t < t_seg_end {
                    self.try_handover(inp);
                }
                Ok(None)
            }
        }
    }

    /// Back to the modal method if the gain has stopped (|e| ≤ λ): with the basis in use while
    /// κ(k) is within [`DRIFT_LIMIT`] of its own, else with a new one.
    fn try_handover(&mut self, inp: &Inputs) {
        let o = self.setup.cl.outputs(inp, self.x);
        let adapting = match &self.setup.cl.controller {
            Controller::Pfc { lambda, .. } => o.e.abs() > *lambda * (1.0 - 1e-9),
            _ => false,
        };
        if adapting {
            return;
        }
        self.in_modal = true;
        self.modal_since = self.t;
        self.h = round_down_to_halving(self.rodas.h.max(HANDOVER_STEP_MIN), self.h_max);
        let k = self.setup.cl.gain_index().map_or(0.0, |i| self.x[i]);
        match self.modal.as_mut() {
            Some(m) if m.drift(k) <= DRIFT_LIMIT => m.set_state(self.setup.cl, inp, self.x),
            _ => self.need_decomposition = true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Method;
    use crate::sim::Sampler;

    /// A decomposition the basis check refuses hands the run to Rodas4, and the modal method is
    /// attempted again 1, 2, 4 … s later, not given up: with every basis refused (a basis
    /// tolerance of 0, which no basis meets) scenario 1 at n = 50 over 20 s attempts it at the handover
    /// (t = 0.30 s) and then at ≈ 1.3, 3.3, 7.3 and 15.3 s, and agrees with the Rodas4 run
    /// (whose steps are not cut to the signal grid, so not bit for bit).
    #[test]
    fn a_refused_basis_gets_another_attempt_later() {
        let (mut sc, ctrl, cl) = super::super::tests::scenario1_loop(50);
        sc.sim.t_end = 20.0;
        let s = &sc.sim;
        let sig = Signals::new(&sc, s.t_end);
        let tol = Tolerances { rtol: s.rtol, atol: s.atol, max_step: s.max_step };
        let mut x = cl.initial_state(s.initial_speed);
        let mut sink = Sampler::new(&cl, s, 1);
        sink.first(&x, &sig.at(0.0));
        let setup = RunSetup { cl: &cl, sig: &sig, tol, basis_tol: 0.0, bound: s.divergence_bound, cancel: &|| false };
        let (stats, divergence) = Driver::new(setup, &mut x, &mut sink).run().unwrap();
        assert!(divergence.is_none());
        assert_eq!((stats.modal_steps, stats.decompositions), (0, 5), "{stats:?}");
        let refused = sink.tr;
        let mut r4 = sc.clone();
        r4.sim.method = Method::Rodas4;
        let rodas = crate::sim::simulate(&r4, ctrl.clone(), "rodas4").unwrap();
        assert_eq!(refused.t.len(), rodas.trace.t.len());
        let d = |a: &[f64], b: &[f64]| a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let (d0, dl) = (d(&refused.omega0, &rodas.trace.omega0), d(&refused.omega_l, &rodas.trace.omega_l));
        assert!(d0 < 1e-4 && dl < 1e-4, "against Rodas4 alone: φ̇₀ {d0:e}, φ̇_L {dl:e}");
        // and with the check as it is, the same run is modal after the handover
        let modal = crate::sim::simulate(&sc, ctrl, "modal").unwrap();
        assert!(modal.stats.modal_steps > 0 && modal.stats.decompositions >= 1, "{:?}", modal.stats);
    }
}
