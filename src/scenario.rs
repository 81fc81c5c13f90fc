//! Scenario files: Table 1 of the paper as typed structs with the paper's defaults (SI),
//! plus the numerics and the design choices. A TOML file in `scenarios/` overrides any of
//! it; every key is optional, an unknown key is an error that names it, and a non-physical
//! value is an error that names the key and its value.

use crate::error::{invalid, Error, Result};
use serde::{Deserialize, Serialize};

pub use crate::linear::reduce::ModeSelection;
pub use crate::model::params::{FrictionParams, MotorDamping, PlantParams};

pub mod bundled;

/// How the friction slope of the linearization (10)-(11) is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Linearize {
    /// Use `design_slope` directly (the paper's −75 N m s).
    DesignSlope,
    /// Use the slope of (4) at `operating_speed`.
    OperatingSpeed,
}

/// A compensator F(s) given instead of designed (e.g. the paper's printed (24)):
/// F = gain · Π num_factors / Π den_factors, each factor a polynomial, highest power first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GivenPfc {
    /// Constant factor.
    pub gain: f64,
    /// Factors of the numerator (e.g. `[[1, 0], [1, 17.12], [1, -2.5, 3.4]]`).
    pub num_factors: Vec<Vec<f64>>,
    /// Factors of the denominator.
    pub den_factors: Vec<Vec<f64>>,
}

/// Design choices: linearization slope, reduced order, L_d of (23).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DesignParams {
    /// Which slope the linearization uses.
    pub linearize: Linearize,
    /// Design slope k_fr = dτ_fr/dφ̇_L of (10)-(11) [N m s] (Table 1: −75;
    /// [two meanings of k_fr](crate::model::choices#design-slope-and-tanh-steepness)).
    pub design_slope: f64,
    /// Operating speed φ̇_L [rad/s] at which the slope of (4) is taken (paper: 2 rad/s).
    pub operating_speed: f64,
    /// Reduced order n_r of the modal truncation (paper: 5).
    pub reduced_order: usize,
    /// Which modes the truncation keeps.
    pub mode_selection: ModeSelection,
    /// L_d(s) of (23) as factors, each a polynomial with the highest power first.
    pub ld_factors: Vec<Vec<f64>>,
    /// Use this F(s) instead of solving (20) (`[design.given_pfc]`); the ASPR checks and
    /// everything downstream treat it like a designed one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub given_pfc: Option<GivenPfc>,
}

impl Default for DesignParams {
    fn default() -> Self {
        Self {
            linearize: Linearize::DesignSlope,
            design_slope: -75.0,
            operating_speed: 2.0,
            reduced_order: 5,
            mode_selection: ModeSelection::Lowest,
            ld_factors: vec![
                vec![1.0, 0.8],
                vec![1.0, 0.8, 0.3],
                vec![1.0, 2.5, 3.2],
                vec![1.0, 4.7, 44.3],
                vec![1.0, 5.0, 51.0],
            ],
            given_pfc: None,
        }
    }
}

/// Which controller closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// PFC + λ-tracking (25)-(28).
    Pfc,
    /// Conventional PI (16).
    Pi,
    /// No controller: u = 0 (open loop).
    None,
}

/// Controller parameters (λ-tracking (26)-(27) and PI (16)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerParams {
    /// Which controller a simulation uses.
    #[serde(rename = "type")]
    pub kind: ControllerKind,
    /// Dead zone λ of (27) [rad/s].
    pub lambda: f64,
    /// Adaptation rate ξ of (27) [N m s / rad² per s ... ] (paper: 1e8).
    pub xi: f64,
    /// Initial gain k(0) = k0 of (27) [N m s/rad].
    pub k0: f64,
    /// PI gain k_P of (16) [N m s/rad].
    pub kp: f64,
    /// PI integral time T_I of (16) \[s\].
    pub ti: f64,
    /// Gain floor m (PFC, 0 = off): λ-tracking starts at k(0) = max(k0, m · k*_full), where
    /// k*_full is the smallest gain that stabilizes the full-order P + F at the design
    /// slope; since (27) never lowers k, k then never drops below m · k*_full. A remedy for
    /// spillover (the reduced design's k* is far below the full-order one).
    pub gain_floor: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self { kind: ControllerKind::Pfc, lambda: 0.1, xi: 1e8, k0: 1.0, kp: 405.0, ti: 0.8, gain_floor: 0.0 }
    }
}

