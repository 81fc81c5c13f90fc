//! One modal step: exponential collocation at the Lobatto points [`NODES`]. The stage
//! outputs are affine in the unknowns ψ (friction (4) beyond s_ref), μ (the gain mismatch)
//! and k (27) at the new stage points, so a small Newton iteration solves for them; the
//! error estimate is the leading coefficient of their interpolants, and an accepted step
//! moves the modal coordinates by one pass over the modes.

use super::coefficients::{KnownInputs, StepCoefficients};
use super::kernels::{add_stage_free_response, advance_modes};
use super::phi::lagrange_value;
use super::small_lu::NewtonLu;
use super::{
    Modal, ModalController, Refusal, DRIFT_LIMIT, END_INPUTS, NEWTON_UNKNOWNS, NEW_STAGES, NODES, OUTPUT_ROWS,
    ROW_CONTROLLER, ROW_LOAD, ROW_MOTOR, STAGES, STAGE_ROWS,
};
use crate::model::friction::Friction;
use crate::sim::closed_loop::{ClosedLoop, Controller};
use crate::sim::signals::Inputs;

/// Newton iterations at most; without convergence the step is refused with half its length.
const NEWTON_ITERATIONS: usize = 20;
/// Newton has converged when its last update is this small against the unknowns' scales
/// (torques against the friction's, k against itself) ...
const NEWTON_STEP_TOL: f64 = 1e-13;
/// ... or when it moves the speeds by less than this fraction of the error test's scale (what
/// is left after it is of the order of its square after a full step, of ρ times it after the
/// simplified second one, ρ = ‖I − J₀⁻¹J₁‖ ≪ 1).
const NEWTON_EFFECT_TOL: f64 = 1e-3;
/// The safety factor on the step size the error estimate asks for.
const STEP_SAFETY: f64 = 0.9;
/// The step size factor after a rejection at least.
const SHRINK_MIN: f64 = 0.1;
/// The step size factor after a rejection at most.
const SHRINK_MAX: f64 = 0.5;
/// A first guess is extrapolated from the last step's polynomials only up to this many times
/// its length; beyond, a polynomial extrapolation is worse than a constant.
const EXTRAPOLATE_MAX: f64 = 2.0;

/// The step size factor the error estimate `err` (scaled, ≤ 1 accepted) asks for, before any
/// limit: the error is of order STAGES in h.
pub(super) fn step_factor(err: f64) -> f64 {
    STEP_SAFETY * err.powf(-1.0 / STAGES as f64)
}

/// The adaptive law (27) as the stage equations need it (PFC; inert otherwise).
#[derive(Debug, Clone, Copy)]
struct GainLaw {
    /// the loop is PFC (else the gain and μ are not unknowns)
    pfc: bool,
    /// c x_F = cscale · (controller row)
    cscale: f64,
    /// the sign of the control action
    sign: f64,
    /// F's feedthrough
    d: f64,
    /// the dead zone of (27)
    lambda: f64,
    /// the adaptation rate ξ of (27)
    xi: f64,
}

impl GainLaw {
    fn of(controller: &ModalController, cl: &ClosedLoop) -> Self {
        match controller {
            ModalController::Pfc { cscale, sign, d, lambda, .. } => {
                let xi = match &cl.controller {
                    Controller::Pfc { xi, .. } => *xi,
                    _ => 0.0,
                };
                GainLaw { pfc: true, cscale: *cscale, sign: *sign, d: *d, lambda: *lambda, xi }
            }
            _ => GainLaw { pfc: false, cscale: 0.0, sign: 1.0, d: 0.0, lambda: 0.0, xi: 0.0 },
        }
    }

    /// k̇ = ξ max(|e| − λ, 0)² (27), e = w / den(k), and its partials in w and k.
    #[inline]
    fn rate(&self, w: f64, k: f64) -> (f64, f64, f64) {
        let den = 1.0 + self.sign * k * self.d;
        let e = w / den;
        let m = (e.abs() - self.lambda).max(0.0);
        if m == 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let g = 2.0 * self.xi * m * e.signum();
        (self.xi * m * m, g / den, -g * w * self.sign * self.d / (den * den))
    }
}

/// ψ, μ and k at the Lobatto points of a step (index 0: the step's start, known).
#[derive(Debug, Clone, Copy)]
struct StageValues {
    /// ψ = τ_fr(ω_L) − s_ref ω_L, the friction (4) beyond the slope T holds
    psi: [f64; STAGES],
    /// μ = (κ(k) − κ_ref)·w, the part of u that T does not hold
    mu: [f64; STAGES],
    /// the adaptive gain k (27)
    gain: [f64; STAGES],
}

