//! The coefficients of one step length (and T_p, and the signal intervals the step spans):
//! the responses of the free state, of the known inputs and of the collocation polynomials
//! at the stage points, at the dense-output samples and at the step's end. They are O(n)
//! complex numbers each and kept in a small cache, as the step lengths of a run repeat.

use super::phi::{lagrange_integrals, mode_response, ModeResponse};
use super::{Modal, END_INPUTS, NODES, OUTPUT_ROWS, STAGES, STAGE_ROWS};
use crate::linear::tridiag::C64;

/// Coefficient sets kept (a ring: the oldest is replaced by a new one).
const CACHED_SETS: usize = 16;
/// A step length is rounded to a whole multiple of this \[s\]; the cache's key counts the
/// multiples.
const LENGTH_QUANTUM: f64 = 1e-12;
/// 1 / [`LENGTH_QUANTUM`] \[1/s\]: the key is the step length times this, rounded.
const QUANTA_PER_SECOND: f64 = 1e12;

/// The key of a coefficient set: the step length in [`LENGTH_QUANTUM`]s, the bits of T_p and
/// the signal intervals the step spans.
type SetKey = (u64, u64, usize);

/// The step's known inputs, as the response coefficients weigh them.
#[derive(Debug, Clone, Copy)]
pub(super) struct KnownInputs {
    /// r − noise
    pub(super) reference: f64,
    /// the disturbance torque at the motor \[N m\]
    pub(super) tau_d1: f64,
    /// the disturbance torque at the load \[N m\]
    pub(super) tau_d2: f64,
    /// y_r − r at the step's start
    pub(super) yr_offset: f64,
}

/// The response at one point θh inside a step, as the stage points have it: the free response
/// rows, the input and ψ/μ scalars, the precompensator factor and the quadrature of k̇.
pub(super) struct PointResponse {
    /// wt · row · e^{λθh} per row, per mode
    pub(super) free_rows: [Vec<C64>; OUTPUT_ROWS],
    /// responses to (r − noise), τ_d1, τ_d2, (y_r − r), per row
    pub(super) inputs: [[f64; OUTPUT_ROWS]; 4],
    /// responses to ψ_i (the Lagrange basis of the step), per row
    pub(super) psi: [[f64; STAGES]; OUTPUT_ROWS],
    /// responses to μ_i, per row
    pub(super) mu: [[f64; STAGES]; OUTPUT_ROWS],
    /// e^{−θh / T_p}: the decay of y_r − r (28)
    pub(super) yr_decay: f64,
    /// ∫₀^θ ℓ_j: k(θh) = k₀ + h Σ_j gain_quadrature_j k̇_j
    pub(super) gain_quadrature: [f64; STAGES],
}

impl PointResponse {
    /// Row r at this point: `free` (the free response) plus the responses to the known inputs.
    #[inline(always)]
    pub(super) fn with_inputs(&self, free: f64, r: usize, known: &KnownInputs) -> f64 {
        free + known.reference * self.inputs[0][r]
            + known.tau_d1 * self.inputs[1][r]
            + known.tau_d2 * self.inputs[2][r]
            + known.yr_offset * self.inputs[3][r]
    }
}

/// Output samples inside a step (the signal grid points a long step spans): the response at
/// θ_m = m / span, m = 1 … span − 1.
pub(super) struct DenseCoefficients {
    /// the points' free rows, mode-major, real parts: rows_re[j·3(span−1) + 3(m−1) + r] = Re of
    /// row r at sample m
    pub(super) rows_re: Vec<f64>,
    /// the imaginary parts, in the same order
    pub(super) rows_im: Vec<f64>,
    /// the points (their free rows moved into `rows_re`/`rows_im`)
    pub(super) points: Vec<PointResponse>,
}

