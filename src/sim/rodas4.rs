//! The Rosenbrock method Rodas4 apart from the problem it integrates: a small problem trait
//! ([`OdeProblem`]: f, the iteration matrix I − γhJ, its solve, error weights and a few
//! hooks), the method's limits in one value ([`Rodas4Options`]) and the stepper ([`Rodas4`]:
//! one step attempt at a time, or [`Rodas4::run`] to the end of an interval), like diffsol's
//! `OdeSolverProblem` / `OdeSolverOptions` / `step()`.
//!
//! Rodas4 (Hairer & Wanner, Solving Ordinary Differential Equations II, 2nd ed., §IV.7,
//! and their code rodas.f, METH = 1) is a stiffly accurate, L-stable Rosenbrock
//! method of order 4 with 6 stages and an embedded solution of order 3, whose difference
//! serves as the local error estimate (so the step size control uses the exponent 1/4). Each
//! step needs one Jacobian, one factorization of W = I − γhJ (γ = 1/4) and six solves with
//! it; six f evaluations (the stages and the new point, whose f serves as the first stage of
//! the next step) and no Newton iteration. The order holds with the exact Jacobian; the stages are
//!
//! (I − γh J) k_i = γh f(y + Σ_{j<i} a_ij k_j) + γ Σ_{j<i} c_ij k_j,  y₁ = y + Σ_{j<6} a_6j k_j + k_6,
//!
//! in the variables of rodas.f (k_i = h·(their k_i)), k_6 being the error estimate.
//!
//! The closed loop of §5 implements [`OdeProblem`] for one segment of constant inputs in
//! `super::integrate::LoopSegment`; `tests/rodas4.rs` checks the order on problems with
//! known solutions.

use super::run_types::{Divergence, Stats, Tolerances};
use crate::error::{Error, Result};

/// γ of Rodas4.
const GAMMA: f64 = 0.25;
/// a_ij of Rodas4 (Hairer & Wanner, rodas.f METH = 1); row 5 is the stage after k_5.
#[allow(clippy::excessive_precision)] // the published coefficients, digit for digit
const A: [[f64; 5]; 6] = [
    [0.0; 5],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [0.9466785280815826, 0.2557011698983284, 0.0, 0.0, 0.0],
    [3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0],
];
/// c_ij of Rodas4.
#[allow(clippy::excessive_precision)] // the published coefficients, digit for digit
const C: [[f64; 5]; 6] = [
    [0.0; 5],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
    [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0],
    [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160, 0.0],
    [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054],
];

/// An autonomous ODE ẋ = f(x) for a linearly implicit one-step method such as Rodas4: the
/// right-hand side, the iteration matrix W = I − g J(x) (g = γh, J = ∂f/∂x) and solves
/// with it, and the per-component weights of the absolute tolerance. The hooks with
/// defaults let a problem keep an invariant, report a divergence in its own names and name
/// a state in an error message.
///
/// The stepper is generic over the problem (monomorphized, no `dyn` in the inner loop);
/// an implementation should not allocate in [`rhs`](Self::rhs), [`prepare`](Self::prepare)
/// or [`solve`](Self::solve), which run every step.
pub trait OdeProblem {
    /// Number of states.
    fn dim(&self) -> usize;
    /// f(x) into `f`.
    fn rhs(&mut self, x: &[f64], f: &mut [f64]);
    /// Prepares W = I − g J(x) for [`solve`](Self::solve) (J evaluated at `x`, g = γh).
    /// Returns false if W is singular; the step is then rejected and retried shorter.
    fn prepare(&mut self, x: &[f64], g: f64) -> bool;
    /// b ← W⁻¹ b, W from the last [`prepare`](Self::prepare).
    fn solve(&mut self, b: &mut [f64]);
    /// The weights w_i of the absolute tolerance: state i is measured against
    /// w_i·atol + rtol·|x_i|. Default: all 1.
    fn atol_weights(&self, w: &mut [f64]) {
        w.fill(1.0);
    }
    /// After an accepted step from `x` to `xn`, before f(xn): a chance to restore an
    /// invariant of the exact solution that rounding can break. Default: none.
    fn project(&self, _x: &[f64], _xn: &mut [f64]) {}
    /// After an accepted step to (t, x): whether the run should stop, and where. Default:
    /// the first state that is not finite.
    fn diverged(&self, t: f64, x: &[f64]) -> Option<Divergence> {
        x.iter().position(|v| !v.is_finite()).map(|i| Divergence { signal: self.state_name(i), t, value: x[i] })
    }
    /// A name of state i for messages. Default: "state i".
    fn state_name(&self, i: usize) -> String {
        format!("state {i}")
    }
}