/// Settings of the linear studies (sweep and root-locus ranges).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalysisParams {
    /// k_fr range of the pole–zero sweep [N m s] (Fig. 2 right: −100 … 20).
    pub kfr_sweep: [f64; 2],
    /// Number of sweep points.
    pub sweep_points: usize,
    /// k_P range scanned for the PI root locus [N m s/rad].
    pub kp_range: [f64; 2],
    /// k range scanned for the λ-tracking root locus of P̃ [N m s/rad].
    pub k_range: [f64; 2],
    /// Grid points per decade of the root-locus scans (boundaries are then bisected).
    pub locus_points_per_decade: usize,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        Self {
            kfr_sweep: [-100.0, 20.0],
            sweep_points: 121,
            kp_range: [1.0, 1e7],
            k_range: [1.0, 1e8],
            locus_points_per_decade: 8,
        }
    }
}

/// The reference profile r(t) and the precompensator time constant T_p(t) of (28), both
/// piecewise constant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReferenceParams {
    /// [t, r] pairs: r [rad/s] holds from t \[s\] on (ascending t, the first at 0).
    pub steps: Vec<[f64; 2]>,
    /// [t, T_p] pairs: T_p \[s\] holds from t \[s\] on.
    pub tp: Vec<[f64; 2]>,
    /// The measures (Tables 2, 3) are taken after this time \[s\]; default: the last step.
    pub measure_from: Option<f64>,
}

impl Default for ReferenceParams {
    fn default() -> Self {
        // §5: two pulses of 2 rad/s, 5 s wide (start times are our choice, model::choices, "What the paper leaves open"), then a
        // step to 2 rad/s at 30 s; T_p = 1 s during adaptation, 4 s for tracking.
        Self {
            steps: vec![[0.0, 2.0], [5.0, 0.0], [10.0, 2.0], [15.0, 0.0], [30.0, 2.0]],
            tp: vec![[0.0, 1.0], [30.0, 4.0]],
            measure_from: None,
        }
    }
}

/// Measurement noise on y (scenario 2): Gaussian, held between samples, seeded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseParams {
    /// Variance σ² [(rad/s)²] (paper: 2.5e-5); 0 disables the noise.
    pub variance: f64,
    /// Sample time \[s\]: a new sample every sample_time, held in between.
    pub sample_time: f64,
    /// Seed of the generator (ChaCha8), so runs are reproducible.
    pub seed: u64,
}

impl Default for NoiseParams {
    fn default() -> Self {
        Self { variance: 0.0, sample_time: 0.01, seed: 1 }
    }
}

/// A rectangular disturbance torque pulse (Fig. 13).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// 1 = motor mass, 2 = load mass.
    pub mass: u8,
    /// Start time \[s\].
    pub start: f64,
    /// Width \[s\].
    pub width: f64,
    /// Torque [N m], positive in the direction of rotation.
    pub torque: f64,
}

/// A plant variation (scenario 3): factors on the scenario's values; the controller keeps
/// the nominal design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Case {
    /// Name shown in reports.
    pub name: String,
    /// Factor on friction.tau_st.
    pub tau_st: Option<f64>,
    /// Factor on plant.J2.
    #[serde(rename = "J2")]
    pub j2: Option<f64>,
    /// Factor on plant.J1.
    #[serde(rename = "J1")]
    pub j1: Option<f64>,
    /// Factor on friction.tau_co.
    pub tau_co: Option<f64>,
    /// Factor on friction.tau_vi.
    pub tau_vi: Option<f64>,
    /// Factor on plant.beta.
    pub beta: Option<f64>,
}

/// Integration and output settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// End time \[s\].
    pub t_end: f64,
    /// Relative tolerance of the error control.
    pub rtol: f64,
    /// Absolute tolerance [rad/s]; twists and PFC states are weighted to equivalent speeds.
    pub atol: f64,
    /// Largest step \[s\].
    pub max_step: f64,
    /// Output sample interval of the signals \[s\].
    pub output_dt: f64,
    /// Frames per second of sim time for the field φ̇(z, t) snapshots (frame k is taken at the
    /// signal sample nearest to k / field_fps when frames are no denser than samples).
    pub field_fps: f64,
    /// Points of each field frame at most: min(n + 1, this), evenly spaced from the motor
    /// (z = 0) to the load (z = L), each the speed of the model's grid there (linear between
    /// its two nodes; at a node when the spacing is a whole number of grid intervals, as for
    /// n = 200 or 400 and the default 101). A frame then costs O(n) in the modal integrator
    /// instead of O(n²). Set it to n + 1 or more for every node.
    pub field_nodes: usize,
    /// Initial speed of the whole shaft [rad/s] (0 = from rest).
    pub initial_speed: f64,
    /// A run is called diverged when |φ̇| exceeds this [rad/s].
    pub divergence_bound: f64,
    /// The integration method (key `sim.method`): `modal` (default) or `rodas4`.
    pub method: Method,
}

