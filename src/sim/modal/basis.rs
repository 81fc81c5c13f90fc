//! The decomposition: the closed loop's matrix T at the current gain and friction slope, its
//! eigenvalues paired into modes, the right eigenvectors (of a balanced similarity of T) and
//! the left ones scaled to the dual basis, the modal inputs and output rows, and the check
//! that the basis reproduces a state.

use super::inverse_iteration::{inverse_iteration, inverse_iterations_into};
use super::phi::{lagrange_coefficients, lagrange_integrals, leading_term_weight};
use super::{Modal, ModalController, NODES, ROW_CONTROLLER, ROW_LOAD, ROW_MOTOR};
use crate::linear::statespace::StateSpace;
use crate::linear::tridiag::{Tridiag, C64};
use crate::sim::closed_loop::{ClosedLoop, Controller};
use crate::sim::signals::Inputs;

/// Σ_i a_i b_i, without conjugation: the bilinear form wᵀv of a left and a right eigenvector.
pub(super) fn dot_no_conj(a: &[C64], b: &[C64]) -> C64 {
    a.iter().zip(b).fold(C64::new(0.0, 0.0), |s, (x, y)| s + x * y)
}

/// Why [`Modal::new`] made no decomposition.
#[derive(Debug, Clone)]
pub struct NoBasis {
    /// What made the decomposition fail.
    pub reason: String,
    /// The loop never has one (a PFC without a tridiagonal form): no point in trying again.
    /// Otherwise the failure belongs to this gain and friction slope (a nearly defective
    /// eigenvalue, say), and a later state may do.
    pub permanent: bool,
}

impl NoBasis {
    fn never(reason: String) -> Self {
        NoBasis { reason, permanent: true }
    }
    fn here(reason: String) -> Self {
        NoBasis { reason, permanent: false }
    }
}

/// How well the modal basis must reproduce a state (the probe of [`Modal::new`], relative):
/// a tenth of the local tolerance (the eigenvalues, and so the growth rates, come from the QL
/// whatever this is); never looser than 1e-6, which still catches a missing or doubled mode
/// (an error of order 1). The error a basis adds to a run can be many times its probe error,
/// hence a tenth of rtol rather than rtol itself; the error of a modal run against Rodas4 at
/// rtol 1e-10 is measured by `pfclab bench --methods`. With two inverse-iteration solves per
/// eigenvector the bases reproduce the probe to 1e-14 … 4e-13, and no decomposition of the
/// bundled scenarios is refused down to rtol 1e-8.
pub fn basis_tolerance(rtol: f64) -> f64 {
    (0.1 * rtol).clamp(1e-13, 1e-6)
}

/// |wᵀv| below this, relative to |v| |w|: the eigenvalue is (nearly) defective.
const DEFECTIVE: f64 = 1e-10;

/// A lower and upper off-diagonal pair counts as balanced (|lower| = |upper|) within this,
/// relative.
const BALANCED: f64 = 1e-12;

/// The left eigenvectors w_j, scaled to w_jᵀ v_j = 1.
pub(super) enum LeftBasis {
    /// w_j = diag(row) v_j · sinv_j: for a balanced T (|lower| = |upper| after the diagonal
    /// similarity D, the closed loops of λ-tracking and PI), where w'_j = S v'_j (S the
    /// signature), row = S D⁻² and sinv_j = 1 / (v'_jᵀ S v'_j); K × dim values not stored.
    Scaled { row: Vec<f64>, sinv: Vec<C64> },
    /// mode-major (K × dim), from their own inverse iterations
    Full(Vec<C64>),
}

/// A diagonal similarity D⁻¹ T D with |lower| = |upper| (the twists and the speeds have very
/// different scales): its eigenvectors are well conditioned.
struct Balancing {
    /// D
    scale: Vec<f64>,
    /// D⁻¹
    inv_scale: Vec<f64>,
    /// the lower off-diagonal of D⁻¹ T D
    lower: Vec<f64>,
    /// the upper off-diagonal of D⁻¹ T D
    upper: Vec<f64>,
    /// its row-sum norm (at least 1e-300)
    norm: f64,
    /// |lower| = |upper| everywhere: then Tᵀ = S T S for the signature S (S_{i+1} S_i = sign of
    /// lower·upper), so the left eigenvector is S v and costs nothing
    balanced: bool,
    /// S
    signature: Vec<f64>,
}