/// What one Newton iteration evaluates at the current stage values.
struct Evaluation {
    /// residuals: the ψ rows, then the μ rows, then the k rows ([`NEW_STAGES`] each)
    residual: [f64; NEWTON_UNKNOWNS],
    /// k̇ at every stage
    rate: [f64; STAGES],
    /// ∂k̇/∂w and ∂k̇/∂k at every stage
    rate_partials: [(f64, f64); STAGES],
    /// w = y_r − y − c x_F at every stage
    w: [f64; STAGES],
    /// dψ/dω_L at the new stages
    psi_slope: [f64; NEW_STAGES],
    /// κ(k) − κ_ref at the new stages
    mismatch: [f64; NEW_STAGES],
}

/// The output rows at the new stages.
type StageRows = [[f64; OUTPUT_ROWS]; NEW_STAGES];

/// The output rows at the new stages for the stage values `v`: `base` (everything but the
/// unknowns) plus their responses.
#[inline]
fn stage_outputs(base: &StageRows, c: &StepCoefficients, v: &StageValues, mu_current: f64) -> StageRows {
    let mut outs = [[0.0; OUTPUT_ROWS]; NEW_STAGES];
    for k in 0..NEW_STAGES {
        let st = &c.stages[k];
        for r in 0..OUTPUT_ROWS {
            outs[k][r] = base[k][r]
                + (1..STAGES).map(|i| st.psi[r][i] * v.psi[i] + st.mu[r][i] * v.mu[i]).sum::<f64>()
                + st.mu[r][0] * mu_current;
        }
    }
    outs
}

/// The stage equations of one step and their Newton iteration.
struct StageSolve<'a> {
    /// the decomposition and the state at the step's start
    modal: &'a Modal,
    /// the coefficients of the step's length
    coeffs: &'a StepCoefficients,
    friction: &'a Friction,
    /// the adaptive law (27)
    law: GainLaw,
    /// the step's length \[s\]
    h: f64,
    /// the measurement noise sample of the segment
    noise: f64,
    /// the stage outputs without the unknowns
    base: StageRows,
    /// y_r at every stage
    yr: [f64; STAGES],
    /// w at the step's start
    w0: f64,
    /// k̇ at the step's start
    rate0: f64,
    /// the error test's scale of ω_L at the step's start, atol + rtol |ω_L|
    scale_load: f64,
    /// the same of ω₀
    scale_motor: f64,
    /// the scale of a torque update: |τ_st| + |τ_co| + 1 N m
    torque_scale: f64,
    /// b₀: the motor torque's gain on the motor speed
    b_motor: f64,
    rtol: f64,
}

