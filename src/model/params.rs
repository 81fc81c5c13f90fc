//! The plant's parameters: Table 1 of the paper (SI units, the paper's values as defaults)
//! and the grid of the method of lines. The scenario file holds them as its `[plant]` and
//! `[friction]` tables (unknown keys are refused there).

use serde::{Deserialize, Serialize};

/// Which formula for the motor-side boundary damping d1 ([the d1 form](crate::model::choices#the-d1-form)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotorDamping {
    /// The paper's d1 = b1 (2 ρ β h / (γ G) + 1): reproduces the paper's design numbers.
    Paper,
    /// Derived from (2) with a ghost node: d1 = b1 (2 β / (γ h) + 1), dimensionally consistent.
    Derived,
}

/// Physical parameters of the shaft and the two masses (Table 1) and the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantParams {
    /// Density of the shaft ρ [kg/m³].
    pub rho: f64,
    /// Shear modulus G [N/m²].
    #[serde(rename = "G")]
    pub g: f64,
    /// Structural damping γ [N m s].
    pub gamma: f64,
    /// Length of the shaft L \[m\].
    #[serde(rename = "L")]
    pub l: f64,
    /// (Polar) moment of inertia of the shaft cross-section I \[m⁴\].
    #[serde(rename = "I")]
    pub i: f64,
    /// Moment of inertia of the first mass (motor) J₁ [kg m²].
    #[serde(rename = "J1")]
    pub j1: f64,
    /// Moment of inertia of the second mass (load) J₂ [kg m²].
    #[serde(rename = "J2")]
    pub j2: f64,
    /// Viscous friction on the first mass β [N m s].
    pub beta: f64,
    /// Number of grid intervals n of the method of lines (n + 1 nodes).
    pub n: usize,
    /// Formula for d1 ([the d1 form](crate::model::choices#the-d1-form)).
    pub motor_damping: MotorDamping,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            rho: 8000.0,
            g: 79.3e9,
            gamma: 5e-4,
            l: 1500.0,
            i: 1e-5,
            j1: 150.0,
            j2: 1500.0,
            beta: 2000.0,
            n: 100,
            motor_damping: MotorDamping::Paper,
        }
    }
}

/// Parameters of the friction load (4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrictionParams {
    /// Coulomb friction torque τ_co [N m].
    pub tau_co: f64,
    /// Viscous dissipation τ_vi [N m s].
    pub tau_vi: f64,
    /// Static friction torque τ_st [N m].
    pub tau_st: f64,
    /// Stribeck velocity b_sb [rad/s] (Table 1 writes [-]; it divides a speed in (4)).
    pub b_sb: f64,
    /// Steepness of tanh near zero speed in (4) [s/rad]; positive, and not the design slope
    /// ([two meanings of k_fr](crate::model::choices#design-slope-and-tanh-steepness)).
    pub tanh_steepness: f64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        Self { tau_co: 165.0, tau_vi: 20.0, tau_st: 515.0, b_sb: 0.5, tanh_steepness: 75.0 }
    }
}