/// The limits of [`Rodas4`], in one value. [`From<Tolerances>`] gives the values pfclab
/// uses (the defaults below).
///
/// Step size control (the standard one of Hairer, Nørsett & Wanner, Solving ODEs I, §II.4;
/// the embedded solution has order 3, hence the exponent 1/4): with err the RMS over i of k_6,i / (w_i·atol + rtol·max(|x_i|, |x_new,i|)),
/// a step is accepted if err ≤ 1; the next step is h·min(grow_max, safety·err^(−1/4)) after an
/// acceptance and h·clamp(safety·err^(−1/4), shrink_min, shrink_max) after a rejection,
/// never above `max_step`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rodas4Options {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (times the problem's [`OdeProblem::atol_weights`]).
    pub atol: f64,
    /// The first step size tried \[s\]. Default: min(max_step, 1e-3).
    pub initial_step: f64,
    /// The largest step \[s\].
    pub max_step: f64,
    /// The largest growth factor of the step after an acceptance. Default: 5.
    pub grow_max: f64,
    /// The smallest shrink factor after an error rejection. Default: 0.1.
    pub shrink_min: f64,
    /// The largest shrink factor after an error rejection. Default: 0.5.
    pub shrink_max: f64,
    /// The safety factor on the optimal step size. Default: 0.9.
    pub safety: f64,
    /// The shrink factor after a singular iteration matrix. Default: 0.25.
    pub singular_shrink: f64,
    /// A step that reaches the end of the interval within this relative margin of the
    /// remaining time is stretched (or shortened) to land on it exactly. Default: 1e-12.
    pub land: f64,
    /// [`Rodas4::run`] asks its cancel request every this many accepted steps (≥ 1).
    /// Default: 64.
    pub cancel_every: usize,
    /// Accepted steps at most; beyond them a run stops with an error. Default:
    /// `MAX_STEPS` = 2e7.
    pub max_steps: usize,
    /// Step size underflow: a run stops with an error when the step falls below
    /// min_step·(1 + |t|). Default: 1e-12.
    pub min_step: f64,
}

/// Accepted steps of one run at most (the default of [`Rodas4Options::max_steps`]).
pub(crate) const MAX_STEPS: usize = 20_000_000;

impl From<Tolerances> for Rodas4Options {
    fn from(tol: Tolerances) -> Self {
        Self {
            rtol: tol.rtol,
            atol: tol.atol,
            initial_step: tol.max_step.min(1e-3),
            max_step: tol.max_step,
            grow_max: 5.0,
            shrink_min: 0.1,
            shrink_max: 0.5,
            safety: 0.9,
            singular_shrink: 0.25,
            land: 1e-12,
            cancel_every: 64,
            max_steps: MAX_STEPS,
            min_step: 1e-12,
        }
    }
}

/// The outcome of one Rodas4 step attempt.
#[derive(Debug, Clone, PartialEq)]
pub enum Attempt {
    /// Accepted: t and x moved on.
    Accepted,
    /// Rejected: the step size shrank; t and x are unchanged.
    Rejected,
    /// Accepted, but [`OdeProblem::diverged`] says stop.
    Diverged(Divergence),
}

/// The Rodas4 stepper with its workspace (no allocation per step). Its step size carries over
/// from one attempt to the next; an interval of one problem starts with
/// [`Rodas4::begin_segment`] (f at the start), then [`Rodas4::attempt`] until it ends, or
/// [`Rodas4::run`] does both.
pub struct Rodas4 {
    opts: Rodas4Options,
    /// The next step size to try \[s\].
    pub h: f64,
    /// Counters so far.
    pub stats: Stats,
    /// The scaled error norm (err ≤ 1: accepted) of the last attempt; ∞ if its iteration
    /// matrix was singular or the estimate not finite.
    pub err: f64,
    f0: Vec<f64>,
    ft: Vec<f64>,
    f2: Vec<f64>,
    k: Vec<Vec<f64>>,
    xt: Vec<f64>,
    xn: Vec<f64>,
    aw: Vec<f64>,
}