/// How a run is integrated (key `sim.method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Exponential integration in the modal basis of the closed loop, exact for its linear
    /// part, with the friction term of (4) collocated; Rodas4 while λ-tracking adapts
    /// ([`crate::sim::modal`]).
    #[default]
    Modal,
    /// Rodas4 throughout (the reference method, [`crate::sim::integrate`]).
    Rodas4,
}

impl Method {
    /// The key's value.
    pub fn name(self) -> &'static str {
        match self {
            Method::Modal => "modal",
            Method::Rodas4 => "rodas4",
        }
    }
}

impl SimParams {
    /// The points of a field frame on a grid of n intervals ([`SimParams::field_nodes`]).
    pub fn field_points(&self, n: usize) -> usize {
        self.field_nodes.clamp(2, n + 1)
    }
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            t_end: 60.0,
            rtol: 1e-6,
            atol: 1e-7,
            max_step: 0.05,
            output_dt: 0.01,
            field_fps: 25.0,
            field_nodes: 101,
            initial_speed: 0.0,
            divergence_bound: 1e3,
            method: Method::Modal,
        }
    }
}

/// Which of the paper's runs a scenario sets up, so that the reports print the paper's
/// numbers for it in brackets beside pfclab's (key `paper_run`; default: none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PaperRun {
    /// Not one of the paper's runs: no paper numbers beside the results.
    #[default]
    None,
    /// Scenario 1 (§5.1): the adaptation time and the adapted gain beside the first case.
    Scenario1,
    /// Scenario 3 (§5.3): Table 2 beside cases 1–9 (in the case numbering of the file) and
    /// the §5.1 adaptation numbers beside the nominal case 1.
    Scenario3,
}

/// A complete scenario: everything the pipeline needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// Short name (defaults to the file stem).
    pub name: String,
    /// What the scenario reproduces.
    pub description: String,
    /// Which of the paper's runs this is (reports print the paper's numbers beside ours).
    pub paper_run: PaperRun,
    pub plant: PlantParams,
    pub friction: FrictionParams,
    pub design: DesignParams,
    pub controller: ControllerParams,
    pub analysis: AnalysisParams,
    pub reference: ReferenceParams,
    pub noise: NoiseParams,
    #[serde(rename = "disturbance")]
    pub disturbances: Vec<Disturbance>,
    #[serde(rename = "case")]
    pub cases: Vec<Case>,
    pub sim: SimParams,
}

/// What the validator accepts, so that every accepted scenario finishes in bounded time and
/// memory (docs/src/limits.md). The costs are estimates for one core of the benchmark machine
/// (the stage times of `pfclab bench`); an input above a limit is refused up front with an
/// error naming the key and the estimate.
pub mod limits {
    /// Largest grid n: the finest the eigenvalue methods are tested on (the per-change core is
    /// O(n²), ≈ 0.14 s at n = 2000; a run is O(n) per step).
    pub const MAX_N: usize = 2000;
    /// Largest number of k_fr sweep points (each is a pole and a zero spectrum, O(n)).
    pub const MAX_SWEEP_POINTS: usize = 10_000;
    /// Largest number of grid points of one root-locus scan (decades × points per decade).
    pub const MAX_LOCUS_POINTS: f64 = 10_000.0;
    /// Largest number of steps a run needs at least (t_end / max_step, noise samples,
    /// breakpoints): half the integrator's limit of 2e7 steps, so no accepted file must fail late.
    pub const MAX_MIN_STEPS: f64 = 1e7;
    /// Largest memory of the sampled signals and field snapshots of all cases \[bytes\].
    pub const MAX_TRACE_BYTES: f64 = 2e9;
    /// Largest number of `[[case]]`s.
    pub const MAX_CASES: usize = 1000;
    /// Largest total degree of L_d (the sum over `design.ld_factors`; (21) needs 2 n_r − 1 ≤ 79).
    pub const MAX_LD_DEGREE: usize = 200;
    /// Largest estimated wall time of `pfclab analyze` (and of the app's slow stage) \[s\].
    pub const ANALYSIS_BUDGET_S: f64 = 120.0;
    /// Seconds per closed-loop spectrum of a root locus, divided by the states (continued
    /// from the last gain, O(1) per eigenvalue, with the frequency-response crossings the
    /// spectra confirm): ≈ 0.1 ms at n = 100 (measured 0.075 ms, `pfclab bench`).
    pub(crate) const LOCUS_S_PER_N: f64 = 1.0e-6;
    /// Seconds per slope of the k_fr sweep (poles and zeros, continued), divided by n:
    /// ≈ 0.06 ms at n = 100 (measured 0.045 ms).
    pub(crate) const SWEEP_S_PER_N: f64 = 6e-7;
    /// Seconds per dense eigenvalue problem of order m, divided by m³: ≈ 18 ms for m = 211
    /// (n = 100); the fallback where F has no tridiagonal form, refused beyond the budget
    /// when it is met.
    pub(crate) const DENSE_EIG_S_PER_M3: f64 = 1.9e-9;
    /// Seconds of the per-change core (the residues of the modal truncation), divided by n²:
    /// ≈ 0.16 s at n = 2000 (measured 0.14 s).
    pub(crate) const CORE_S_PER_N2: f64 = 4e-8;
    /// Seconds per gain of the reduced model's scan (the roots of a polynomial of degree
    /// 2 n_r + deg F): ≈ 8 µs.
    pub(crate) const REDUCED_S_PER_GAIN: f64 = 8e-6;
}