impl Balancing {
    fn of(t: &Tridiag) -> Self {
        let dim = t.dim();
        let off = dim.saturating_sub(1);
        let mut dsc = vec![1.0; dim];
        for i in 0..off {
            let (l, u) = (t.lower[i].abs(), t.upper[i].abs());
            dsc[i + 1] = if l > 0.0 && u > 0.0 { dsc[i] * (l / u).sqrt() } else { dsc[i] };
        }
        let sl: Vec<f64> = (0..off).map(|i| t.lower[i] * dsc[i] / dsc[i + 1]).collect();
        let su: Vec<f64> = (0..off).map(|i| t.upper[i] * dsc[i + 1] / dsc[i]).collect();
        let norm = (0..dim)
            .map(|i| {
                t.diag[i].abs()
                    + if i > 0 { sl[i - 1].abs() } else { 0.0 }
                    + if i + 1 < dim { su[i].abs() } else { 0.0 }
            })
            .fold(0.0, f64::max)
            .max(1e-300);
        let balanced = (0..off).all(|i| sl[i] != 0.0 && (sl[i].abs() - su[i].abs()).abs() <= BALANCED * sl[i].abs());
        let mut signature = vec![1.0; dim];
        for i in 0..off {
            signature[i + 1] = signature[i] * (sl[i] * su[i]).signum();
        }
        let inv_scale = dsc.iter().map(|d| 1.0 / d).collect();
        Balancing { scale: dsc, inv_scale, lower: sl, upper: su, norm, balanced, signature }
    }
}

/// The closed loop's matrix in ξ (the controller's states, then the shaft's) with the gain
/// of the state `x` frozen, without the friction slope; the controller as the modal loop
/// holds it and its number of states.
fn loop_matrix(cl: &ClosedLoop, x: &[f64]) -> Result<(ModalController, usize, Tridiag), NoBasis> {
    let b0 = cl.shaft.bu0;
    match &cl.controller {
        Controller::Pfc { f, sign, lambda, .. } => pfc_loop_matrix(cl, f, *sign, *lambda, x),
        Controller::Pi { kp, ti } => {
            let mut diag = vec![0.0];
            diag.extend_from_slice(&cl.plant.diag);
            diag[1] -= b0 * kp;
            let mut lower = vec![b0 * kp / ti];
            let mut upper = vec![-1.0];
            lower.extend_from_slice(&cl.plant.lower);
            upper.extend_from_slice(&cl.plant.upper);
            Ok((ModalController::Pi { kp: *kp, ti: *ti }, 1, Tridiag { lower, diag, upper }))
        }
        Controller::None => Ok((ModalController::None, 0, cl.plant.clone())),
    }
}

/// [`loop_matrix`] of PFC F (in its tridiagonal form) with the shaft (10)-(11), u = κ w at
/// the gain k of `x` (25)-(26).
fn pfc_loop_matrix(
    cl: &ClosedLoop,
    f: &StateSpace,
    sign: f64,
    lambda: f64,
    x: &[f64],
) -> Result<(ModalController, usize, Tridiag), NoBasis> {
    let b0 = cl.shaft.bu0;
    let (tf, vf, wf) = f.tridiagonal_form_with_basis().map_err(|e| NoBasis::never(e.to_string()))?;
    let nf = f.order();
    if nf == 0 {
        return Err(NoBasis::never("F has no states".into()));
    }
    let k = x[cl.np() + nf + 1];
    let den = 1.0 + sign * k * f.d;
    if !(den.abs() > 1e-12) {
        return Err(NoBasis::here(format!("1 + sign·k·d = {den:e}")));
    }
    let kappa = sign * k / den;
    let beta1 = tf.h.abs().sqrt();
    let cscale = tf.h.signum() * beta1;
    let mut diag = tf.t.diag.clone();
    diag[nf - 1] -= kappa * tf.h;
    diag.extend_from_slice(&cl.plant.diag);
    diag[nf] -= b0 * kappa;
    let mut lower = tf.t.lower.clone();
    let mut upper = tf.t.upper.clone();
    lower.push(-b0 * kappa * cscale);
    upper.push(-beta1 * kappa);
    lower.extend_from_slice(&cl.plant.lower);
    upper.extend_from_slice(&cl.plant.upper);
    let controller = ModalController::Pfc { kappa, sign, d: f.d, cscale, lambda, vf, wf };
    Ok((controller, nf, Tridiag { lower, diag, upper }))
}

