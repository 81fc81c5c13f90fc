//! Exponential integration of the closed loop in its modal basis (the default `sim.method`).
//!
//! **The loop is linear but for one term.** The closed loop of §5 is the shaft (10)-(11)
//! (the method-of-lines form of the PDE (1)-(3)) under PFC with λ-tracking (25)-(28) or PI
//! (16). Between two changes of the adaptive gain it is linear except for one scalar term:
//! the friction torque (4) at the load end. With k frozen (λ-tracking (27) does not move k
//! while |e| ≤ λ) and the friction linearized at a reference slope s_ref, the loop in the
//! coordinates ξ (the PFC's tridiagonal form of [`crate::linear::statespace::TridiagSiso`],
//! then the shaft) reads
//!
//! ξ̇ = T ξ + b_u (y_r(t) − r − noise + r) + b₀ τ_d1 e_ω₀ + b_L τ_d2 e_ωL − b_L ψ(ω_L),
//! ψ(ω) = τ_fr(ω) − s_ref ω,
//!
//! with T tridiagonal (the closed loop of [`crate::analysis::pfc_closed_loop`] at the current
//! k) and y_r(t) = r + (y_r(t₀) − r) e^{−(t − t₀)/T_p} the precompensator (28), which is
//! driven by r alone and so is known in closed form.
//!
//! **In the eigenbasis every mode evolves on its own.** With z = Wᵀ ξ and ξ = V z
//! (eigenvalues in O(n) by
//! [`Tridiag::eigenvalues`](crate::linear::tridiag::Tridiag::eigenvalues), the transfer form
//! of [`crate::linear::periodic`]; eigenvectors by inverse iteration, O(n) each) one step of
//! length h is
//!
//! z(t₀ + τ) = e^{λτ} z(t₀) + τ φ₁(λτ) g + ∫₀^τ e^{λ(τ−σ)} (b_u (y_r − r) + β ψ(σ)) dσ,
//!
//! exact for the linear part whatever h: the lightly damped and the slowly growing shaft modes
//! keep their frequency and growth rate, and the fast ones cost nothing.
//!
//! **Only ψ is approximated** (exponential collocation): by its interpolation polynomial at
//! the `STAGES` = 5 Lobatto points of the step (`NODES`), integrated exactly against
//! e^{λ(τ−σ)} with the φ-functions. ω_L at the stage points is affine in ψ there, so ψ at the
//! four new points solves a small Newton iteration; for PFC the gain mismatch μ (the part of
//! u that T does not hold) and k join it, 12 unknowns. The local error is estimated from the
//! polynomial's leading (quartic) coefficient, what one degree less would have missed, as the
//! speed change b_L ∫ δψ dt it causes at the load, measured with `rtol`/`atol`. Five points
//! rather than four cost about 40 % more work per step and take about half the steps (the
//! steps and the time are measured by `pfclab bench --sim scenarios/scenario1-long.toml
//! --n 50,100,200`).
//!
//! **Steps land on the output and field grids.** A step that starts on the signal grid may
//! span 2^p signal intervals (up to `max_step`, never past a field frame or a breakpoint):
//! the samples inside it come from the same collocation polynomials of ψ, μ and k̇,
//! integrated to those points exactly as to the stage points (dense output, O(n) per sample,
//! no extra friction evaluation). The field frames are kept as modal coordinates and made in
//! batches by one matrix product each. The step coefficients (O(n) complex numbers per step
//! length) are reused from a small cache.
//!
//! **The gain, the basis and Rodas4.** The gain k is one of the collocated unknowns, so a
//! modal step follows λ-tracking too; the basis stays that of the decomposition while κ(k)
//! is within [`DRIFT_LIMIT`] of it. An adaptive loop starts in Rodas4
//! ([`super::rodas4::Rodas4`]: a step of r at t = 0 moves the gain almost at once) and hands
//! over to the modal method at the first accepted step, a short hold after the Rodas4 phase
//! began, at which |e| ≤ λ; Rodas4 takes over again
//! when the gain moves beyond [`DRIFT_LIMIT`] soon after a decomposition, or when a
//! decomposition is refused. Once the gain has held far from the decomposition's
//! ([`SETTLE_DRIFT`]) and the rest of the run is long enough to pay for it
//! ([`settle_cost`]), a decomposition at the settled gain takes over: the mismatch μ is then
//! zero and the steps are set by the friction term alone.
//!
//! **Cost.** The decomposition is O(n²) (n inverse iterations of O(n), four at a time; the
//! eigenvalues O(n), or O(n²) where the QL is needed); a field frame is points × 2K
//! (`sim.field_nodes` points, O(n)); everything per step is O(n).
//!
//! **Diagnostics.** The decompositions, the refused bases and the handovers are `tracing`
//! debug events of this module (target `pfclab::sim::modal`), with their times and reasons
//! as fields.
//!
//! **The files.** `basis.rs` makes the decomposition (the loop matrix T, its paired
//! eigenvalues, the balanced right and the left eigenvectors, the modal inputs and output
//! rows, the probe check); `inverse_iteration.rs` the eigenvectors themselves;
//! `coordinates.rs` moves states between x, ξ and z; `phi.rs` holds the φ-functions and the
//! Lagrange basis of the step; `coefficients.rs` the per-step-length coefficients and their
//! cache; `collocation.rs` the step (stage solve, error estimate, update) with the small LU
//! of `small_lu.rs` and the vectorized loops of `kernels.rs`; `dense.rs` the output (samples
//! inside a step, outputs, field frames); `driver.rs` the run (modal steps, Rodas4 phases,
//! step sizes) and `settle.rs` the decision to decompose at a settled gain.

