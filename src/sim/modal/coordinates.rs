//! The run's state in its three coordinates: x (the simulation's: shaft, then the
//! controller's states as [`ClosedLoop`] orders them), ξ (the PFC's tridiagonal form, then
//! the shaft) and z (modal: z = Wᵀ ξ, ξ = V z, one coordinate per mode, a conjugate pair
//! once).

use super::basis::LeftBasis;
use super::{Modal, ModalController};
use crate::linear::tridiag::C64;
use crate::sim::closed_loop::ClosedLoop;
use crate::sim::signals::Inputs;

impl Modal {
    /// ξ from the simulation's state x.
    fn xi_from_x(&self, cl: &ClosedLoop, x: &[f64]) -> Vec<f64> {
        let np = cl.np();
        let nf = self.controller_states;
        let mut xi = vec![0.0; self.dim];
        match &self.controller {
            ModalController::Pfc { wf, .. } => {
                for r in 0..nf {
                    xi[r] = (0..nf).map(|c| wf[(c, r)] * x[np + c]).sum();
                }
            }
            ModalController::Pi { .. } => xi[0] = x[np],
            ModalController::None => {}
        }
        xi[nf..nf + np].copy_from_slice(&x[..np]);
        xi
    }

    /// Sets the modal coordinates.
    pub(super) fn set_z(&mut self, z: &[C64]) {
        self.z_re = z.iter().map(|c| c.re).collect();
        self.z_im = z.iter().map(|c| c.im).collect();
    }

    /// The modal coordinates w_jᵀ ξ of a state ξ.
    pub(super) fn project(&self, xi: &[f64]) -> Vec<C64> {
        let dim = self.dim;
        match &self.left {
            LeftBasis::Scaled { row, sinv } => {
                let y: Vec<f64> = xi.iter().zip(row).map(|(a, b)| a * b).collect();
                (0..self.modes())
                    .map(|j| {
                        self.right[j * dim..(j + 1) * dim].iter().zip(&y).map(|(a, b)| a * b).sum::<C64>() * sinv[j]
                    })
                    .collect()
            }
            LeftBasis::Full(w) => {
                (0..self.modes()).map(|j| w[j * dim..(j + 1) * dim].iter().zip(xi).map(|(a, b)| a * b).sum()).collect()
            }
        }
    }

    /// Entry i of the left eigenvector w_j.
    pub(super) fn w_at(&self, j: usize, i: usize) -> C64 {
        match &self.left {
            LeftBasis::Scaled { row, sinv } => self.right[j * self.dim + i] * row[i] * sinv[j],
            LeftBasis::Full(w) => w[j * self.dim + i],
        }
    }

    /// ξ = Σ_j wt_j Re(v_j z_j) from the modal coordinates.
    pub(super) fn reconstruct(&self) -> Vec<f64> {
        let mut xi = vec![0.0; self.dim];
        for j in 0..self.z_re.len() {
            let c = C64::new(self.z_re[j], self.z_im[j]) * self.weights[j];
            for (o, vv) in xi.iter_mut().zip(&self.right[j * self.dim..(j + 1) * self.dim]) {
                *o += (vv * c).re;
            }
        }
        xi
    }

    /// Takes the state x of the run (at the start of a segment or after Rodas4 steps).
    pub(crate) fn set_state(&mut self, cl: &ClosedLoop, inp: &Inputs, x: &[f64]) {
        let xi = self.xi_from_x(cl, x);
        self.set_z(&self.project(&xi));
        self.set_time_state(cl, inp, x);
    }

    /// The states besides z (y_r − r, k, the outputs, ψ and μ) from x; no step before to
    /// extrapolate from.
    fn set_time_state(&mut self, cl: &ClosedLoop, inp: &Inputs, x: &[f64]) {
        self.previous_step = None;
        if let ModalController::Pfc { .. } = self.controller {
            let np = cl.np();
            let nf = self.controller_states;
            self.yr_offset = x[np + nf] - inp.r;
            self.gain = x[np + nf + 1];
        }
        self.refresh_outputs(cl);
        self.mu_current = self.mismatch(self.gain) * self.w_current(inp);
    }

    /// The simulation's state x from the modal one (plant, controller; y_r = r + ya; k as it is).
    pub(crate) fn write_state(&self, cl: &ClosedLoop, inp: &Inputs, x: &mut [f64]) {
        let np = cl.np();
        let nf = self.controller_states;
        let xi = self.reconstruct();
        x[..np].copy_from_slice(&xi[nf..nf + np]);
        match &self.controller {
            ModalController::Pfc { vf, .. } => {
                for r in 0..nf {
                    x[np + r] = (0..nf).map(|c| vf[(r, c)] * xi[c]).sum();
                }
                x[np + nf] = inp.r + self.yr_offset;
                x[np + nf + 1] = self.gain;
            }
            ModalController::Pi { .. } => x[np] = xi[0],
            ModalController::None => {}
        }
    }
}
