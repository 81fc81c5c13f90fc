//! Error-controlled, adaptive, linearly implicit integration of the closed loop: the stiffly
//! accurate, L-stable Rosenbrock method Rodas4 (Hairer & Wanner, Solving ODEs II, §IV.7; 6
//! stages, order 4 with an embedded order-3 estimate). The method itself, apart from the
//! problem, is [`super::rodas4`]; here the closed loop on a segment of constant inputs is its
//! problem (`LoopSegment`), and [`integrate`] runs it over the segments.
//!
//! (A method of order 2 such as ode23s needs about 30 000 steps on scenario 1 at rtol 1e-6,
//! and its φ̇0 still moves by 1e-2 rad/s from rtol 1e-6 to 1e-9, because the lightly damped
//! shaft modes must be resolved.) Why implicit: the shaft's highest mode (≈ 2c/h, 420 rad/s at
//! n = 100, growing with n) and the fast adapted-gain pole make an explicit method
//! stability-bound ([numerical character of the loop](crate::model::choices#numerical-character-of-the-loop)).
//! Why this method: one Jacobian and one O(n) factorization per step (the Jacobian is
//! tridiagonal plus a rank-structured controller border, see [`WSolver`]), no Newton
//! iteration that could fail at the tanh and max(·) corners; six f evaluations per step (f at
//! the new point serves the next step).
//!
//! The integrator steps exactly onto every breakpoint (reference switches, T_p switch,
//! noise samples, disturbance edges) and treats the inputs as constant in between.

use super::closed_loop::{ClosedLoop, Controller, JacParts, WSolver};
use super::rodas4::{OdeProblem, Rodas4, Rodas4Options};
use super::run_types::{Divergence, Stats};
use super::signals::{Inputs, Signals};
use crate::error::Result;
use crate::model::shaft::Shaft;

/// A callback per accepted step: (t0, x0, f0, t1, x1, f1, inputs of the segment).
pub(crate) type StepFn<'a> = dyn FnMut(f64, &[f64], &[f64], f64, &[f64], &[f64], &Inputs) + 'a;

/// Integrates the loop from `x` at t = 0 to the last breakpoint with Rodas4 and the limits
/// `opts` (from [`Tolerances`](super::run_types::Tolerances) by `tol.into()`). Returns the counters and, if the state left
/// `bound` (|ω_i| > bound or not finite), where it did. `cancel`, if given, is asked every
/// [`Rodas4Options::cancel_every`] steps and stops the run with
/// [`Error::Cancelled`](crate::error::Error::Cancelled) when it says so (the app's worker
/// drops a run that a newer request has superseded).
pub fn integrate(
    cl: &ClosedLoop,
    sig: &Signals,
    x: &mut [f64],
    opts: &Rodas4Options,
    bound: f64,
    on_step: &mut StepFn<'_>,
    cancel: Option<&dyn Fn() -> bool>,
) -> Result<(Stats, Option<Divergence>)> {
    let mut seg = LoopSegment::new(cl, bound);
    let mut r = Rodas4::new(&seg, *opts);
    let mut t = 0.0;
    for &t_seg_end in sig.breakpoints() {
        let inp = sig.at(t);
        seg.at(&inp);
        let step =
            |t0: f64, x0: &[f64], f0: &[f64], t1: f64, x1: &[f64], f1: &[f64]| on_step(t0, x0, f0, t1, x1, f1, &inp);
        if let Some(d) = r.run(&mut seg, &mut t, t_seg_end, x, step, cancel)? {
            return Ok((r.stats, Some(d)));
        }
    }
    Ok((r.stats, None))
}

/// The closed loop on a segment of constant inputs, as an [`OdeProblem`] for [`Rodas4`]:
/// f is [`ClosedLoop::rhs`], W = I − γhJ is factored in O(n) by [`WSolver`] from the
/// structured Jacobian [`ClosedLoop::jacobian_into`] (the workspace is kept from segment to
/// segment), the tolerance weights are [`ClosedLoop::atol_weights`]; the adaptive gain is
/// kept non-decreasing as (27) makes it, and a node speed beyond `bound` or a state that is
/// not finite stops the run.
pub(crate) struct LoopSegment<'a> {
    cl: &'a ClosedLoop,
    inp: Inputs,
    bound: f64,
    jp: JacParts,
    w: WSolver,
    gain_index: Option<usize>,
}