// Index loops over parallel arrays (modes, stages, rows) read like the formulas they
// implement; iterator chains over three or four of them would not.
#![allow(clippy::needless_range_loop)]

mod basis;
mod coefficients;
mod collocation;
mod coordinates;
mod dense;
mod driver;
mod inverse_iteration;
mod kernels;
mod phi;
mod settle;
mod small_lu;

pub use basis::{basis_tolerance, NoBasis};
pub use dense::Output;
pub use driver::integrate;
pub use settle::{settle_cost, SETTLE_DRIFT, SETTLE_HOLD};

use super::closed_loop::ClosedLoop;
use super::signals::Inputs;
use crate::linear::tridiag::C64;
use nalgebra::DMatrix;

/// The Lobatto points of a step (fractions of h): 0, (1 ∓ √(3/7))/2, 1/2, 1.
pub(crate) const NODES: [f64; 5] = [0.0, 0.172_673_164_646_011_4, 0.5, 0.827_326_835_353_988_6, 1.0];
/// The collocation points of a step, its start included.
pub(crate) const STAGES: usize = NODES.len();
/// The stages after the start of a step, where ψ, μ and k are unknown.
const NEW_STAGES: usize = STAGES - 1;
/// The output rows evaluated at the stage points: ω₀, ω_L and the controller row.
const OUTPUT_ROWS: usize = 3;
/// Output row of the motor speed ω₀.
const ROW_MOTOR: usize = 0;
/// Output row of the load speed ω_L.
const ROW_LOAD: usize = 1;
/// Output row of the controller (PFC: the last state of F's tridiagonal form; PI: the
/// integrator).
const ROW_CONTROLLER: usize = 2;
/// The output rows at the new stage points, all of them.
const STAGE_ROWS: usize = OUTPUT_ROWS * NEW_STAGES;
/// The unknowns of the stage equations at most: ψ, μ and k at each new stage (PFC).
const NEWTON_UNKNOWNS: usize = 3 * NEW_STAGES;
/// Signal intervals one modal step spans at most (a power of two).
const MAX_SPAN: usize = 64;
/// Inputs of the step-end update: (r − noise), (y_r − r), ψ_i, μ_i, τ_d1, τ_d2.
const END_INPUTS: usize = 4 + 2 * STAGES;

/// How far κ(k) may move from the decomposition's κ_ref (relative) before the loop needs a new
/// decomposition (or Rodas4). The mismatch μ = (κ(k) − κ_ref)·w is collocated with ψ, so this
/// is a matter of cost, not of accuracy (the error test sees μ's leading term): a smaller
/// limit makes more decompositions, and on scenario 1 (n = 100, rtol 1e-6) a larger one than
/// 1 makes no fewer. The decompositions and the error of φ̇₀ are measured by
/// `pfclab bench --methods`.
pub const DRIFT_LIMIT: f64 = 1.0;