/// Estimated wall time of the stages of `pfclab analyze` \[s\] (one core of the benchmark machine);
/// see [`Scenario::analysis_cost`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisCost {
    /// The root loci of P + F, full order (O(n) per gain) and reduced, with their thresholds.
    pub full_locus_s: f64,
    /// The PI root locus with its k_P intervals (O(n) per gain).
    pub pi_locus_s: f64,
    /// The k_fr sweep (O(n) per slope).
    pub sweep_s: f64,
    /// The per-change core: poles, zeros, residues (O(n²)), the PFC design.
    pub core_s: f64,
}

impl AnalysisCost {
    /// Sum of the stages \[s\].
    pub fn total_s(&self) -> f64 {
        self.full_locus_s + self.pi_locus_s + self.sweep_s + self.core_s
    }
}

/// Grid points of a log scan over [lo, hi] with `per_decade` points per decade, computed in
/// f64 (so 1e-200 … 1e200 does not overflow) as [`crate::linear::locus::stable_intervals`] does.
pub(crate) fn log_scan_points(r: [f64; 2], per_decade: usize) -> f64 {
    ((r[1].log10() - r[0].log10()) * per_decade as f64).ceil().max(2.0) + 1.0
}

/// Checks the values of `section` (`(name, value)`, key `section.name`) in their order: the
/// first that is not `ok` is the error.
fn each(section: &str, values: &[(&str, f64)], ok: fn(f64) -> bool, reason: &str) -> Result<()> {
    match values.iter().find(|(_, v)| !ok(*v)) {
        Some((name, v)) => Err(invalid(&format!("{section}.{name}"), v, reason)),
        None => Ok(()),
    }
}

/// Each value finite and > 0 ([`each`]).
fn positive(section: &str, values: &[(&str, f64)]) -> Result<()> {
    each(section, values, |v| v.is_finite() && v > 0.0, "must be a finite number > 0")
}

/// Each value finite and >= 0 ([`each`]).
fn non_negative(section: &str, values: &[(&str, f64)]) -> Result<()> {
    each(section, values, |v| v.is_finite() && v >= 0.0, "must be a finite number >= 0")
}

/// Each value finite ([`each`]).
fn finite(section: &str, values: &[(&str, f64)]) -> Result<()> {
    each(section, values, f64::is_finite, "must be finite")
}

/// Each factor of a product of polynomials (`key[i]`): a non-empty list of finite
/// coefficients, the leading one nonzero.
fn factors(key: &str, fs: &[Vec<f64>]) -> Result<()> {
    for (i, f) in fs.iter().enumerate() {
        if f.is_empty() || f.iter().any(|c| !c.is_finite()) || f[0] == 0.0 {
            return Err(invalid(
                &format!("{key}[{i}]"),
                format!("{f:?}"),
                "each factor must be a non-empty list of finite coefficients, highest power first, leading one nonzero",
            ));
        }
    }
    Ok(())
}

fn range(key: &str, r: [f64; 2], need_positive: bool) -> Result<()> {
    let ok = r[0].is_finite() && r[1].is_finite() && r[0] < r[1] && (!need_positive || r[0] > 0.0);
    if ok {
        Ok(())
    } else {
        Err(invalid(
            key,
            format!("[{}, {}]", r[0], r[1]),
            if need_positive { "must be [lo, hi] with 0 < lo < hi" } else { "must be [lo, hi] with lo < hi" },
        ))
    }
}