impl<'a> LoopSegment<'a> {
    /// The loop `cl` with divergence bound `bound` [rad/s], inputs zero until [`Self::at`].
    pub fn new(cl: &'a ClosedLoop, bound: f64) -> Self {
        Self {
            cl,
            inp: Inputs::default(),
            bound,
            jp: cl.jacobian_workspace(),
            w: WSolver::with_dims(cl.np(), cl.controller.dim()),
            gain_index: cl.gain_index(),
        }
    }

    /// Sets the inputs of the segment; returns the problem, to hand on at once.
    pub fn at(&mut self, inp: &Inputs) -> &mut Self {
        self.inp = *inp;
        self
    }
}

impl OdeProblem for LoopSegment<'_> {
    fn dim(&self) -> usize {
        self.cl.dim()
    }

    fn rhs(&mut self, x: &[f64], f: &mut [f64]) {
        self.cl.rhs(&self.inp, x, f);
    }

    fn prepare(&mut self, x: &[f64], g: f64) -> bool {
        self.cl.jacobian_into(&self.inp, x, &mut self.jp);
        self.w.refactor(&self.jp, g, self.cl.shaft.bu0)
    }

    fn solve(&mut self, b: &mut [f64]) {
        self.w.solve(b);
    }

    fn atol_weights(&self, w: &mut [f64]) {
        w.copy_from_slice(&self.cl.atol_weights());
    }

    /// (27) makes k non-decreasing; the implicit stages couple k to the other states and can
    /// move it down by rounding (1e-16 relative): project back.
    fn project(&self, x: &[f64], xn: &mut [f64]) {
        if let Some(ik) = self.gain_index {
            xn[ik] = xn[ik].max(x[ik]);
        }
    }

    /// A node speed beyond the bound (named by [`node_signal`]), else the first state that is
    /// not finite (a twist or a controller state, named as in the integrator's reports).
    fn diverged(&self, t: f64, x: &[f64]) -> Option<Divergence> {
        let n = self.cl.shaft.n;
        for i in 0..=n {
            let v = x[Shaft::idx_omega(i)];
            if !(v.abs() <= self.bound) {
                return Some(Divergence { signal: node_signal(i, n), t, value: v });
            }
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Some(Divergence { signal: self.state_name(i), t, value: x[i] });
        }
        None
    }

    fn state_name(&self, i: usize) -> String {
        let cl = self.cl;
        let np = cl.np();
        if i < np {
            if i.is_multiple_of(2) {
                format!("ω_{} (shaft node {})", i / 2, i / 2)
            } else {
                format!("θ_{} (twist of interval {})", i / 2, i / 2)
            }
        } else {
            match &cl.controller {
                Controller::Pfc { f, .. } => {
                    let j = i - np;
                    if j < f.order() {
                        format!("x_F[{j}] (PFC state)")
                    } else if j == f.order() {
                        "y_r (precompensator W_p)".into()
                    } else {
                        "k (adaptive gain)".into()
                    }
                }
                _ => "x_I (PI integrator)".into(),
            }
        }
    }
}

/// The name of shaft node i (of n) in a divergence report.
pub(crate) fn node_signal(i: usize, n: usize) -> String {
    if i == 0 {
        "omega_0".to_string()
    } else if i == n {
        "omega_L".to_string()
    } else {
        format!("shaft node {i}")
    }
}

/// Cubic Hermite interpolation between (t0, x0, f0) and (t1, x1, f1), component i.
pub(crate) fn hermite(t0: f64, x0: f64, f0: f64, t1: f64, x1: f64, f1: f64, t: f64) -> f64 {
    let h = t1 - t0;
    let s = (t - t0) / h;
    let h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
    let h10 = s * (1.0 - s) * (1.0 - s);
    let h01 = s * s * (3.0 - 2.0 * s);
    let h11 = s * s * (s - 1.0);
    h00 * x0 + h10 * h * f0 + h01 * x1 + h11 * h * f1
}