/// Why a modal step was not taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refusal {
    /// The gain has moved so far from the one of the decomposition (κ by more than [`DRIFT_LIMIT`])
    /// that the loop needs a new one (or Rodas4).
    Adapting,
    /// The error estimate is too large; retry with the given shorter step.
    Shorter(f64),
}

/// The controller in the modal loop.
#[derive(Debug, Clone)]
enum ModalController {
    /// PFC with the frozen gain k: u = κ (y_r − y − c x_F), κ = sign·k / (1 + sign·k·d) (25)-(26).
    Pfc {
        /// κ_ref: κ at the gain of the decomposition, the one T holds
        kappa: f64,
        /// the sign of the control action
        sign: f64,
        /// F's feedthrough d
        d: f64,
        /// c x_F = cscale · (last state of F's tridiagonal form): sign(C B) √|C B|
        cscale: f64,
        /// the dead zone λ of (27)
        lambda: f64,
        /// V_F of the tridiagonal form: x_F = V_F ξ_F
        vf: DMatrix<f64>,
        /// W_F of the tridiagonal form: ξ_F = W_Fᵀ x_F
        wf: DMatrix<f64>,
    },
    /// PI (16).
    Pi {
        /// k_P
        kp: f64,
        /// T_I \[s\]
        ti: f64,
    },
    /// u = 0.
    None,
}

/// The closed loop's modal decomposition at one gain and reference slope, with the state of
/// a run in modal coordinates.
pub struct Modal {
    controller: ModalController,
    /// controller states in ξ before the shaft
    controller_states: usize,
    /// dimension of ξ
    dim: usize,
    /// grid intervals of the shaft (n + 1 nodes)
    intervals: usize,
    /// b_L: the load torque's gain on the load speed
    b_load: f64,
    /// the friction slope (4) at which T holds the friction; ψ is the rest
    s_ref: f64,
    /// the eigenvalues kept: one of each conjugate pair (Im > 0) and the real ones
    eigenvalues: Vec<C64>,
    /// 2 for a mode that stands for a conjugate pair, 1 for a real one
    weights: Vec<f64>,
    /// right eigenvectors, mode-major (K × dim)
    right: Vec<C64>,
    /// left eigenvectors scaled to wᵀ v = 1
    left: basis::LeftBasis,
    /// wᵀ b_u: the modal input of the reference (r − noise, and y_r − r)
    input_u: Vec<C64>,
    /// wᵀ b̂: the modal input of u itself (b_u = κ_ref b̂), which μ drives
    input_uhat: Vec<C64>,
    /// wᵀ b₀ e_ω₀: the modal input of τ_d1
    input_d1: Vec<C64>,
    /// wᵀ b_L e_ωL: the modal input of τ_d2 (and, negated, of ψ)
    input_d2: Vec<C64>,
    /// wt · (row of V) for the output rows (ω₀, ω_L, controller row), per mode
    output_rows: [Vec<C64>; OUTPUT_ROWS],
    /// Lobatto IIIA quadrature: A\[s\][j] = ∫₀^{c_s} ℓ_j
    stage_quadrature: [[f64; STAGES]; STAGES],
    /// wt · max over shaft nodes of |v|: a cheap bound of the node speeds
    speed_bounds: Vec<f64>,
    /// the field rows of a run's [`super::FieldGrid`] points ([`Modal::field_rows`]), made
    /// at its first frames (the grid stays for the run)
    field_rows_cache: std::cell::OnceCell<(super::FieldGrid, DMatrix<f64>)>,
    /// the Lagrange basis at [`NODES`]: ℓ_i(x) = Σ_q lagrange\[i\][q] x^q
    lagrange: [[f64; STAGES]; STAGES],
    /// ∫₀¹ |Π_{i<STAGES−1} (x − c_i)| dx: the weight of the leading coefficient in the error
    error_weight: f64,
    /// coefficient sets of recent step lengths
    coefficients: Vec<coefficients::StepCoefficients>,
    /// the slot the next new coefficient set replaces once the cache is full
    coefficients_next: usize,
    /// modal coordinates of the run's state, real parts (real and imaginary parts apart: the
    /// step's loops over the modes are then plain real vector operations)
    z_re: Vec<f64>,
    /// the imaginary parts
    z_im: Vec<f64>,
    /// y_r − r at the current time (PFC)
    yr_offset: f64,
    /// ψ at the current time
    psi_current: f64,
    /// the gain at the current time (PFC)
    gain: f64,
    /// μ = (κ(k) − κ_ref)·w at the current time, the part of u that T does not hold
    mu_current: f64,
    /// the output rows (ω₀, ω_L, controller row) at the current time
    rows_current: [f64; OUTPUT_ROWS],
    /// Coefficient sets (step lengths) built for this decomposition.
    coefficient_builds: usize,
    /// the samples inside the last step (see [`Modal::step`])
    samples: Vec<dense::Sample>,
    /// the last step's length and ψ, μ at its Lobatto points (the next step's first guess)
    previous_step: Option<(f64, [f64; STAGES], [f64; STAGES])>,
}