impl StageSolve<'_> {
    /// The residuals of the stage equations at `v`, and what the Jacobian needs.
    fn evaluate(&self, v: &StageValues) -> Evaluation {
        let (m, c, law) = (self.modal, self.coeffs, &self.law);
        let outs = stage_outputs(&self.base, c, v, m.mu_current);
        let mut ev = Evaluation {
            residual: [0.0; NEWTON_UNKNOWNS],
            rate: [self.rate0; STAGES],
            rate_partials: [(0.0, 0.0); STAGES],
            w: [self.w0; STAGES],
            psi_slope: [0.0; NEW_STAGES],
            mismatch: [0.0; NEW_STAGES],
        };
        for k in 0..NEW_STAGES {
            ev.w[k + 1] = self.yr[k + 1] - outs[k][ROW_MOTOR] - self.noise - law.cscale * outs[k][ROW_CONTROLLER];
            if law.pfc {
                let (g, gw, gk) = law.rate(ev.w[k + 1], v.gain[k + 1]);
                ev.rate[k + 1] = g;
                ev.rate_partials[k + 1] = (gw, gk);
            }
        }
        for k in 0..NEW_STAGES {
            let w: f64 = outs[k][ROW_LOAD];
            let (tau, slope) = self.friction.torque_and_slope(w);
            ev.residual[k] = v.psi[k + 1] - (tau - m.s_ref * w);
            ev.psi_slope[k] = slope - m.s_ref;
            if law.pfc {
                // μ_k = (κ(k_k) − κ_ref) w_k, k_k = k_0 + h Σ_j A[k+1][j] k̇_j
                ev.mismatch[k] = m.mismatch(v.gain[k + 1]);
                ev.residual[NEW_STAGES + k] = v.mu[k + 1] - ev.mismatch[k] * ev.w[k + 1];
                let quadsum: f64 = (0..STAGES).map(|j| m.stage_quadrature[k + 1][j] * ev.rate[j]).sum();
                ev.residual[2 * NEW_STAGES + k] = v.gain[k + 1] - m.gain - self.h * quadsum;
            }
        }
        ev
    }

    /// The Newton matrix at `v` into `jm` (the ψ, μ block alone when `k_still`).
    fn jacobian(
        &self,
        ev: &Evaluation,
        v: &StageValues,
        k_still: bool,
        jm: &mut [[f64; NEWTON_UNKNOWNS]; NEWTON_UNKNOWNS],
    ) {
        let (m, c, law) = (self.modal, self.coeffs, &self.law);
        // ∂w/∂ψ_i or ∂w/∂μ_i at a stage from the stage's responses to them (w = y_r − ω₀ − c x_F)
        let dw =
            |rows: &[[f64; STAGES]; OUTPUT_ROWS], i: usize| -rows[ROW_MOTOR][i] - law.cscale * rows[ROW_CONTROLLER][i];
        *jm = [[0.0; NEWTON_UNKNOWNS]; NEWTON_UNKNOWNS];
        for k in 0..NEW_STAGES {
            let st = &c.stages[k];
            for i in 0..NEW_STAGES {
                jm[k][i] = if k == i { 1.0 } else { 0.0 } - ev.psi_slope[k] * st.psi[ROW_LOAD][i + 1];
                if law.pfc {
                    jm[k][NEW_STAGES + i] = -ev.psi_slope[k] * st.mu[ROW_LOAD][i + 1];
                }
            }
            if !law.pfc {
                continue;
            }
            let (rowm, rowk) = (NEW_STAGES + k, 2 * NEW_STAGES + k);
            let den = 1.0 + law.sign * v.gain[k + 1] * law.d;
            let dkappa = law.sign / (den * den);
            for i in 0..NEW_STAGES {
                jm[rowm][i] = -ev.mismatch[k] * dw(&st.psi, i + 1);
                jm[rowm][NEW_STAGES + i] = if k == i { 1.0 } else { 0.0 } - ev.mismatch[k] * dw(&st.mu, i + 1);
                if k_still {
                    continue;
                }
                // k_k = k_0 + h Σ_j A[k+1][j] k̇_j(w_j, k_j)
                let mut sp = 0.0;
                let mut sm = 0.0;
                for j in 1..STAGES {
                    let sj = &c.stages[j - 1];
                    sp += m.stage_quadrature[k + 1][j] * ev.rate_partials[j].0 * dw(&sj.psi, i + 1);
                    sm += m.stage_quadrature[k + 1][j] * ev.rate_partials[j].0 * dw(&sj.mu, i + 1);
                }
                jm[rowk][i] = -self.h * sp;
                jm[rowk][NEW_STAGES + i] = -self.h * sm;
                jm[rowk][2 * NEW_STAGES + i] = if k == i { 1.0 } else { 0.0 }
                    - self.h * m.stage_quadrature[k + 1][i + 1] * ev.rate_partials[i + 1].1;
            }
            jm[rowm][2 * NEW_STAGES + k] = -dkappa * ev.w[k + 1];
        }
    }

    /// v ← v − dx; returns the update's size against the unknowns' scales and its effect on
    /// the speeds against the error test's scale.
    fn apply(&self, v: &mut StageValues, dx: &[f64; NEWTON_UNKNOWNS]) -> (f64, f64) {
        let (m, h) = (self.modal, self.h);
        let mut mx = 0.0f64;
        let mut eff = 0.0f64;
        for i in 0..NEW_STAGES {
            v.psi[i + 1] -= dx[i];
            mx = mx.max(dx[i].abs() / self.torque_scale);
            eff = eff.max(m.b_load * h * dx[i].abs() / self.scale_load);
            if self.law.pfc {
                let (dmu, dk) = (dx[NEW_STAGES + i], dx[2 * NEW_STAGES + i]);
                v.mu[i + 1] -= dmu;
                v.gain[i + 1] -= dk;
                mx = mx.max(dmu.abs() / self.torque_scale).max(dk.abs() / m.gain.abs().max(1.0));
                eff = eff
                    .max(self.b_motor * h * dmu.abs() / self.scale_motor)
                    .max(dk.abs() / (self.rtol * m.gain.abs()).max(1e-300));
            }
        }
        (mx, eff)
    }

    /// Newton on the unknowns at the new stages from the first guess `v`; k̇ at the stages if
    /// it converges.
    fn solve(&self, v: &mut StageValues) -> Option<[f64; STAGES]> {
        let unknowns = if self.law.pfc { NEWTON_UNKNOWNS } else { NEW_STAGES };
        // the Jacobian of the last full Newton iteration, factored in place
        let mut lu = NewtonLu::new();
        for it in 0..NEWTON_ITERATIONS {
            let ev = self.evaluate(v);
            // while k does not move (|e| ≤ λ at every stage, k at k₀) its rows are the identity
            // with a zero residual: the leading ψ, μ block alone gives the same update
            let k_still = self.law.pfc
                && (0..NEW_STAGES)
                    .all(|k| ev.residual[2 * NEW_STAGES + k] == 0.0 && ev.rate_partials[k + 1] == (0.0, 0.0));
            let dim = if k_still { 2 * NEW_STAGES } else { unknowns };
            // the second iteration keeps the first one's Jacobian (a simplified Newton step:
            // the friction slope at the stage speeds has hardly moved); from the third on,
            // which few steps need, a new one each time
            if !(it == 1 && lu.size == dim) {
                self.jacobian(&ev, v, k_still, &mut lu.matrix);
                lu.factor(dim);
            }
            let dx = if lu.size == dim { lu.solve(&ev.residual) } else { [f64::NAN; NEWTON_UNKNOWNS] };
            let (mx, eff) = self.apply(v, &dx);
            if !(mx.is_finite() && eff.is_finite()) {
                return None;
            }
            if mx <= NEWTON_STEP_TOL || eff <= NEWTON_EFFECT_TOL {
                return Some(ev.rate);
            }
        }
        None
    }
}