/// Coefficients of one step length (and T_p, and the number of signal intervals it spans).
pub(super) struct StepCoefficients {
    /// the step length, T_p and span these are for
    key: SetKey,
    /// the samples inside the step
    pub(super) dense: DenseCoefficients,
    /// Re e^{λh}
    pub(super) exp_re: Vec<f64>,
    /// Im e^{λh}
    pub(super) exp_im: Vec<f64>,
    /// the end state's responses to the step's inputs, one row [Re; Im] (2K) per input in the
    /// order (r − noise), (y_r − r), ψ_0…ψ_{S−1}, μ_0…μ_{S−1}, τ_d1, τ_d2 ([`END_INPUTS`] rows)
    pub(super) end_update: Vec<f64>,
    /// the stage points' free rows, mode-major, real parts: rows_re[j·STAGE_ROWS + 3k + r] =
    /// Re of row r at new stage k
    pub(super) rows_re: Vec<f64>,
    /// the imaginary parts, in the same order
    pub(super) rows_im: Vec<f64>,
    /// the new stage points (their free rows moved into `rows_re`/`rows_im`)
    pub(super) stages: Vec<PointResponse>,
}

/// The free rows of `points`, mode-major and split: re/im[j·w + 3m + r] = Re/Im of
/// points\[m\]\[r\]\[j\], w = 3 · points.len().
fn split_mode_major(points: &[[Vec<C64>; OUTPUT_ROWS]], modes: usize) -> (Vec<f64>, Vec<f64>) {
    let width = OUTPUT_ROWS * points.len();
    let mut re = vec![0.0; modes * width];
    let mut im = vec![0.0; modes * width];
    for j in 0..modes {
        for (m, rows) in points.iter().enumerate() {
            for r in 0..OUTPUT_ROWS {
                re[j * width + OUTPUT_ROWS * m + r] = rows[r][j].re;
                im[j * width + OUTPUT_ROWS * m + r] = rows[r][j].im;
            }
        }
    }
    (re, im)
}

impl Modal {
    /// The slot in the cache of the coefficients of a step of length h (rounded to
    /// [`LENGTH_QUANTUM`]) with T_p = `tp` spanning `span` signal intervals, built if missing.
    pub(super) fn coefficients_slot(&mut self, h: f64, tp: f64, span: usize) -> usize {
        let key = ((h * QUANTA_PER_SECOND).round() as u64, tp.to_bits(), span);
        if let Some(i) = self.coefficients.iter().position(|c| c.key == key) {
            return i;
        }
        let h_rounded = key.0 as f64 * LENGTH_QUANTUM;
        let c = self.build_coefficients(h_rounded, tp, key);
        self.coefficient_builds += 1;
        if self.coefficients.len() < CACHED_SETS {
            self.coefficients.push(c);
            self.coefficients.len() - 1
        } else {
            let i = self.coefficients_next;
            self.coefficients[i] = c;
            self.coefficients_next = (i + 1) % CACHED_SETS;
            i
        }
    }

    fn build_coefficients(&self, h: f64, tp: f64, key: SetKey) -> StepCoefficients {
        let mu = -1.0 / tp;
        let end: Vec<ModeResponse> =
            self.eigenvalues.iter().map(|&lam| mode_response(&self.lagrange, lam, mu, h, h)).collect();
        let mut stages: Vec<PointResponse> =
            NODES[1..]
                .iter()
                .map(|&c| {
                    if c == 1.0 {
                        self.point_response(h, tp, c, Some(&end))
                    } else {
                        self.point_response(h, tp, c, None)
                    }
                })
                .collect();
        let stage_rows: Vec<_> = stages.iter_mut().map(|p| std::mem::take(&mut p.free_rows)).collect();
        let (rows_re, rows_im) = split_mode_major(&stage_rows, self.modes());
        debug_assert_eq!(rows_re.len(), self.modes() * STAGE_ROWS);
        StepCoefficients {
            key,
            dense: self.dense_coefficients(h, tp, key.2.max(1)),
            exp_re: end.iter().map(|e| e.exp.re).collect(),
            exp_im: end.iter().map(|e| e.exp.im).collect(),
            end_update: self.end_update_rows(&end),
            rows_re,
            rows_im,
            stages,
        }
    }

