//! What every integrator of the closed loop shares: the tolerances a run is given
//! ([`Tolerances`]), the counters it returns ([`Stats`]) and the divergence that stops it
//! early ([`Divergence`]). Rodas4 ([`super::rodas4`]), its closed-loop driver
//! ([`super::integrate`]) and the modal method ([`super::modal`]) all depend on this module,
//! and it on none of them.

/// Integration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    pub max_step: f64,
}

/// Counters of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    pub steps: usize,
    pub rejected: usize,
    pub rhs_evals: usize,
    pub jacobians: usize,
    /// Of the accepted steps, those of the modal method ([`super::modal`]).
    pub modal_steps: usize,
    /// Modal decompositions of the closed loop that were tried (refused ones included): one
    /// per gain the run settles at, when every basis passes its check.
    pub decompositions: usize,
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// The signal that left the bound, e.g. "omega_L" or "shaft node 37".
    pub signal: String,
    /// When \[s\].
    pub t: f64,
    /// Its value then.
    pub value: f64,
}