impl Modal {
    /// One step of length h from the current state on a segment with inputs `inp`, if it
    /// passes the error test (rtol, atol in rad/s) and κ(k) stays within [`DRIFT_LIMIT`]. On
    /// success the state moves on and the scaled error estimate is returned; with `span` > 1
    /// the outputs at t + m h / span (m = 1 … span − 1) are kept for `Modal::dense_outputs`
    /// (the collocation polynomials of ψ, μ and k̇ integrated to those points, exactly as to
    /// the stage points).
    pub fn step(
        &mut self,
        cl: &ClosedLoop,
        inp: &Inputs,
        h: f64,
        rtol: f64,
        atol: f64,
        span: usize,
    ) -> Result<f64, Refusal> {
        let slot = self.coefficients_slot(h, inp.tp, span);
        let coeffs = &self.coefficients[slot];
        let known = KnownInputs {
            reference: inp.r - inp.noise,
            tau_d1: inp.tau_d1,
            tau_d2: inp.tau_d2,
            yr_offset: self.yr_offset,
        };
        let law = GainLaw::of(&self.controller, cl);
        let w0 = self.w_current(inp);
        let solve = StageSolve {
            modal: self,
            coeffs,
            friction: &cl.friction,
            law,
            h,
            noise: inp.noise,
            base: self.stage_base(coeffs, &known),
            yr: std::array::from_fn(|s| {
                inp.r + self.yr_offset * if s == 0 { 1.0 } else { coeffs.stages[s - 1].yr_decay }
            }),
            w0,
            rate0: if law.pfc { law.rate(w0, self.gain).0 } else { 0.0 },
            scale_load: atol + rtol * self.rows_current[ROW_LOAD].abs(),
            scale_motor: atol + rtol * self.rows_current[ROW_MOTOR].abs(),
            torque_scale: cl.friction.tau_st.abs() + cl.friction.tau_co.abs() + 1.0,
            b_motor: cl.shaft.bu0,
            rtol,
        };
        let mut v = self.first_guess(h);
        let Some(rates) = solve.solve(&mut v) else {
            return Err(Refusal::Shorter(0.5 * h));
        };
        let outs = stage_outputs(&solve.base, coeffs, &v, self.mu_current);
        let err = self.error_estimate(cl.shaft.bu0, law.pfc, h, rtol, atol, &v, &rates, &outs);
        if !(err <= 1.0) {
            let f = if err.is_finite() { step_factor(err).clamp(SHRINK_MIN, SHRINK_MAX) } else { SHRINK_MIN };
            return Err(Refusal::Shorter(h * f));
        }
        if law.pfc && self.drift(v.gain[STAGES - 1]) > DRIFT_LIMIT {
            return Err(Refusal::Adapting);
        }
        self.record_samples(slot, &known, law.pfc, h, &v.psi, &v.mu, v.gain[STAGES - 1], &rates);
        self.accept(slot, &known, h, &v, &outs[NEW_STAGES - 1], law.pfc);
        Ok(err)
    }

