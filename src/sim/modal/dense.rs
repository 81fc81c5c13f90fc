//! The output of a modal run: the loop outputs at the current time and at the samples inside
//! a step (dense output from the step's collocation polynomials), the node speeds, and the
//! field frames, kept as modal snapshots and made in batches by one matrix product each.

use super::coefficients::KnownInputs;
use super::kernels::add_free_response;
use super::{Modal, ModalController, MAX_SPAN, OUTPUT_ROWS, ROW_CONTROLLER, ROW_LOAD, ROW_MOTOR, STAGES};
use crate::sim::closed_loop::LoopOutputs;
use crate::sim::signals::Inputs;
use crate::sim::FieldGrid;
use nalgebra::DMatrix;

/// One output sample inside a step: the outputs (ω₀, ω_L, controller row), y_r − r and k.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sample {
    /// the output rows (ω₀, ω_L, controller row)
    rows: [f64; OUTPUT_ROWS],
    /// y_r − r
    yr_offset: f64,
    /// the adaptive gain k
    gain: f64,
}

/// What the driver reports to: the sampler of a run.
pub trait Output {
    /// The interval of the signal grid \[s\].
    fn signal_dt(&self) -> f64;
    /// The time of the signal sample `ahead` samples after the next one (0: the next), or ∞
    /// past the end of the run.
    fn signal_time(&self, ahead: usize) -> f64;
    /// The next time at which a field frame is due, or ∞.
    fn next_field(&self) -> f64;
    /// The next signal sample, inside a modal step that spans it (see `Modal::dense_outputs`).
    fn dense(&mut self, omega0: f64, omega_l: f64, o: &LoopOutputs, inp: &Inputs);
    /// An accepted Rodas4 step from (ta, xa, fa) to (tb, xb, fb): samples inside it by
    /// interpolation.
    #[allow(clippy::too_many_arguments)]
    fn interpolated(&mut self, ta: f64, xa: &[f64], fa: &[f64], tb: f64, xb: &[f64], fb: &[f64], inp: &Inputs);
    /// A modal step ended at t: the samples due at t, exactly.
    fn exact(&mut self, t: f64, m: &Modal, inp: &Inputs);
    /// The basis `m` is about to be dropped (a new decomposition, or the run ends): samples
    /// kept in its modal coordinates (the field) must be made before it goes.
    fn flush(&mut self, m: &Modal);
}

impl Modal {
    /// The loop outputs at the current time (as [`crate::sim::closed_loop::ClosedLoop::outputs`]
    /// would give them).
    pub fn outputs(&self, inp: &Inputs) -> LoopOutputs {
        self.outputs_of(&Sample { rows: self.rows_current, yr_offset: self.yr_offset, gain: self.gain }, inp)
    }

    /// The samples inside the last step: ω₀, ω_L and the loop outputs at t₀ + m h / span,
    /// m = 1 … span − 1 (none for a step of span 1).
    pub(crate) fn dense_outputs<'m>(&'m self, inp: &'m Inputs) -> impl Iterator<Item = (f64, f64, LoopOutputs)> + 'm {
        self.samples.iter().map(move |s| (s.rows[ROW_MOTOR], s.rows[ROW_LOAD], self.outputs_of(s, inp)))
    }

    /// The loop outputs of a sample: u, e and ỹ of (25)-(26) (PFC) or (16) (PI).
    fn outputs_of(&self, s: &Sample, inp: &Inputs) -> LoopOutputs {
        let y = s.rows[ROW_MOTOR] + inp.noise;
        match &self.controller {
            ModalController::Pfc { sign, d, cscale, .. } => {
                let k = s.gain;
                let yr = inp.r + s.yr_offset;
                let cf = cscale * s.rows[ROW_CONTROLLER];
                let e = (yr - y - cf) / (1.0 + sign * k * d);
                let u = sign * k * e;
                LoopOutputs { u, e, ytilde: y + cf + d * u, yr, k }
            }
            ModalController::Pi { kp, ti } => {
                let e = inp.r - y;
                LoopOutputs { u: kp * (e + s.rows[ROW_CONTROLLER] / ti), e, ytilde: y, yr: inp.r, k: *kp }
            }
            ModalController::None => LoopOutputs { u: 0.0, e: inp.r - y, ytilde: y, yr: inp.r, k: 0.0 },
        }
    }