/// The eigenvalues of T as modes: one of each conjugate pair (weight 2) and the real ones
/// (weight 1); an error unless the weights count T's dimension.
fn paired_eigenvalues(t: &Tridiag) -> Result<(Vec<C64>, Vec<f64>), NoBasis> {
    let dim = t.dim();
    let eig = t.eigenvalues().map_err(|e| NoBasis::here(e.to_string()))?;
    let mut lam = Vec::new();
    let mut wt = Vec::new();
    for &e in &eig {
        if e.im > 0.0 {
            lam.push(e);
            wt.push(2.0);
        } else if e.im == 0.0 {
            lam.push(e);
            wt.push(1.0);
        }
    }
    let count: f64 = wt.iter().sum();
    if count as usize != dim {
        return Err(NoBasis::here(format!("{count} eigenvalues paired for {dim} states")));
    }
    Ok((lam, wt))
}

/// 1 / (w'ᵀ v'), unless the eigenvalue `lam` is (nearly) defective (|w'ᵀ v'| small against
/// |v'| = `vn` times |w'| = `wn`).
fn dual_scale(s: C64, vn: f64, wn: f64, lam: C64) -> Result<C64, NoBasis> {
    if s.norm() > DEFECTIVE * vn * wn {
        Ok(s.inv())
    } else {
        Err(NoBasis::here(format!("eigenvalue {lam} is (nearly) defective: |wᵀv| = {:e}", s.norm() / (vn * wn))))
    }
}

/// max_i |x_i|, as √(max_i |x_i|²): no hypot per element.
fn max_abs(x: &[C64]) -> f64 {
    x.iter().fold(0.0f64, |a, x| a.max(x.norm_sqr())).sqrt()
}

/// The right eigenvectors of T (mode-major, K × dim) and the left ones scaled to the dual
/// basis: those of the balanced D⁻¹ T D, then v = D v' and w = D⁻¹ w' / (w'ᵀ v')
/// (= S D⁻² v / (w'ᵀ v') when balanced).
fn eigenbasis(t: &Tridiag, bal: &Balancing, lam: &[C64]) -> Result<(Vec<C64>, LeftBasis), NoBasis> {
    let dim = t.dim();
    let modes = lam.len();
    // the right eigenvectors v' of D⁻¹ T D straight into their place, then v = D v' there
    let mut v = vec![C64::new(0.0, 0.0); modes * dim];
    inverse_iterations_into(&bal.lower, &t.diag, &bal.upper, lam, bal.norm, &mut v)
        .map_err(|j| NoBasis::here(format!("no right eigenvector for {}", lam[j])))?;
    let mut left = if bal.balanced {
        let row = (0..dim).map(|i| bal.signature[i] * bal.inv_scale[i] * bal.inv_scale[i]).collect();
        LeftBasis::Scaled { row, sinv: Vec::with_capacity(modes) }
    } else {
        LeftBasis::Full(Vec::with_capacity(modes * dim))
    };
    for (j, &l) in lam.iter().enumerate() {
        let vr = &mut v[j * dim..(j + 1) * dim];
        let vn = max_abs(vr);
        match &mut left {
            // w' = S v', so |w'| = |v'|
            LeftBasis::Scaled { sinv, .. } => {
                let s = vr.iter().zip(&bal.signature).fold(C64::new(0.0, 0.0), |a, (x, g)| a + (x * *g) * x);
                sinv.push(dual_scale(s, vn, vn, l)?)
            }
            LeftBasis::Full(w) => {
                let wl = inverse_iteration(&bal.upper, &t.diag, &bal.lower, l, bal.norm)
                    .ok_or_else(|| NoBasis::here(format!("no left eigenvector for {l}")))?;
                let si = dual_scale(dot_no_conj(&wl, vr), vn, max_abs(&wl), l)?;
                w.extend(wl.iter().zip(&bal.inv_scale).map(|(x, di)| x * (si * *di)));
            }
        }
        for (x, d) in vr.iter_mut().zip(&bal.scale) {
            *x *= *d;
        }
    }
    Ok((v, left))
}