    /// The stage outputs without the unknown ψ, μ at the new stages: the free responses (one
    /// pass over the modes for all the stage rows), the known inputs' and ψ, μ at the start.
    fn stage_base(&self, c: &StepCoefficients, known: &KnownInputs) -> StageRows {
        let mut acc = [0.0f64; STAGE_ROWS];
        add_stage_free_response(&c.rows_re, &c.rows_im, &self.z_re, &self.z_im, &mut acc);
        let mut base = [[0.0; OUTPUT_ROWS]; NEW_STAGES];
        for (k, bk) in base.iter_mut().enumerate() {
            let st = &c.stages[k];
            for r in 0..OUTPUT_ROWS {
                bk[r] = st.with_inputs(acc[OUTPUT_ROWS * k + r], r, known) + st.psi[r][0] * self.psi_current;
            }
        }
        base
    }

    /// The first guess of the stage values: the last step's polynomials of ψ and μ,
    /// extrapolated (up to [`EXTRAPOLATE_MAX`] times its length), else the current values.
    fn first_guess(&self, h: f64) -> StageValues {
        let mut v =
            StageValues { psi: [self.psi_current; STAGES], mu: [self.mu_current; STAGES], gain: [self.gain; STAGES] };
        if let Some((hp, pp, mp)) = self.previous_step {
            if h <= EXTRAPOLATE_MAX * hp {
                for i in 1..STAGES {
                    let x = 1.0 + NODES[i] * h / hp;
                    let (mut a, mut b) = (0.0, 0.0);
                    for j in 0..STAGES {
                        let lj = lagrange_value(&self.lagrange[j], x);
                        a += pp[j] * lj;
                        b += mp[j] * lj;
                    }
                    v.psi[i] = a;
                    v.mu[i] = b;
                }
            }
        }
        v
    }

    /// The scaled error estimate: the speed change that the leading terms of ψ (at the load)
    /// and μ (at the motor, gain `b_motor`) make over the step, and the change of k.
    #[allow(clippy::too_many_arguments)]
    fn error_estimate(
        &self,
        b_motor: f64,
        pfc: bool,
        h: f64,
        rtol: f64,
        atol: f64,
        v: &StageValues,
        rates: &[f64; STAGES],
        outs: &StageRows,
    ) -> f64 {
        let lead =
            |x: &[f64; STAGES]| -> f64 { (0..STAGES).map(|i| x[i] * self.lagrange[i][STAGES - 1]).sum::<f64>().abs() };
        let end = &outs[NEW_STAGES - 1];
        let sc = atol + rtol * self.rows_current[ROW_LOAD].abs().max(end[ROW_LOAD].abs());
        let mut err = self.b_load * h * lead(&v.psi) * self.error_weight / sc;
        if pfc {
            let sc0 = atol + rtol * self.rows_current[ROW_MOTOR].abs().max(end[ROW_MOTOR].abs());
            err = err.max(b_motor * h * lead(&v.mu) * self.error_weight / sc0);
            err = err.max(h * lead(rates) * self.error_weight / (rtol * self.gain.abs()).max(1e-300));
        }
        err
    }

    /// Accepts the step: z ← e^{λh} z + h φ₁ g + (y_r − r) Y b_u + β Σ P_i ψ_i + … (real
    /// vector operations over [Re z; Im z]: the free part, then one axpy per input), and the
    /// states besides z at the step's end (`end`: the output rows there).
    fn accept(
        &mut self,
        slot: usize,
        known: &KnownInputs,
        h: f64,
        v: &StageValues,
        end: &[f64; OUTPUT_ROWS],
        pfc: bool,
    ) {
        let c = &self.coefficients[slot];
        let modes = self.eigenvalues.len();
        let mut inputs = [0.0; END_INPUTS];
        inputs[0] = known.reference;
        inputs[1] = known.yr_offset;
        inputs[2..2 + STAGES].copy_from_slice(&v.psi);
        inputs[2 + STAGES..2 + 2 * STAGES].copy_from_slice(&v.mu);
        inputs[2 + 2 * STAGES] = known.tau_d1;
        inputs[3 + 2 * STAGES] = known.tau_d2;
        advance_modes(
            &c.end_update,
            &c.exp_re[..modes],
            &c.exp_im[..modes],
            &inputs,
            &mut self.z_re[..modes],
            &mut self.z_im[..modes],
        );
        self.yr_offset *= c.stages[NEW_STAGES - 1].yr_decay;
        self.rows_current = *end;
        self.psi_current = v.psi[STAGES - 1];
        self.mu_current = v.mu[STAGES - 1];
        self.previous_step = Some((h, v.psi, v.mu));
        if pfc {
            self.gain = v.gain[STAGES - 1].max(self.gain);
        }
    }
}