impl PlantParams {
    /// Checks that every value is physical.
    pub fn validate(&self) -> Result<()> {
        positive("plant", &[("rho", self.rho), ("G", self.g)])?;
        non_negative("plant", &[("gamma", self.gamma)])?;
        positive("plant", &[("L", self.l), ("I", self.i), ("J1", self.j1), ("J2", self.j2)])?;
        non_negative("plant", &[("beta", self.beta)])?;
        if self.n < 2 {
            return Err(invalid("plant.n", self.n, "needs at least 2 grid intervals"));
        }
        if self.n > limits::MAX_N {
            return Err(invalid(
                "plant.n",
                self.n,
                &format!(
                    "is larger than {} grid intervals, the finest grid the eigenvalue methods are tested on",
                    limits::MAX_N
                ),
            ));
        }
        Ok(())
    }
}

impl FrictionParams {
    /// Checks that every value is physical.
    pub fn validate(&self) -> Result<()> {
        non_negative("friction", &[("tau_co", self.tau_co), ("tau_vi", self.tau_vi), ("tau_st", self.tau_st)])?;
        positive("friction", &[("b_sb", self.b_sb), ("tanh_steepness", self.tanh_steepness)])
    }
}

impl DesignParams {
    /// Checks the design choices.
    pub fn validate(&self) -> Result<()> {
        finite("design", &[("design_slope", self.design_slope), ("operating_speed", self.operating_speed)])?;
        if self.reduced_order < 1 {
            return Err(invalid("design.reduced_order", self.reduced_order, "must be >= 1"));
        }
        if self.reduced_order > 40 {
            return Err(invalid(
                "design.reduced_order",
                self.reduced_order,
                "must be <= 40 (the Sylvester matrix of (20) is hopelessly ill-conditioned beyond)",
            ));
        }
        if self.ld_factors.is_empty() {
            return Err(invalid("design.ld_factors", "[]", "needs at least one factor"));
        }
        if let Some(g) = &self.given_pfc {
            if !(g.gain.is_finite() && g.gain != 0.0) {
                return Err(invalid("design.given_pfc.gain", g.gain, "must be finite and nonzero"));
            }
            factors("design.given_pfc.num_factors", &g.num_factors)?;
            factors("design.given_pfc.den_factors", &g.den_factors)?;
            let deg = |fs: &[Vec<f64>]| fs.iter().map(|f| f.len() - 1).sum::<usize>();
            let (dn, dd) = (deg(&g.num_factors), deg(&g.den_factors));
            if dd == 0 || dn > dd || dd > 40 {
                return Err(invalid(
                    "design.given_pfc",
                    format!("degrees {dn}/{dd}"),
                    "needs a proper F: 1 <= deg den <= 40 and deg num <= deg den",
                ));
            }
        }
        let degree: usize = self.ld_factors.iter().map(|f| f.len().saturating_sub(1)).sum();
        if degree > limits::MAX_LD_DEGREE {
            return Err(invalid(
                "design.ld_factors",
                format!("(degree {degree})"),
                &format!("L_d may have degree at most {} ((21) needs 2 n_r - 1)", limits::MAX_LD_DEGREE),
            ));
        }
        factors("design.ld_factors", &self.ld_factors)
    }
}

impl ControllerParams {
    /// Checks the controller parameters.
    pub fn validate(&self) -> Result<()> {
        non_negative("controller", &[("lambda", self.lambda), ("xi", self.xi), ("k0", self.k0)])?;
        positive("controller", &[("kp", self.kp), ("ti", self.ti)])?;
        non_negative("controller", &[("gain_floor", self.gain_floor)])?;
        if self.gain_floor > 1e3 {
            return Err(invalid("controller.gain_floor", self.gain_floor, "must be <= 1000 (a multiple of k*_full)"));
        }
        Ok(())
    }
}