impl Rodas4 {
    /// A stepper for problems shaped like `p` (dimension, tolerance weights) with limits `opts`.
    pub fn new<P: OdeProblem>(p: &P, opts: Rodas4Options) -> Self {
        let n = p.dim();
        let mut aw = vec![1.0; n];
        p.atol_weights(&mut aw);
        for w in &mut aw {
            *w *= opts.atol;
        }
        Self {
            opts,
            h: opts.initial_step,
            stats: Stats::default(),
            err: f64::NAN,
            f0: vec![0.0; n],
            ft: vec![0.0; n],
            f2: vec![0.0; n],
            k: (0..6).map(|_| vec![0.0; n]).collect(),
            xt: vec![0.0; n],
            xn: vec![0.0; n],
            aw,
        }
    }

    /// The limits.
    pub fn options(&self) -> &Rodas4Options {
        &self.opts
    }

    /// Starts an interval of `p` at state `x` (f at x for the first stage).
    pub fn begin_segment<P: OdeProblem>(&mut self, p: &mut P, x: &[f64]) {
        p.rhs(x, &mut self.f0);
        self.stats.rhs_evals += 1;
    }

    /// The bookkeeping after an accepted step at time t: the cancel request (every
    /// `cancel_every` steps) and the step limit.
    pub(crate) fn after_accept(&self, t: f64, cancel: Option<&dyn Fn() -> bool>) -> Result<()> {
        if let Some(cancel) = cancel {
            if self.stats.steps.is_multiple_of(self.opts.cancel_every.max(1)) && cancel() {
                return Err(Error::Cancelled);
            }
        }
        if self.stats.steps > self.opts.max_steps {
            return Err(Error::Simulation {
                t,
                reason: format!("more than {:e} steps; tolerances too tight?", self.opts.max_steps as f64),
            });
        }
        Ok(())
    }

    /// Integrates `p` from (`t`, `x`) to `t_end` (landing on it exactly): [`Self::begin_segment`],
    /// then [`Self::attempt`] and `Self::after_accept` until t = t_end. `on_step` sees every
    /// accepted step as (t0, x0, f0, t1, x1, f1); `cancel`, if given, is asked every
    /// `cancel_every` accepted steps and stops the run with [`Error::Cancelled`]. Returns the
    /// divergence that stopped the run early, if any.
    pub fn run<P, F>(
        &mut self,
        p: &mut P,
        t: &mut f64,
        t_end: f64,
        x: &mut [f64],
        mut on_step: F,
        cancel: Option<&dyn Fn() -> bool>,
    ) -> Result<Option<Divergence>>
    where
        P: OdeProblem,
        F: FnMut(f64, &[f64], &[f64], f64, &[f64], &[f64]),
    {
        self.begin_segment(p, x);
        while *t < t_end {
            match self.attempt(p, t, t_end, x, &mut on_step)? {
                Attempt::Rejected => {}
                Attempt::Diverged(d) => return Ok(Some(d)),
                Attempt::Accepted => self.after_accept(*t, cancel)?,
            }
        }
        Ok(None)
    }

