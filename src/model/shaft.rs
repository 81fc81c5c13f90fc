//! The elastic shaft by the method of lines (§2.2): PDE (1) with the boundary conditions
//! (2)-(3), central differences (5)-(6) on n intervals, giving (7)-(9).
//!
//! Two realizations of the same dynamics are provided:
//! - the paper's (8)-(11) with states x = [φ₀…φ_L, ω₀…ω_L] (dense A, B, C built only on
//!   request, for analyses and checks that need them);
//! - the *velocity realization* with the twists θ_i = φ_{i+1} − φ_i instead of the angles,
//!   interleaved as ω₀, θ₀, ω₁, θ₁, …, θ_{n−1}, ω_n. It leaves out exactly the rigid-body
//!   angle mode at s = 0 that y = φ̇₀ cannot see ([the angle mode](crate::model::choices#the-angle-mode)), and its state matrix is
//!   tridiagonal, so solves are O(n) and eigenvalues O(n) ([`crate::linear::periodic`]; O(n²)
//!   by the QL otherwise). Simulation uses it too: error
//!   control then acts on the twist (what the torque depends on), not on φ, which grows.

use super::params::{MotorDamping, PlantParams};
use crate::error::Result;
use crate::linear::statespace::StateSpace;
use crate::linear::tridiag::{Tridiag, C64};
use nalgebra::{DMatrix, DVector};

/// The discretized shaft: grid, coefficients of (7).
#[derive(Debug, Clone, PartialEq)]
pub struct Shaft {
    /// Grid intervals n (n + 1 nodes).
    pub n: usize,
    /// Grid spacing h = L / n \[m\].
    pub h: f64,
    /// G / (ρ h²) [1/s²], the factor of S.
    pub c: f64,
    /// b₁ = ρhI / (ρhI + 2 J₁).
    pub b1: f64,
    /// b₂ = ρhI / (ρhI + 2 J₂).
    pub b2: f64,
    /// d₁, in the paper's or the derived form ([the d1 form](crate::model::choices#the-d1-form)).
    pub d1: f64,
    /// γ / (ρ I) [1/s], the factor of R.
    pub r0: f64,
    /// B_u\[0\] = 2 b₁ / (ρ h I) [1/(kg m²)].
    pub bu0: f64,
    /// 2 b₂ / (ρ h I) [1/(kg m²)]; B_fr\[n\] = −this.
    pub bl: f64,
    /// R₀₀ = −γ/(ρI) d₁ [1/s], written without dividing by γ (valid for γ = 0).
    pub r_motor: f64,
    /// Spring stiffness of one interval G I / h [N m/rad].
    pub spring: f64,
    /// Inertia of node i [kg m²]: J₁ + ρhI/2, ρhI, …, ρhI, J₂ + ρhI/2.
    pub node_inertia_end: [f64; 2],
    /// ρ h I [kg m²].
    pub node_inertia_inner: f64,
    /// γ h: damping torque coefficient of an inner node [N m s]; half of it at the ends.
    pub gamma_h: f64,
}