impl Modal {
    /// The decomposition of `cl` at the state `x` (gain k from x, friction slope at ω_L(x)),
    /// with `x` projected onto it. An error if the loop has no usable modal basis here (a PFC
    /// without a tridiagonal form, a defective eigenvalue, an eigenbasis that reproduces a
    /// state to worse than `basis_tol`, relative): the caller then goes on with Rodas4.
    pub fn new(cl: &ClosedLoop, inp: &Inputs, x: &[f64], basis_tol: f64) -> Result<Modal, NoBasis> {
        let s_ref = cl.friction.slope(x[cl.idx_load()]);
        let (controller, nf, mut t) = loop_matrix(cl, x)?;
        let load = nf + cl.idx_load();
        // the friction (4) at the load end, linearized at s_ref
        t.diag[load] -= cl.shaft.bl * s_ref;
        let clock = std::time::Instant::now();
        let (eigenvalues, weights) = paired_eigenvalues(&t)?;
        let ms_eigenvalues = clock.elapsed().as_secs_f64() * 1e3;
        let bal = Balancing::of(&t);
        let (right, left) = eigenbasis(&t, &bal, &eigenvalues)?;
        let lagrange = lagrange_coefficients();
        let mut me = Modal {
            controller,
            controller_states: nf,
            dim: t.dim(),
            intervals: cl.shaft.n,
            b_load: cl.shaft.bl,
            s_ref,
            eigenvalues,
            weights,
            right,
            left,
            input_u: vec![],
            input_uhat: vec![],
            input_d1: vec![],
            input_d2: vec![],
            output_rows: [vec![], vec![], vec![]],
            stage_quadrature: std::array::from_fn(|s| lagrange_integrals(&lagrange, NODES[s])),
            speed_bounds: vec![],
            field_rows_cache: std::cell::OnceCell::new(),
            lagrange,
            error_weight: leading_term_weight(),
            coefficients: Vec::new(),
            coefficients_next: 0,
            z_re: vec![],
            z_im: vec![],
            yr_offset: 0.0,
            psi_current: 0.0,
            gain: 0.0,
            mu_current: 0.0,
            rows_current: [0.0; 3],
            coefficient_builds: 0,
            samples: Vec::new(),
            previous_step: None,
        };
        me.set_modal_inputs(cl.shaft.bu0, load);
        let ms_eigenvectors = clock.elapsed().as_secs_f64() * 1e3 - ms_eigenvalues;
        tracing::debug!(
            ms_eigenvalues = %format_args!("{ms_eigenvalues:.2}"),
            ms_eigenvectors = %format_args!("{ms_eigenvectors:.2}"),
            modes = me.modes(),
            "eigenvalues and eigenvectors"
        );
        me.check_basis(&bal.scale, basis_tol)?;
        me.set_state(cl, inp, x);
        Ok(me)
    }

