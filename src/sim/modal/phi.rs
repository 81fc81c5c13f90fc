//! The φ-functions of exponential integration and the Lagrange basis of the step's
//! collocation polynomials at the Lobatto points [`NODES`]: what turns a polynomial input
//! into its exact response ∫₀^τ e^{λ(τ−σ)} p(σ) dσ.

use super::{NODES, STAGES};
use crate::linear::tridiag::C64;

/// Terms of the Taylor series of φ_STAGES for |z| < 1 (the rest is below rounding).
const PHI_SERIES_TERMS: usize = 20;

/// Midpoint-rule intervals of the integral in [`leading_term_weight`].
const WEIGHT_INTERVALS: usize = 2000;

/// k! as a float.
pub(super) fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

/// φ_0(z) … φ_STAGES(z), φ_k(z) = Σ_j z^j / (j + k)!: the Taylor series for small |z| (no
/// cancellation), the recurrence φ_{k+1} = (φ_k − 1/k!) / z otherwise.
pub(super) fn phi_functions(z: C64) -> [C64; STAGES + 1] {
    let mut out = [C64::new(0.0, 0.0); STAGES + 1];
    if z.norm_sqr() < 1.0 {
        // φ_S = Σ_j z^j / (j + S)!, then φ_k = z φ_{k+1} + 1/k! downwards (stable for |z| < 1:
        // each step multiplies the error by |z|)
        let mut term = C64::new(1.0 / factorial(STAGES), 0.0);
        let mut sum = term;
        for j in 1..PHI_SERIES_TERMS {
            term = term * z / (j + STAGES) as f64;
            sum += term;
        }
        out[STAGES] = sum;
        for k in (0..STAGES).rev() {
            out[k] = z * out[k + 1] + 1.0 / factorial(k);
        }
    } else {
        out[0] = z.exp();
        for k in 0..STAGES {
            out[k + 1] = (out[k] - 1.0 / factorial(k)) / z;
        }
    }
    out
}

/// One mode's response at τ inside a step of length h.
#[derive(Debug, Clone, Copy)]
pub(super) struct ModeResponse {
    /// P_i(λ, τ): the response to the i-th Lagrange basis polynomial of the step
    pub(super) lagrange: [C64; STAGES],
    /// e^{λτ}: the free response
    pub(super) exp: C64,
    /// τ φ₁(λτ): the response to a constant input
    pub(super) tau_phi1: C64,
    /// ∫₀^τ e^{λ(τ−σ)} e^{μσ} dσ: the response to the precompensator's decay (28), μ = −1/T_p
    pub(super) exp_input: C64,
}

/// The response of mode λ at τ inside a step of length h, with the precompensator's rate
/// `mu` = −1/T_p: P_i(λ, τ) = Σ_q L\[i\][q] (τ/h)^q τ q! φ_{q+1}(λτ) (`l` the Lagrange basis of
/// [`lagrange_coefficients`]), e^{λτ}, τ φ₁(λτ) and [`exponential_input_response`].
pub(super) fn mode_response(l: &[[f64; STAGES]; STAGES], lam: C64, mu: f64, tau: f64, h: f64) -> ModeResponse {
    let ph = phi_functions(lam * tau);
    let mut m = [C64::new(0.0, 0.0); STAGES];
    let mut r = 1.0;
    for (q, mq) in m.iter_mut().enumerate() {
        *mq = ph[q + 1] * (r * tau * factorial(q));
        r *= tau / h;
    }
    let mut p = [C64::new(0.0, 0.0); STAGES];
    for i in 0..STAGES {
        p[i] = (0..STAGES).map(|q| m[q] * l[i][q]).sum();
    }
    ModeResponse { lagrange: p, exp: ph[0], tau_phi1: ph[1] * tau, exp_input: exponential_input_response(lam, mu, tau) }
}

/// ∫₀^τ e^{λ(τ−σ)} e^{μσ} dσ.
fn exponential_input_response(lam: C64, mu: f64, tau: f64) -> C64 {
    let d = (C64::new(mu, 0.0) - lam) * tau;
    if d.norm() < 1.0 {
        (lam * tau).exp() * tau * phi_functions(d)[1]
    } else {
        (C64::new(mu * tau, 0.0).exp() - (lam * tau).exp()) / (C64::new(mu, 0.0) - lam)
    }
}

/// The Lagrange basis at [`NODES`] in monomials, lowest power first:
/// ℓ_i(x) = Π_{j≠i} (x − c_j)/(c_i − c_j) = Σ_q l\[i\][q] x^q.
pub(super) fn lagrange_coefficients() -> [[f64; STAGES]; STAGES] {
    let mut l = [[0.0; STAGES]; STAGES];
    for (i, li) in l.iter_mut().enumerate() {
        let mut p = vec![1.0];
        let mut scale = 1.0;
        for (j, &cj) in NODES.iter().enumerate() {
            if j == i {
                continue;
            }
            let mut q = vec![0.0; p.len() + 1];
            for (k, &a) in p.iter().enumerate() {
                q[k + 1] += a;
                q[k] -= cj * a;
            }
            p = q;
            scale *= NODES[i] - cj;
        }
        for k in 0..STAGES {
            li[k] = p[k] / scale;
        }
    }
    l
}

/// ∫₀^θ ℓ_j for every j (`l` from [`lagrange_coefficients`]): at θ = c_s the row s of the
/// Lobatto IIIA quadrature.
pub(super) fn lagrange_integrals(l: &[[f64; STAGES]; STAGES], theta: f64) -> [f64; STAGES] {
    std::array::from_fn(|j| (0..STAGES).map(|q| l[j][q] * theta.powi(q as i32 + 1) / (q + 1) as f64).sum())
}

/// ℓ(x) from its monomial coefficients (Horner).
pub(super) fn lagrange_value(coefficients: &[f64; STAGES], x: f64) -> f64 {
    coefficients.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

/// ∫₀¹ |Π_{i<STAGES−1} (x − c_i)| dx (midpoint rule): the weight of the interpolant's leading
/// coefficient in the error estimate.
pub(super) fn leading_term_weight() -> f64 {
    let mut acc = 0.0;
    for q in 0..WEIGHT_INTERVALS {
        let xq = (q as f64 + 0.5) / WEIGHT_INTERVALS as f64;
        acc += NODES[..STAGES - 1].iter().map(|c| xq - c).product::<f64>().abs();
    }
    acc / WEIGHT_INTERVALS as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// φ_k(z) = Σ_j z^j / (j + k)! by a long series (no cancellation, any |z| here).
    fn phi_series(z: C64, k: usize) -> C64 {
        let mut term = C64::new(1.0 / factorial(k), 0.0);
        let mut sum = term;
        for j in 1..80 {
            term = term * z / (j + k) as f64;
            sum += term;
        }
        sum
    }

    #[test]
    fn phi_functions_match_their_series_on_both_branches() {
        // inside |z| < 1 (downward recurrence) and outside (upward), including near the switch
        for &(re, im) in &[(0.3, 0.0), (-0.7, 0.5), (0.0, 0.999), (0.0, 1.001), (-1.5, 2.0), (-3.0, 0.1), (0.9, -0.4)] {
            let z = C64::new(re, im);
            let p = phi_functions(z);
            for k in 0..=STAGES {
                let want = phi_series(z, k);
                let err = (p[k] - want).norm() / want.norm();
                assert!(err < 1e-12, "φ_{k}({z}) = {} vs {want}: relative error {err:e}", p[k]);
            }
        }
    }
}