impl Shaft {
    /// Builds the discretization from the plant parameters.
    pub fn new(p: &PlantParams) -> Self {
        let n = p.n;
        let h = p.l / n as f64;
        let rhi = p.rho * h * p.i;
        let b1 = rhi / (rhi + 2.0 * p.j1);
        let b2 = rhi / (rhi + 2.0 * p.j2);
        let r0 = p.gamma / (p.rho * p.i);
        // R00 = -(γ/(ρI)) d1 with d1 = b1 (X/γ + 1): = -b1 γ/(ρI) - b1 X/(ρI)
        let (d1, r_motor) = match p.motor_damping {
            // d1 = b1 (2 ρ β h / (γ G) + 1)
            MotorDamping::Paper => {
                let x = 2.0 * p.rho * p.beta * h / p.g; // = γ (d1/b1 − 1)
                (if p.gamma > 0.0 { b1 * (x / p.gamma + 1.0) } else { f64::INFINITY }, -b1 * (r0 + x / (p.rho * p.i)))
            }
            // d1 = b1 (2 β / (γ h) + 1)
            MotorDamping::Derived => {
                let x = 2.0 * p.beta / h;
                (if p.gamma > 0.0 { b1 * (x / p.gamma + 1.0) } else { f64::INFINITY }, -b1 * (r0 + x / (p.rho * p.i)))
            }
        };
        Shaft {
            n,
            h,
            c: p.g / (p.rho * h * h),
            b1,
            b2,
            d1,
            r0,
            bu0: 2.0 * b1 / rhi,
            bl: 2.0 * b2 / rhi,
            r_motor,
            spring: p.g * p.i / h,
            node_inertia_end: [p.j1 + 0.5 * rhi, p.j2 + 0.5 * rhi],
            node_inertia_inner: rhi,
            gamma_h: p.gamma * h,
        }
    }

    /// R_nn [1/s] of the load node. Without a slope (nonlinear model (7)): −γ/(ρI) b₂.
    /// With the friction slope k_fr of (10)-(11): −γ/(ρI) d₂, d₂ = b₂ (2 k_fr/(γh) + 1),
    /// written as −b₂ γ/(ρI) − 2 b₂ k_fr/(ρhI) (valid for γ = 0).
    pub(crate) fn r_load(&self, slope: Option<f64>) -> f64 {
        -self.b2 * self.r0 - slope.map_or(0.0, |k| self.bl * k)
    }

    /// The stiffness matrix S of (7), (n+1)×(n+1) tridiagonal.
    pub(crate) fn stiffness(&self) -> Tridiag {
        let m = self.n + 1;
        let c = self.c;
        let mut diag = vec![-2.0 * c; m];
        let mut lower = vec![c; m - 1];
        let mut upper = vec![c; m - 1];
        diag[0] = -2.0 * self.b1 * c;
        upper[0] = 2.0 * self.b1 * c;
        diag[m - 1] = -2.0 * self.b2 * c;
        lower[m - 2] = 2.0 * self.b2 * c;
        Tridiag { lower, diag, upper }
    }

    /// The diagonal of the damping matrix R of (7) (slope `None`) or R_d of (10) (with k_fr).
    pub fn damping(&self, slope: Option<f64>) -> Vec<f64> {
        let mut r = vec![-self.r0; self.n + 1];
        r[0] = self.r_motor;
        r[self.n] = self.r_load(slope);
        r
    }

    /// The paper's state space (10)-(11) in x = [φ; ω], dense, 2(n+1) states, y = φ̇₀.
    pub fn dense_full(&self, slope: f64) -> StateSpace {
        let m = self.n + 1;
        let s = self.stiffness().to_dense();
        let r = self.damping(Some(slope));
        let mut a = DMatrix::zeros(2 * m, 2 * m);
        for i in 0..m {
            a[(i, m + i)] = 1.0;
            a[(m + i, m + i)] = r[i];
        }
        a.view_mut((m, 0), (m, m)).copy_from(&s);
        let mut b = DVector::zeros(2 * m);
        b[m] = self.bu0;
        let mut c = DVector::zeros(2 * m);
        c[m] = 1.0;
        StateSpace { a, b, c, d: 0.0 }
    }

    /// Index of ω_i in the interleaved velocity realization.
    pub fn idx_omega(i: usize) -> usize {
        2 * i
    }

    /// Index of θ_i = φ_{i+1} − φ_i in the interleaved velocity realization.
    pub(crate) fn idx_theta(i: usize) -> usize {
        2 * i + 1
    }

    /// The velocity realization of (10)-(11) for slope k_fr (see the module doc).
    pub fn velocity_realization(&self, slope: f64) -> VelocityModel {
        VelocityModel { a: self.velocity_matrix(Some(slope)), b0: self.bu0 }
    }