impl AnalysisParams {
    /// Checks the scan settings.
    pub fn validate(&self) -> Result<()> {
        range("analysis.kfr_sweep", self.kfr_sweep, false)?;
        if self.sweep_points < 2 || self.sweep_points > limits::MAX_SWEEP_POINTS {
            return Err(invalid(
                "analysis.sweep_points",
                self.sweep_points,
                &format!("must be in 2..={}", limits::MAX_SWEEP_POINTS),
            ));
        }
        range("analysis.kp_range", self.kp_range, true)?;
        range("analysis.k_range", self.k_range, true)?;
        if self.locus_points_per_decade < 1 || self.locus_points_per_decade > 1000 {
            return Err(invalid(
                "analysis.locus_points_per_decade",
                self.locus_points_per_decade,
                "must be in 1..=1000",
            ));
        }
        for (key, r) in [("analysis.kp_range", self.kp_range), ("analysis.k_range", self.k_range)] {
            let pts = log_scan_points(r, self.locus_points_per_decade);
            if pts > limits::MAX_LOCUS_POINTS {
                return Err(invalid(
                    key,
                    format!("[{}, {}]", r[0], r[1]),
                    &format!(
                        "gives a root-locus scan of {pts:.3e} points at {} per decade (at most {}): narrow the range or lower analysis.locus_points_per_decade",
                        self.locus_points_per_decade,
                        limits::MAX_LOCUS_POINTS
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// The paper's nominal design (Table 1, (23), §5 controller).
    pub fn paper() -> Self {
        Self { name: "paper".into(), ..Default::default() }
    }

    /// Index of the nominal case of a multi-case scenario: the first case without parameter
    /// overrides (the first case if all have some).
    pub fn nominal_case(&self) -> usize {
        self.cases
            .iter()
            .position(|c| {
                c.tau_st.is_none()
                    && c.j2.is_none()
                    && c.j1.is_none()
                    && c.tau_co.is_none()
                    && c.tau_vi.is_none()
                    && c.beta.is_none()
            })
            .unwrap_or(0)
    }

    /// Parses a scenario from TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| Error::Parse { path: origin.to_string(), source: e })?;
        if s.name.is_empty() {
            s.name = std::path::Path::new(origin)
                .file_stem()
                .map(|x| x.to_string_lossy().into_owned())
                .unwrap_or_else(|| origin.to_string());
        }
        s.validate()?;
        Ok(s)
    }

    /// Reads and validates a scenario file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| crate::error::read_error("scenario file", path, e))?;
        Self::from_toml_str(&text, &origin)
    }

    /// Checks every table.
    pub fn validate(&self) -> Result<()> {
        self.plant.validate()?;
        self.friction.validate()?;
        self.design.validate()?;
        self.controller.validate()?;
        self.analysis.validate()?;
        self.validate_sim()?;
        Ok(())
    }

    fn validate_sim(&self) -> Result<()> {
        let r = &self.reference;
        let sorted = |v: &[[f64; 2]], key: &str, positive_value: bool| -> Result<()> {
            if v.is_empty() {
                return Err(invalid(key, "[]", "needs at least one [t, value] pair"));
            }
            for (i, p) in v.iter().enumerate() {
                if !p[0].is_finite() || !p[1].is_finite() || p[0] < 0.0 || (i > 0 && p[0] <= v[i - 1][0]) {
                    return Err(invalid(
                        &format!("{key}[{i}]"),
                        format!("[{}, {}]", p[0], p[1]),
                        "times must be finite, >= 0 and strictly increasing",
                    ));
                }
                if positive_value && p[1] <= 0.0 {
                    return Err(invalid(
                        &format!("{key}[{i}]"),
                        format!("[{}, {}]", p[0], p[1]),
                        "the value must be > 0",
                    ));
                }
            }
            Ok(())
        };
        sorted(&r.steps, "reference.steps", false)?;
        sorted(&r.tp, "reference.tp", true)?;
        if let Some(m) = r.measure_from {
            non_negative("reference", &[("measure_from", m)])?;
            if m >= self.sim.t_end {
                return Err(invalid(
                    "reference.measure_from",
                    m,
                    &format!(
                        "must be before the end of the run, sim.t_end = {} s (nothing would be measured)",
                        self.sim.t_end
                    ),
                ));
            }
        }
        non_negative("noise", &[("variance", self.noise.variance)])?;
        positive("noise", &[("sample_time", self.noise.sample_time)])?;
        for (i, d) in self.disturbances.iter().enumerate() {
            if d.mass != 1 && d.mass != 2 {
                return Err(invalid(&format!("disturbance[{i}].mass"), d.mass, "must be 1 (motor) or 2 (load)"));
            }
            let section = format!("disturbance[{i}]");
            non_negative(&section, &[("start", d.start)])?;
            if d.start >= self.sim.t_end {
                return Err(invalid(
                    &format!("disturbance[{i}].start"),
                    d.start,
                    &format!("must be before the end of the run, sim.t_end = {} s", self.sim.t_end),
                ));
            }
            positive(&section, &[("width", d.width)])?;
            finite(&section, &[("torque", d.torque)])?;
        }
        if self.cases.len() > limits::MAX_CASES {
            return Err(invalid(
                "case",
                format!("({} cases)", self.cases.len()),
                &format!("at most {} [[case]]s", limits::MAX_CASES),
            ));
        }
        for (i, c) in self.cases.iter().enumerate() {
            for (k, v) in [
                ("tau_st", c.tau_st),
                ("J2", c.j2),
                ("J1", c.j1),
                ("tau_co", c.tau_co),
                ("tau_vi", c.tau_vi),
                ("beta", c.beta),
            ] {
                if let Some(v) = v {
                    positive(&format!("case[{i}]"), &[(k, v)])?;
                }
            }
            // the case's plant and friction after its factors (a factor can overflow a value)
            let scaled = self.with_case(c);
            scaled.plant.validate().and(scaled.friction.validate()).map_err(|e| match e {
                Error::Invalid { key, value, reason } => Error::Invalid {
                    key: format!("case[{i}] ('{}'): {key}", c.name),
                    value,
                    reason: format!("{reason} (after the case's factors)"),
                },
                e => e,
            })?;
        }
        let s = &self.sim;
        positive("sim", &[("t_end", s.t_end)])?;
        if !(s.rtol > 0.0 && s.rtol < 0.1) {
            return Err(invalid("sim.rtol", s.rtol, "must be in (0, 0.1)"));
        }
        positive(
            "sim",
            &[("atol", s.atol), ("max_step", s.max_step), ("output_dt", s.output_dt), ("field_fps", s.field_fps)],
        )?;
        if s.field_nodes < 2 {
            return Err(invalid("sim.field_nodes", s.field_nodes, "must be at least 2 (the motor and the load end)"));
        }
        finite("sim", &[("initial_speed", s.initial_speed)])?;
        positive("sim", &[("divergence_bound", s.divergence_bound)])?;
        if s.t_end / s.output_dt > 5e6 {
            return Err(invalid("sim.output_dt", s.output_dt, "gives more than 5e6 output rows"));
        }
        let noise_samples = if self.noise.variance > 0.0 { s.t_end / self.noise.sample_time } else { 0.0 };
        if noise_samples > limits::MAX_MIN_STEPS {
            return Err(invalid(
                "noise.sample_time",
                self.noise.sample_time,
                &format!(
                    "gives {noise_samples:.3e} noise samples, each one an integrator step (at most {:e})",
                    limits::MAX_MIN_STEPS
                ),
            ));
        }
        let min_steps = s.t_end / s.max_step;
        if min_steps > limits::MAX_MIN_STEPS {
            return Err(invalid(
                "sim.max_step",
                s.max_step,
                &format!(
                    "needs at least t_end / max_step = {min_steps:.3e} steps (at most {:e})",
                    limits::MAX_MIN_STEPS
                ),
            ));
        }
        let breakpoints = (self.reference.steps.len() + self.reference.tp.len() + 2 * self.disturbances.len()) as f64;
        if breakpoints + noise_samples > limits::MAX_MIN_STEPS {
            return Err(invalid(
                "disturbance",
                format!("({} pulses)", self.disturbances.len()),
                &format!("the run would need more than {:e} steps for its breakpoints", limits::MAX_MIN_STEPS),
            ));
        }
        // memory of the sampled run: rows × 9 signals, frames × points (+ a time), f64 each
        let cases = self.cases.len().max(1) as f64;
        let rows = s.t_end / s.output_dt + 2.0;
        let frames = s.t_end * s.field_fps + 2.0;
        let signal_bytes = cases * rows * 9.0 * 8.0;
        let points = s.field_points(self.plant.n);
        let field_bytes = cases * frames * (points as f64 + 1.0) * 8.0;
        if signal_bytes + field_bytes > limits::MAX_TRACE_BYTES {
            let (key, v) = if field_bytes >= signal_bytes {
                ("sim.field_fps", s.field_fps)
            } else {
                ("sim.output_dt", s.output_dt)
            };
            return Err(invalid(
                key,
                v,
                &format!(
                    "the run would keep ≈ {:.3} GB of samples ({} case(s): {rows:.3e} signal rows, {frames:.3e} field frames of {} points; at most {:.1} GB)",
                    (signal_bytes + field_bytes) / 1e9,
                    cases,
                    points,
                    limits::MAX_TRACE_BYTES / 1e9
                ),
            ));
        }
        Ok(())
    }

    /// Estimated wall time of `pfclab analyze` for this scenario (docs/src/limits.md): the root
    /// loci compute the closed loop's spectrum at 6 (PI) and 8 (P̃) gains per decade of
    /// `analysis.kp_range` and `analysis.k_range`, each in O(n) (continued from the gain
    /// before), and the reduced model's scan the roots of a small polynomial per gain
    /// (`analysis.locus_points_per_decade`, and ≈ 25 bisections per stability change, three
    /// changes assumed); the sweep a pole and a zero spectrum per slope, O(n) each; the core
    /// the residues of all poles, O(n²).
    pub fn analysis_cost(&self) -> AnalysisCost {
        let a = &self.analysis;
        let n = self.plant.n as f64;
        let bisect = 75.0;
        // the states of the closed loops: 2n + 1 of the shaft, F's and the integrator's
        let m = n + self.design.reduced_order as f64;
        let k_pts = log_scan_points(a.k_range, a.locus_points_per_decade) + bisect;
        AnalysisCost {
            full_locus_s: limits::LOCUS_S_PER_N * m * log_scan_points(a.k_range, 8)
                + limits::REDUCED_S_PER_GAIN * k_pts,
            pi_locus_s: limits::LOCUS_S_PER_N * m * log_scan_points(a.kp_range, 6),
            sweep_s: limits::SWEEP_S_PER_N * n * (a.sweep_points as f64 + bisect),
            core_s: limits::CORE_S_PER_N2 * n * n,
        }
    }

    /// Refuses a scenario whose analysis (`pfclab analyze`, the app's slow stage) would take
    /// longer than [`limits::ANALYSIS_BUDGET_S`] by [`Scenario::analysis_cost`]; the error
    /// names the key of the most expensive stage and the estimate.
    pub fn check_analysis_budget(&self) -> Result<()> {
        let c = self.analysis_cost();
        let total = c.total_s();
        if total <= limits::ANALYSIS_BUDGET_S {
            return Ok(());
        }
        let (key, value, stage) = if c.full_locus_s >= c.sweep_s.max(c.pi_locus_s) {
            (
                "analysis.k_range",
                format!("[{}, {}]", self.analysis.k_range[0], self.analysis.k_range[1]),
                format!("the P̃ root loci and their thresholds ≈ {:.0} s", c.full_locus_s),
            )
        } else if c.sweep_s >= c.pi_locus_s {
            (
                "analysis.sweep_points",
                self.analysis.sweep_points.to_string(),
                format!("the k_fr sweep ≈ {:.0} s", c.sweep_s),
            )
        } else {
            (
                "analysis.kp_range",
                format!("[{}, {}]", self.analysis.kp_range[0], self.analysis.kp_range[1]),
                format!("the PI root locus ≈ {:.0} s", c.pi_locus_s),
            )
        };
        Err(invalid(
            key,
            value,
            &format!("the analysis would take ≈ {total:.0} s ({stage}; budget {:.0} s): narrow the scan ranges or lower analysis.sweep_points, analysis.locus_points_per_decade or plant.n", limits::ANALYSIS_BUDGET_S),
        ))
    }

    /// The plant of a variation case: the scenario with the case's factors applied.
    pub fn with_case(&self, c: &Case) -> Scenario {
        let mut s = self.clone();
        let f = |x: Option<f64>| x.unwrap_or(1.0);
        s.friction.tau_st *= f(c.tau_st);
        s.friction.tau_co *= f(c.tau_co);
        s.friction.tau_vi *= f(c.tau_vi);
        s.plant.j2 *= f(c.j2);
        s.plant.j1 *= f(c.j1);
        s.plant.beta *= f(c.beta);
        s.cases.clear();
        s
    }

    /// Time after which the measures are taken: `measure_from` or the last reference step.
    pub fn measure_from(&self) -> f64 {
        self.reference.measure_from.unwrap_or_else(|| self.reference.steps.last().map_or(0.0, |p| p[0]))
    }

    /// Serializes the scenario to TOML (every key written out).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::Serialize { what: "scenario".into(), source: std::sync::Arc::new(e) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cost model of the structured analysis: the paper's scenario at n = 400 and 2000 is
    /// within the budget (estimates below the measured 1 s and 15 s bounds), and so is the most
    /// the validator accepts (n = 2000, 10 000 sweep points, the widest gain ranges); a
    /// scenario beyond it is refused with the key of its most expensive stage.
    #[test]
    fn the_budget_refuses_only_beyond_the_structured_costs() {
        let mut sc = Scenario::paper();
        for (n, bound) in [(400, 1.0), (2000, 15.0)] {
            sc.plant.n = n;
            sc.validate().unwrap();
            let c = sc.analysis_cost();
            assert!(c.total_s() < bound, "n = {n}: {c:?}");
            sc.check_analysis_budget().unwrap();
        }
        let mut widest = sc.clone();
        widest.analysis.sweep_points = limits::MAX_SWEEP_POINTS;
        widest.analysis.k_range = [1e-300, 1e300];
        widest.analysis.kp_range = [1e-300, 1e300];
        widest.analysis.locus_points_per_decade = 16;
        widest.validate().unwrap();
        assert!(widest.analysis_cost().total_s() < limits::ANALYSIS_BUDGET_S, "{:?}", widest.analysis_cost());
        widest.check_analysis_budget().unwrap();
        // not a scenario the validator accepts: the check itself
        let mut over = sc.clone();
        over.analysis.sweep_points = 100 * limits::MAX_SWEEP_POINTS;
        let e = over.check_analysis_budget().unwrap_err().to_string();
        assert!(e.starts_with("analysis.sweep_points = 1000000: the analysis would take"), "{e}");
    }
}