impl Modal {
    /// The number of modes (conjugate pairs once).
    pub fn modes(&self) -> usize {
        self.eigenvalues.len()
    }

    /// The adaptive gain k at the current time (PFC; 0 otherwise).
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// Coefficient sets (step lengths) built for this decomposition.
    pub(crate) fn coefficient_builds(&self) -> usize {
        self.coefficient_builds
    }

    /// κ(k) − κ_ref (PFC; 0 otherwise).
    fn mismatch(&self, k: f64) -> f64 {
        match self.controller {
            ModalController::Pfc { kappa, sign, d, .. } => sign * k / (1.0 + sign * k * d) - kappa,
            _ => 0.0,
        }
    }

    /// w = y_r − y − c x_F at the current time (PFC): u = κ w (25)-(26).
    fn w_current(&self, inp: &Inputs) -> f64 {
        match self.controller {
            ModalController::Pfc { cscale, .. } => {
                inp.r + self.yr_offset
                    - self.rows_current[ROW_MOTOR]
                    - inp.noise
                    - cscale * self.rows_current[ROW_CONTROLLER]
            }
            _ => 0.0,
        }
    }

    /// |κ(k)/κ_ref − 1|: how far the gain has moved from the decomposition's.
    pub fn drift(&self, k: f64) -> f64 {
        match self.controller {
            ModalController::Pfc { kappa, .. } => (self.mismatch(k) / kappa).abs(),
            _ => 0.0,
        }
    }

    /// The output rows and ψ from the modal coordinates.
    fn refresh_outputs(&mut self, cl: &ClosedLoop) {
        for r in 0..OUTPUT_ROWS {
            self.rows_current[r] = self.output_rows[r]
                .iter()
                .zip(self.z_re.iter().zip(&self.z_im))
                .map(|(w, (a, b))| w.re * a - w.im * b)
                .sum();
        }
        self.psi_current = self.psi(cl, self.rows_current[ROW_LOAD]);
    }

    /// ψ(ω) = τ_fr(ω) − s_ref ω: the friction (4) beyond the slope T holds.
    fn psi(&self, cl: &ClosedLoop, w: f64) -> f64 {
        cl.friction.torque(w) - self.s_ref * w
    }

    /// A new segment: the inputs changed, the state did not (y_r − r shifts with r).
    pub fn begin_segment(&mut self, old_r: f64, inp: &Inputs) {
        self.yr_offset += old_r - inp.r;
        // w = y_r − y − c x_F moves with the noise sample: so does μ
        self.mu_current = self.mismatch(self.gain) * self.w_current(inp);
    }
}

/// What the unit tests of the modal modules share.
#[cfg(test)]
mod tests {
    use super::ClosedLoop;
    use crate::sim::closed_loop::Controller;

    /// Scenario 1 (λ-tracking) at n grid intervals: the scenario, its controller and closed loop.
    pub(super) fn scenario1_loop(n: usize) -> (crate::scenario::Scenario, Controller, ClosedLoop) {
        use crate::model::{friction::Friction, shaft::Shaft};
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join("scenario1-tracking.toml");
        let mut sc = crate::scenario::Scenario::from_file(&path).unwrap();
        sc.plant.n = n;
        let ctrl = crate::sim::controller_for(&sc).unwrap();
        let cl = ClosedLoop::new(Shaft::new(&sc.plant), Friction::from(&sc.friction), ctrl.clone());
        (sc, ctrl, cl)
    }
}