    /// Tridiagonal state matrix of the velocity realization; slope `None` gives the
    /// nonlinear model's linear part (friction enters separately).
    pub(crate) fn velocity_matrix(&self, slope: Option<f64>) -> Tridiag {
        let n = self.n;
        let dim = 2 * n + 1;
        let r = self.damping(slope);
        let mut diag = vec![0.0; dim];
        let mut lower = vec![0.0; dim - 1];
        let mut upper = vec![0.0; dim - 1];
        for i in 0..=n {
            diag[Self::idx_omega(i)] = r[i];
        }
        for i in 0..n {
            let w = Self::idx_omega(i);
            // ω̇_i depends on θ_i with K_{i,i}; θ̇_i = ω_{i+1} − ω_i
            upper[w] = if i == 0 { 2.0 * self.b1 * self.c } else { self.c };
            lower[w] = -1.0;
            let t = Self::idx_theta(i);
            upper[t] = 1.0;
            lower[t] = if i + 1 == n { -2.0 * self.b2 * self.c } else { -self.c };
        }
        Tridiag { lower, diag, upper }
    }

    /// Kinetic plus potential energy \[J\] of a velocity-form state (interleaved).
    pub fn energy(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let mut e = 0.0;
        for i in 0..=n {
            let m = if i == 0 {
                self.node_inertia_end[0]
            } else if i == n {
                self.node_inertia_end[1]
            } else {
                self.node_inertia_inner
            };
            e += 0.5 * m * x[Self::idx_omega(i)].powi(2);
        }
        for i in 0..n {
            e += 0.5 * self.spring * x[Self::idx_theta(i)].powi(2);
        }
        e
    }
}

/// The linearized plant (10)-(11) in the velocity realization: ẋ = T x + b₀ e₀ u, y = x₀.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityModel {
    /// Tridiagonal state matrix (2n+1).
    pub a: Tridiag,
    /// B_u\[0\]; also the high-frequency gain C B (relative degree 1 by (15)).
    pub b0: f64,
}

impl VelocityModel {
    /// The relative degree of C (sI − A)⁻¹ B with B = b0 e₀, C = e₀ (input and output at the
    /// motor, (15)): C B = b0, so 1 unless b0 = 0, where B = 0 and the transfer function is
    /// identically zero (`None`). What [`StateSpace::relative_degree`] finds on the dense copy
    /// (`tests` below), without the O(n²) copy and its 0.3 MB allocation at n = 100 on every
    /// slider move.
    pub fn relative_degree(&self) -> Option<usize> {
        (self.a.dim() > 0 && self.b0.is_finite() && self.b0 != 0.0).then_some(1)
    }

    /// Poles: eigenvalues of the tridiagonal A (2n+1 of them; the angle mode is not among them).
    pub fn poles(&self) -> Result<Vec<C64>> {
        self.a.eigenvalues()
    }

    /// Zeros of (14): with y = x₀ and B = b₀ e₀ (relative degree 1), the zero dynamics are
    /// the system with ω₀ held at zero, i.e. A without its first row and column. The zero
    /// at s = 0 that cancels the angle mode of (10) is not among them
    /// ([the angle mode](crate::model::choices#the-angle-mode)).
    pub fn zeros(&self) -> Result<Vec<C64>> {
        self.a.without_first().eigenvalues()
    }