    /// The modal inputs (wᵀ b for u, û, τ_d1, τ_d2), the output rows (wt · row of V at ω₀, ω_L
    /// and the controller row) and the node speed bounds, per mode; `load` is ω_L's index in ξ.
    fn set_modal_inputs(&mut self, b0: f64, load: usize) {
        let (nf, dim, bl) = (self.controller_states, self.dim, self.b_load);
        let motor = nf;
        // the input directions in ξ (two entries each)
        let bu: [(usize, f64); 2] = match &self.controller {
            ModalController::Pfc { kappa, cscale, .. } => [(nf - 1, kappa * cscale.abs()), (motor, b0 * kappa)],
            ModalController::Pi { kp, .. } => [(0, 1.0), (motor, b0 * kp)],
            ModalController::None => [(0, 0.0), (0, 0.0)],
        };
        let row_controller = if nf > 0 { nf - 1 } else { motor };
        for j in 0..self.modes() {
            self.input_u.push(bu.iter().map(|&(i, b)| self.w_at(j, i) * b).sum());
            self.input_uhat.push(match &self.controller {
                ModalController::Pfc { cscale, .. } => self.w_at(j, nf - 1) * cscale.abs() + self.w_at(j, motor) * b0,
                _ => C64::new(0.0, 0.0),
            });
            self.input_d1.push(self.w_at(j, motor) * b0);
            self.input_d2.push(self.w_at(j, load) * bl);
            let vj = &self.right[j * dim..(j + 1) * dim];
            let wt = self.weights[j];
            self.output_rows[ROW_MOTOR].push(vj[motor] * wt);
            self.output_rows[ROW_LOAD].push(vj[load] * wt);
            self.output_rows[ROW_CONTROLLER].push(if nf > 0 { vj[row_controller] * wt } else { C64::new(0.0, 0.0) });
            let mut mx = 0.0f64;
            for i in 0..=self.intervals {
                mx = mx.max(vj[nf + 2 * i].norm_sqr());
            }
            self.speed_bounds.push(mx.sqrt() * wt);
        }
    }

    /// The projection must reproduce a state: checks that no mode is missing or doubled (the
    /// probe is relative to the balancing's `scale`, to `basis_tol`).
    fn check_basis(&mut self, scale: &[f64], basis_tol: f64) -> Result<(), NoBasis> {
        let probe: Vec<f64> = (0..self.dim).map(|i| (0.7 * i as f64 + 0.3).sin() * scale[i]).collect();
        self.set_z(&self.project(&probe));
        let back = self.reconstruct();
        let e = probe.iter().zip(&back).zip(scale).fold(0.0f64, |a, ((p, q), d)| a.max((p - q).abs() / d));
        tracing::debug!(probe_error = %format_args!("{e:.3e}"), allowed = basis_tol, "the basis reproduces a probe state");
        if !(e <= basis_tol) {
            return Err(NoBasis::here(format!(
                "the modal basis reproduces a probe state to {e:e} only (allowed: {basis_tol:e})"
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The left eigenvectors of a balanced loop, kept as a row scale (w_j = S D⁻² v_j / s_j,
    /// [`LeftBasis::Scaled`]), are the dual basis of the right ones: w_jᵀ v_k = δ_jk over the
    /// modes kept (scenario 1's λ-tracking loop at n = 20, k = 8 000), and a state projected
    /// onto them comes back.
    #[test]
    fn the_scaled_left_eigenvectors_are_the_dual_basis() {
        let (sc, _, cl) = super::super::tests::scenario1_loop(20);
        let mut x = cl.initial_state(1.0);
        x[cl.gain_index().unwrap()] = 8000.0;
        let inp = crate::sim::signals::Signals::new(&sc, sc.sim.t_end).at(0.0);
        let m = Modal::new(&cl, &inp, &x, 1e-9).unwrap();
        assert!(matches!(m.left, LeftBasis::Scaled { .. }), "scenario 1's loop is balanced");
        let (modes, dim) = (m.modes(), m.dim);
        let mut worst = 0.0f64;
        for j in 0..modes {
            for k in 0..modes {
                let p: C64 = (0..dim).map(|i| m.w_at(j, i) * m.right[k * dim + i]).sum();
                worst = worst.max((p - if j == k { 1.0 } else { 0.0 }).norm());
            }
        }
        assert!(worst < 1e-9, "max |w_jᵀ v_k − δ_jk| = {worst:e}");
        let xi: Vec<f64> = (0..dim).map(|i| (0.3 * i as f64).cos()).collect();
        let mut back = Modal::new(&cl, &inp, &x, 1e-9).unwrap();
        back.set_z(&back.project(&xi));
        let e = back.reconstruct().iter().zip(&xi).fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        assert!(e < 1e-10, "the state comes back to {e:e}");
    }
}