    /// The samples at m / span of a step of length h, m = 1 … span − 1.
    fn dense_coefficients(&self, h: f64, tp: f64, span: usize) -> DenseCoefficients {
        let mut points: Vec<PointResponse> =
            (1..span).map(|m| self.point_response(h, tp, m as f64 / span as f64, None)).collect();
        let rows: Vec<_> = points.iter_mut().map(|p| std::mem::take(&mut p.free_rows)).collect();
        let (rows_re, rows_im) = split_mode_major(&rows, self.modes());
        DenseCoefficients { rows_re, rows_im, points }
    }

    /// The step-end update's rows ([`StepCoefficients::end_update`]) from the modes'
    /// responses at the step's end.
    fn end_update_rows(&self, end: &[ModeResponse]) -> Vec<f64> {
        let modes = end.len();
        let mut rows = Vec::with_capacity(END_INPUTS * 2 * modes);
        let mut push = |row: &dyn Fn(usize, &ModeResponse) -> C64| {
            let values: Vec<C64> = end.iter().enumerate().map(|(j, e)| row(j, e)).collect();
            rows.extend(values.iter().map(|c| c.re));
            rows.extend(values.iter().map(|c| c.im));
        };
        push(&|j, e| e.tau_phi1 * self.input_u[j]);
        push(&|j, e| e.exp_input * self.input_u[j]);
        for i in 0..STAGES {
            push(&|j, e| -e.lagrange[i] * self.input_d2[j]);
        }
        for i in 0..STAGES {
            push(&|j, e| e.lagrange[i] * self.input_uhat[j]);
        }
        push(&|j, e| e.tau_phi1 * self.input_d1[j]);
        push(&|j, e| e.tau_phi1 * self.input_d2[j]);
        rows
    }

    /// The response at θh inside a step of length h (θ ∈ (0, 1]); `end` passes the modes'
    /// responses at the step's end when they are already made (θ = 1).
    fn point_response(&self, h: f64, tp: f64, theta: f64, end: Option<&[ModeResponse]>) -> PointResponse {
        let mu = -1.0 / tp;
        let tau = theta * h;
        let mut free_rows: [Vec<C64>; OUTPUT_ROWS] = Default::default();
        let mut inputs = [[0.0; OUTPUT_ROWS]; 4];
        let mut psi = [[0.0; STAGES]; OUTPUT_ROWS];
        let mut mu_rows = [[0.0; STAGES]; OUTPUT_ROWS];
        for (j, &lam) in self.eigenvalues.iter().enumerate() {
            let m = match end {
                Some(end) => end[j],
                None => mode_response(&self.lagrange, lam, mu, tau, h),
            };
            for r in 0..OUTPUT_ROWS {
                let row = self.output_rows[r][j];
                free_rows[r].push(row * m.exp);
                inputs[0][r] += (row * m.tau_phi1 * self.input_u[j]).re;
                inputs[1][r] += (row * m.tau_phi1 * self.input_d1[j]).re;
                inputs[2][r] += (row * m.tau_phi1 * self.input_d2[j]).re;
                inputs[3][r] += (row * m.exp_input * self.input_u[j]).re;
                for i in 0..STAGES {
                    psi[r][i] -= (row * self.input_d2[j] * m.lagrange[i]).re;
                    mu_rows[r][i] += (row * self.input_uhat[j] * m.lagrange[i]).re;
                }
            }
        }
        PointResponse {
            free_rows,
            inputs,
            psi,
            mu: mu_rows,
            yr_decay: (mu * tau).exp(),
            gain_quadrature: lagrange_integrals(&self.lagrange, theta),
        }
    }
}