    /// Keeps the samples inside an accepted step (its coefficients in slot `slot`) from the
    /// state at its start: the collocation polynomials of ψ, μ (values `psi`, `mu` at the
    /// stages) and k̇ (`rates`) integrated to each sample exactly as to the stage points.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn record_samples(
        &mut self,
        slot: usize,
        known: &KnownInputs,
        pfc: bool,
        h: f64,
        psi: &[f64; STAGES],
        mu: &[f64; STAGES],
        gain_end: f64,
        rates: &[f64; STAGES],
    ) {
        self.samples.clear();
        let dense = &self.coefficients[slot].dense;
        if dense.points.is_empty() {
            return;
        }
        let mut buf = [0.0f64; OUTPUT_ROWS * (MAX_SPAN - 1)];
        let acc = &mut buf[..OUTPUT_ROWS * dense.points.len()];
        add_free_response(&dense.rows_re, &dense.rows_im, &self.z_re, &self.z_im, acc);
        let k_end = gain_end.max(self.gain);
        let mut k_prev = self.gain;
        for (m, pt) in dense.points.iter().enumerate() {
            let mut rows = [0.0; OUTPUT_ROWS];
            for r in 0..OUTPUT_ROWS {
                rows[r] = pt.with_inputs(acc[OUTPUT_ROWS * m + r], r, known)
                    + (0..STAGES).map(|i| pt.psi[r][i] * psi[i] + pt.mu[r][i] * mu[i]).sum::<f64>();
            }
            // k is non-decreasing (27), the interpolant of k̇ need not be: keep k between the
            // last sample's and the step end's
            let k = if pfc {
                (self.gain + h * (0..STAGES).map(|j| pt.gain_quadrature[j] * rates[j]).sum::<f64>())
                    .clamp(k_prev, k_end)
            } else {
                self.gain
            };
            k_prev = k;
            self.samples.push(Sample { rows, yr_offset: self.yr_offset * pt.yr_decay, gain: k });
        }
    }

    /// ω₀ and ω_L at the current time.
    pub fn speeds(&self) -> (f64, f64) {
        (self.rows_current[ROW_MOTOR], self.rows_current[ROW_LOAD])
    }

    /// A bound of max_i |ω_i| over the shaft nodes (O(number of modes)).
    pub(crate) fn speed_bound(&self) -> f64 {
        self.z_re.iter().zip(&self.z_im).zip(&self.speed_bounds).map(|((a, b), m)| (a.abs() + b.abs()) * m).sum()
    }

    /// The first shaft node whose speed is beyond `bound` (or not finite) at the current time,
    /// and that speed:
    /// ω₀ and ω_L first, then, if [`Modal::speed_bound`] cannot rule it out, every node (into
    /// `field`, n + 1 values).
    pub(super) fn node_beyond(&self, bound: f64, field: &mut [f64]) -> Option<(usize, f64)> {
        let (w0, wl) = self.speeds();
        if !(w0.abs() <= bound) {
            Some((0, w0))
        } else if !(wl.abs() <= bound) {
            Some((self.intervals, wl))
        } else if !(self.speed_bound() <= bound) {
            self.field(field);
            field.iter().enumerate().find(|(_, v)| !(v.abs() <= bound)).map(|(i, v)| (i, *v))
        } else {
            None
        }
    }

    /// The node speeds φ̇(z_i) at the current time, into `out` (n + 1 values): Σ_j wt_j Re(v_j,i z_j), from
    /// the eigenvectors (only the divergence check wants every node; the frames use
    /// `Modal::fields`).
    pub fn field(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.intervals + 1) {
            *o = (0..self.z_re.len())
                .map(|j| {
                    let c = self.node_mode(j, i);
                    c.re * self.z_re[j] - c.im * self.z_im[j]
                })
                .sum();
        }
    }

    /// Appends the current modal state, [Re z; Im z], to `snaps` (for [`Modal::fields`]).
    pub(crate) fn snapshot_into(&self, snaps: &mut Vec<f64>) {
        snaps.extend_from_slice(&self.z_re);
        snaps.extend_from_slice(&self.z_im);
    }

    /// Mode j's share of the speed of shaft node i: wt_j v_j at φ̇(z_i) (the speed is
    /// Σ_j Re of this times z_j).
    fn node_mode(&self, j: usize, i: usize) -> crate::linear::tridiag::C64 {
        self.right[j * self.dim + self.controller_states + 2 * i] * self.weights[j]
    }

    /// The field rows of the points of `grid` (wt included), points × 2K: [Re, −Im] of each
    /// point's node row of V (or of two, weighted), so that a frame is these times [Re z; Im z].
    fn field_rows(&self, grid: &FieldGrid) -> DMatrix<f64> {
        let modes = self.z_re.len();
        let mut rows = DMatrix::zeros(grid.points(), 2 * modes);
        for (p, pair) in grid.weights().enumerate() {
            for (node, w) in pair {
                if w != 0.0 {
                    for j in 0..modes {
                        let c = self.node_mode(j, node);
                        rows[(p, j)] += w * c.re;
                        rows[(p, modes + j)] += w * -c.im;
                    }
                }
            }
        }
        rows
    }

    /// The field frames of snapshots taken in this basis (appended one after the other to
    /// `snaps`) at the points of `grid`, one column each, points × count: one matrix product
    /// for a batch of frames (a frame at a time is a matrix–vector product each, several times
    /// slower at n = 100) with the points' rows (`Modal::field_rows`, made at the first
    /// batch and kept with the grid, which stays for the run): O(n) per frame for a bounded
    /// number of points, and the rows O(n) per decomposition, not the O(n²) of every node's.
    pub(crate) fn fields(&self, snaps: &[f64], grid: &FieldGrid) -> DMatrix<f64> {
        let coordinates = 2 * self.z_re.len();
        let zm = nalgebra::DMatrixView::from_slice(snaps, coordinates, snaps.len() / coordinates.max(1));
        let (g, rows) = self.field_rows_cache.get_or_init(|| (grid.clone(), self.field_rows(grid)));
        if g == grid {
            rows * zm
        } else {
            self.field_rows(grid) * zm
        }
    }
}
