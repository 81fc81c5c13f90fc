//! The closed loop of §5 and §3.2: the nonlinear plant (8) with friction (4) in the velocity
//! realization, and either PFC + λ-tracking (25)-(28) or PI (16), or no controller.
//!
//! State: plant (2n+1, interleaved ω₀, θ₀, …, ω_n), then the controller's states:
//! PFC: x_F (F(s) in controllable canonical form), x_p (W_p of (28)), k (27); PI: x_I.

// Index loops over parallel arrays (modes, stages, rows) read like the formulas they
// implement; iterator chains over three or four of them would not.
#![allow(clippy::needless_range_loop)]

use super::signals::Inputs;
use crate::linear::statespace::StateSpace;
use crate::linear::tridiag::Tridiag;
use crate::model::friction::Friction;
use crate::model::shaft::Shaft;
use nalgebra::DMatrix;

pub use super::wsolve::{JacParts, WSolver};

/// The controller of a run.
#[derive(Debug, Clone)]
pub enum Controller {
    /// PFC F(s) + λ-tracking: u = sign·k(t)·e, e = y_r − ỹ (25)-(26), k̇ of (27).
    /// `band`: the highest frequency of the reduced model F was designed on [rad/s] (the
    /// largest |pole| of P_r), to tell spillover from an in-band instability.
    Pfc { f: StateSpace, sign: f64, lambda: f64, xi: f64, k0: f64, band: f64 },
    /// PI (16): u = k_P (e + x_I / T_I), ẋ_I = e, e = r − y.
    Pi { kp: f64, ti: f64 },
    /// u = 0.
    None,
}

impl Controller {
    /// Number of controller states.
    pub fn dim(&self) -> usize {
        match self {
            Controller::Pfc { f, .. } => f.order() + 2,
            Controller::Pi { .. } => 1,
            Controller::None => 0,
        }
    }
}

/// Loop signals at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopOutputs {
    /// Motor torque u [N m].
    pub u: f64,
    /// Tracking error e [rad/s] ((25) for PFC, r − y for PI).
    pub e: f64,
    /// Augmented output ỹ = y + y_F [rad/s] (y for PI).
    pub ytilde: f64,
    /// Precompensated reference y_r [rad/s] (r for PI).
    pub yr: f64,
    /// Adaptive gain k [N m s/rad] (k_P for PI).
    pub k: f64,
}

/// The closed loop.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    pub shaft: Shaft,
    /// Linear part of the plant (friction excluded), tridiagonal.
    pub plant: Tridiag,
    pub friction: Friction,
    pub controller: Controller,
}

impl ClosedLoop {
    /// Builds the loop for a plant (which may be a variation of the design's plant).
    pub fn new(shaft: Shaft, friction: Friction, controller: Controller) -> Self {
        let plant = shaft.velocity_matrix(None);
        Self { shaft, plant, friction, controller }
    }

    /// Plant states.
    pub fn np(&self) -> usize {
        self.plant.dim()
    }

    /// All states.
    pub fn dim(&self) -> usize {
        self.np() + self.controller.dim()
    }

    /// Index of ω_L.
    pub fn idx_load(&self) -> usize {
        Shaft::idx_omega(self.shaft.n)
    }

    /// Absolute-tolerance weights per state, so that `atol` means rad/s for every state:
    /// a twist θ counts with its equivalent speed θ·c/h, where c/h = √(G/(ρh²)) = √`shaft.c` is
    /// the interval's natural frequency (c = √(G/ρ) the shear wave speed); a PFC state counts
    /// with its contribution to y_F, y_r and k as they are.
    pub(crate) fn atol_weights(&self) -> Vec<f64> {
        let np = self.np();
        let mut w = vec![1.0; self.dim()];
        let wave = (self.shaft.c).sqrt(); // √(G/(ρh²)) = c/h [1/s]
        for i in 0..self.shaft.n {
            w[Shaft::idx_theta(i)] = 1.0 / wave;
        }
        if let Controller::Pfc { f, .. } = &self.controller {
            let cmax = f.c.iter().fold(0.0f64, |a, c| a.max(c.abs())).max(1e-300);
            for j in 0..f.order() {
                w[np + j] = 1.0 / cmax;
            }
        }
        w
    }

    /// Index of the adaptive gain k, whose law (27) makes it non-decreasing.
    pub(crate) fn gain_index(&self) -> Option<usize> {
        match &self.controller {
            Controller::Pfc { f, .. } => Some(self.np() + f.order() + 1),
            _ => None,
        }
    }