    /// One step attempt from `t` towards `t_end` (never past it). On acceptance `on_step`
    /// sees the step as (t0, x0, f0, t1, x1, f1), and `t`, `x` move on; `on_step` is
    /// borrowed, a caller keeps one over all its attempts.
    pub fn attempt<P, F>(
        &mut self,
        p: &mut P,
        t: &mut f64,
        t_end: f64,
        x: &mut [f64],
        on_step: &mut F,
    ) -> Result<Attempt>
    where
        P: OdeProblem,
        F: FnMut(f64, &[f64], &[f64], f64, &[f64], &[f64]) + ?Sized,
    {
        let n = x.len();
        let o = &self.opts;
        let st = &mut self.stats;
        let k = &mut self.k;
        let (xt, xn) = (&mut self.xt, &mut self.xn);
        let rest = t_end - *t;
        let last = self.h >= rest * (1.0 - o.land);
        let hh = if last { rest } else { self.h.min(o.max_step) };
        st.jacobians += 1;
        if !p.prepare(x, hh * GAMMA) {
            self.h = hh * o.singular_shrink;
            self.err = f64::INFINITY;
            st.rejected += 1;
            if self.h < o.min_step * (1.0 + t.abs()) {
                return Err(underflow(self.h, *t, "the iteration matrix is singular"));
            }
            return Ok(Attempt::Rejected);
        }
        // Rodas4 stages (Hairer & Wanner): (I/(γh) − J) k_i = f(y + Σ a_ij k_j) + Σ c_ij k_j / h,
        // solved as (I − γh J) k_i = γh · rhs
        let g = hh * GAMMA;
        for stage in 0..6 {
            let (done, rest) = k.split_at_mut(stage);
            let kk = &mut rest[0];
            if stage == 0 {
                for (ki, fi) in kk.iter_mut().zip(&self.f0) {
                    *ki = g * fi;
                }
            } else {
                // stage argument y + Σ a_ij k_j
                xt.copy_from_slice(x);
                for (j, kj) in done.iter().enumerate().take(5) {
                    let a = A[stage][j];
                    for (xi, kv) in xt.iter_mut().zip(kj) {
                        *xi += a * kv;
                    }
                }
                p.rhs(xt, &mut self.ft);
                st.rhs_evals += 1;
                // γh (f + Σ c_ij k_j / h)
                for (ki, fi) in kk.iter_mut().zip(&self.ft) {
                    *ki = g * fi;
                }
                for (j, kj) in done.iter().enumerate() {
                    let c = g * C[stage][j] / hh;
                    for (ki, kv) in kk.iter_mut().zip(kj) {
                        *ki += c * kv;
                    }
                }
            }
            p.solve(kk);
        }
        // y_new = y + Σ a_5j k_j + k_5 + k_6 (stiffly accurate); error estimate k_6
        let mut sum = 0.0;
        for ((((xni, &xti), &k6), &xi), &awi) in xn.iter_mut().zip(xt.iter()).zip(&k[5]).zip(x.iter()).zip(&self.aw) {
            *xni = xti + k6;
            let sc = awi + o.rtol * xi.abs().max(xni.abs());
            let ei = k6 / sc;
            sum += ei * ei;
        }
        let err = if sum.is_finite() { (sum / n as f64).sqrt() } else { f64::INFINITY };
        self.err = err;
        if err > 1.0 {
            st.rejected += 1;
            self.h = hh * (o.safety * err.powf(-0.25)).clamp(o.shrink_min, o.shrink_max);
            if self.h < o.min_step * (1.0 + t.abs()) {
                // the state with the largest scaled error (NaN counts as largest)
                let mut worst = 0;
                let mut emax = -1.0;
                for i in 0..n {
                    let sc = self.aw[i] + o.rtol * x[i].abs().max(xn[i].abs());
                    let ei = (k[5][i] / sc).abs();
                    if !(ei <= emax) {
                        emax = if ei.is_nan() { f64::INFINITY } else { ei };
                        worst = i;
                    }
                }
                return Err(underflow(self.h, *t, &format!("the largest scaled error is in {}", p.state_name(worst))));
            }
            return Ok(Attempt::Rejected);
        }
        p.project(x, xn);
        p.rhs(xn, &mut self.f2);
        st.rhs_evals += 1;
        on_step(*t, x, &self.f0, *t + hh, xn, &self.f2);
        *t = if last { t_end } else { *t + hh };
        x.copy_from_slice(xn);
        std::mem::swap(&mut self.f0, &mut self.f2);
        st.steps += 1;
        let grow = if err == 0.0 { o.grow_max } else { (o.safety * err.powf(-0.25)).min(o.grow_max) };
        if !last || grow < 1.0 {
            self.h = (hh * grow).min(o.max_step);
        }
        match p.diverged(*t, x) {
            Some(d) => Ok(Attempt::Diverged(d)),
            None => Ok(Attempt::Accepted),
        }
    }

    /// The time derivative at the current state (valid after `begin_segment` or an accepted step).
    pub fn f0(&self) -> &[f64] {
        &self.f0
    }
}

fn underflow(h: f64, t: f64, which: &str) -> Error {
    Error::Simulation { t, reason: format!("step size underflow (h = {h:.3e} s); {which}") }
}