    /// P(s) = C (sI − A)^{-1} B = b₀ [(sI − A)^{-1}]₀₀ in O(n), without allocating: for a
    /// tridiagonal A the corner of the resolvent is the continued fraction
    /// 1/(s − a₀₀ − a₀₁a₁₀/(s − a₁₁ − a₁₂a₂₁/(…))), evaluated from the bottom up (the
    /// backward recurrence, which is the stable direction). An error if s is a pole of a
    /// trailing section (the fraction hits an exact zero) or the value is not finite.
    pub fn eval(&self, s: C64) -> Result<C64> {
        let a = &self.a;
        let n = a.dim();
        let mut g = s - a.diag[n - 1];
        for k in (0..n - 1).rev() {
            if g.re == 0.0 && g.im == 0.0 {
                return Err(crate::error::Error::Degenerate(format!(
                    "P(s) at s = {s}: s is a pole of a trailing section of A"
                )));
            }
            let ul = a.upper[k] * a.lower[k];
            // ul / g with a real numerator, without hypot
            let d = g.re * g.re + g.im * g.im;
            g = s - a.diag[k] - C64::new(ul * g.re / d, -ul * g.im / d);
        }
        let d = g.re * g.re + g.im * g.im;
        let v = C64::new(self.b0 * g.re / d, -self.b0 * g.im / d);
        if v.re.is_finite() && v.im.is_finite() {
            Ok(v)
        } else {
            Err(crate::error::Error::Degenerate(format!("P(s) at s = {s} is not finite (a pole of the plant)")))
        }
    }

    /// Dense state space of the velocity realization.
    pub fn to_dense(&self) -> StateSpace {
        let n = self.a.dim();
        let mut b = DVector::zeros(n);
        b[0] = self.b0;
        let mut c = DVector::zeros(n);
        c[0] = 1.0;
        StateSpace { a: self.a.to_dense(), b, c, d: 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The relative degree without the dense copy is the dense one's: 1 for the plant
    /// (collocated input and output), also for a tiny input gain, none for a zero one.
    #[test]
    fn relative_degree_matches_the_dense_one() {
        let sh = Shaft::new(&PlantParams::default());
        let p = sh.velocity_realization(-75.0);
        assert_eq!(p.relative_degree(), Some(1));
        assert_eq!(p.relative_degree(), p.to_dense().relative_degree());
        let zero = VelocityModel { a: p.a.clone(), b0: 0.0 };
        assert_eq!(zero.relative_degree(), None);
        assert_eq!(zero.to_dense().relative_degree(), None);
        let tiny = VelocityModel { a: p.a.clone(), b0: 1e-150 };
        assert_eq!(tiny.relative_degree(), tiny.to_dense().relative_degree());
    }

    #[test]
    fn rows_of_s_sum_to_zero() {
        let sh = Shaft::new(&PlantParams::default());
        let s = sh.stiffness();
        let ones = vec![1.0; sh.n + 1];
        let mut y = vec![0.0; sh.n + 1];
        s.matvec(&ones, &mut y);
        for (i, v) in y.iter().enumerate() {
            assert!(v.abs() <= 1e-9 * sh.c, "row {i}: {v}");
        }
        // and S is not trivially zero
        assert!((s.diag[1] + 2.0 * sh.c).abs() < 1e-9 * sh.c);
    }

    #[test]
    fn derived_d1_is_dimensionless_form() {
        let p = PlantParams { motor_damping: MotorDamping::Derived, ..Default::default() };
        let sh = Shaft::new(&p);
        let want = sh.b1 * (2.0 * p.beta / (p.gamma * sh.h) + 1.0);
        assert!((sh.d1 - want).abs() < 1e-9 * want);
        assert!((sh.r_motor + sh.r0 * sh.d1).abs() < 1e-12 * sh.r_motor.abs());
        // the motor's damping rate then equals β / (J1 + ρhI/2) + γ h / 2 / (J1 + ρhI/2)
        let rate = (p.beta + 0.5 * p.gamma * sh.h) / sh.node_inertia_end[0];
        assert!((-sh.r_motor - rate).abs() < 1e-9 * rate);
        let pp = Shaft::new(&PlantParams::default());
        let paper = pp.b1 * (2.0 * p.rho * p.beta * pp.h / (p.gamma * p.g) + 1.0);
        assert!((pp.d1 - paper).abs() < 1e-12 * paper);
    }
}