    /// The initial state: shaft at `speed`, controller at rest, k(0) = k0.
    pub fn initial_state(&self, speed: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.dim()];
        for i in 0..=self.shaft.n {
            x[Shaft::idx_omega(i)] = speed;
        }
        if let Controller::Pfc { f, k0, .. } = &self.controller {
            let nf = f.order();
            x[self.np() + nf] = speed; // W_p starts at the initial speed
            x[self.np() + nf + 1] = *k0;
        }
        x
    }

    /// Loop outputs (u, e, ỹ, y_r, k) from the state; O(1) in n.
    pub fn outputs(&self, inp: &Inputs, x: &[f64]) -> LoopOutputs {
        let np = self.np();
        let y = x[0] + inp.noise;
        match &self.controller {
            Controller::Pfc { f, sign, .. } => {
                let nf = f.order();
                let xf = &x[np..np + nf];
                let yr = x[np + nf];
                let k = x[np + nf + 1];
                let cf: f64 = xf.iter().zip(f.c.iter()).map(|(a, b)| a * b).sum();
                let w = yr - y - cf;
                let den = 1.0 + sign * k * f.d;
                let e = w / den;
                let u = sign * k * e;
                LoopOutputs { u, e, ytilde: y + cf + f.d * u, yr, k }
            }
            Controller::Pi { kp, ti } => {
                let e = inp.r - y;
                LoopOutputs { u: kp * (e + x[np] / ti), e, ytilde: y, yr: inp.r, k: *kp }
            }
            Controller::None => LoopOutputs { u: 0.0, e: inp.r - y, ytilde: y, yr: inp.r, k: 0.0 },
        }
    }

    /// Right-hand side ẋ = f(x) on a segment with constant inputs. O(n).
    pub fn rhs(&self, inp: &Inputs, x: &[f64], dx: &mut [f64]) -> LoopOutputs {
        let np = self.np();
        self.plant.matvec(&x[..np], &mut dx[..np]);
        let out = self.outputs(inp, x);
        let il = self.idx_load();
        let tau_fr = self.friction.torque(x[il]);
        dx[0] += self.shaft.bu0 * (out.u + inp.tau_d1);
        dx[il] += self.shaft.bl * (inp.tau_d2 - tau_fr);
        match &self.controller {
            Controller::Pfc { f, lambda, xi, .. } => {
                let nf = f.order();
                let (xs, dxs) = (&x[np..], &mut dx[np..]);
                for i in 0..nf {
                    let mut s = f.b[i] * out.u;
                    for j in 0..nf {
                        s += f.a[(i, j)] * xs[j];
                    }
                    dxs[i] = s;
                }
                dxs[nf] = (inp.r - xs[nf]) / inp.tp;
                let m = (out.e.abs() - lambda).max(0.0);
                dxs[nf + 1] = xi * m * m;
            }
            Controller::Pi { .. } => dx[np] = out.e,
            Controller::None => {}
        }
        out
    }

    /// The Jacobian ∂f/∂x in its structured pieces.
    pub fn jacobian(&self, inp: &Inputs, x: &[f64]) -> JacParts {
        let mut jp = self.jacobian_workspace();
        self.jacobian_into(inp, x, &mut jp);
        jp
    }

    /// A Jacobian buffer for [`Self::jacobian_into`].
    pub(crate) fn jacobian_workspace(&self) -> JacParts {
        let m = self.controller.dim();
        JacParts { tri: self.plant.clone(), u_c: vec![0.0; m], g_w0: vec![0.0; m], g_c: DMatrix::zeros(m, m) }
    }

    /// The Jacobian into a buffer from [`Self::jacobian_workspace`], without allocating:
    /// only the entries that depend on the state are rewritten.
    pub(crate) fn jacobian_into(&self, inp: &Inputs, x: &[f64], jp: &mut JacParts) {
        let il = self.idx_load();
        let JacParts { tri, u_c, g_w0, g_c } = jp;
        tri.diag[0] = self.plant.diag[0];
        tri.diag[il] = self.plant.diag[il] - self.shaft.bl * self.friction.slope(x[il]);
        let b0 = self.shaft.bu0;
        match &self.controller {
            Controller::Pfc { f, sign, lambda, xi, .. } => {
                let nf = f.order();
                let o = self.outputs(inp, x);
                let k = o.k;
                let den = 1.0 + sign * k * f.d;
                let w = o.e * den;
                // ∂e/∂(ω₀, x_F, x_p, k); ∂e/∂x_F[j] = −c_j/den
                let de_w0 = -1.0 / den;
                let de_xp = 1.0 / den;
                let de_k = -w * sign * f.d / (den * den);
                let du_w0 = sign * k * de_w0;
                let du_k = sign * w / (den * den);
                tri.diag[0] += b0 * du_w0;
                for j in 0..nf {
                    u_c[j] = sign * k * (-f.c[j] / den);
                }
                u_c[nf] = sign * k * de_xp;
                u_c[nf + 1] = du_k;
                for i in 0..nf {
                    g_w0[i] = f.b[i] * du_w0;
                    for j in 0..nf {
                        g_c[(i, j)] = f.a[(i, j)] + f.b[i] * u_c[j];
                    }
                    g_c[(i, nf)] = f.b[i] * u_c[nf];
                    g_c[(i, nf + 1)] = f.b[i] * u_c[nf + 1];
                }
                g_c[(nf, nf)] = -1.0 / inp.tp;
                let mm = (o.e.abs() - lambda).max(0.0);
                let dk_de = 2.0 * xi * mm * o.e.signum();
                g_w0[nf + 1] = dk_de * de_w0;
                for j in 0..nf {
                    g_c[(nf + 1, j)] = dk_de * (-f.c[j] / den);
                }
                g_c[(nf + 1, nf)] = dk_de * de_xp;
                g_c[(nf + 1, nf + 1)] = dk_de * de_k;
            }
            Controller::Pi { kp, ti } => {
                tri.diag[0] -= b0 * kp;
                u_c[0] = kp / ti;
                g_w0[0] = -1.0;
            }
            Controller::None => {}
        }
    }

    /// Dense Jacobian (for tests of the structured one).
    pub fn jacobian_dense(&self, inp: &Inputs, x: &[f64]) -> DMatrix<f64> {
        let jp = self.jacobian(inp, x);
        let np = self.np();
        let n = self.dim();
        let mut j = DMatrix::zeros(n, n);
        j.view_mut((0, 0), (np, np)).copy_from(&jp.tri.to_dense());
        for c in 0..self.controller.dim() {
            j[(0, np + c)] = self.shaft.bu0 * jp.u_c[c];
            j[(np + c, 0)] = jp.g_w0[c];
            for d in 0..self.controller.dim() {
                j[(np + c, np + d)] = jp.g_c[(c, d)];
            }
        }
        j
    }
}
