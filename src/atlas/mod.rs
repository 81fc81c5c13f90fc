//! Robustness atlas: linear verdicts and nonlinear closed-loop measures over a design of
//! plant or design parameters (beyond the paper's nine points of Figs. 15, 16): a full grid
//! over 1 … 6 axes, or a Sobol / Latin-hypercube sample of any number of parameters.
//!
//! Every point is computed independently and deterministically from the scenario, so the
//! result does not depend on the number of threads, and a design can be split into shards
//! (point i belongs to shard (i mod N) + 1) that are computed on different machines (a Slurm
//! job array: `deploy/slurm/atlas.sbatch`) and merged. Plant axes (J₂, τ_st, …) vary the
//! plant under the nominal controller, as scenario 3 does; design axes (design_slope,
//! operating_speed) redesign F at the point.
//!
//! Per point:
//! * linear, on the point's plant linearized as the scenario says (10)-(11), with the
//!   point's F: the stable k_P interval of the PI loop (16), k* of the full-order P̃ = P + F
//!   and whether P̃ is minimum phase — from the frequency response
//!   ([`crate::analysis::pi_margins`], [`crate::analysis::pfc_margins`]);
//! * nonlinear: the scenario's run (its reference, noise, disturbances, tolerances) with its
//!   verdict word and the measures of Tables 2, 3 ([`SimVerdict`]).
//!
//! Modules: [`spec`] (axes, sampling, shards), [`mod@compute`], [`io`] (JSON Lines, merge),
//! [`journal`] (the points finished so far, for `--resume`), [`summary`] (verdict shares,
//! marginal tables, maps, CSV).

pub mod compute;
pub mod io;
pub mod journal;
pub mod spec;
pub mod summary;

pub use crate::sim::verdict::{sim_verdict, SimVerdict};
pub use compute::{compute, compute_cancellable, compute_journaled, compute_with_progress, empty_atlas, AtlasSpec};
pub use io::{merge_files, parse_jsonl, read, to_jsonl, write};
pub use spec::{
    check_design, design_points, grid_indices, Axis, DesignPoint, Sampling, Shard, MAX_AXES, MAX_COUNT, MAX_POINTS,
};
pub use summary::{
    csv, marginal, stability_map, stability_map_view, summary_text, summary_with_view, verdict_of, verdict_words,
    view_grid, Marginal, MarginalBin, Outcome, View, ViewGrid, ViewMode, DEFAULT_BINS, NOT_SIMULATED,
};

use crate::error::{invalid, Error, Result};
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};

/// Whether a parameter belongs to the plant (varied under the nominal controller) or to
/// the design (F redesigned at the point).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ParamKind {
    Plant,
    Design,
}

/// The paper's nine cases of Figs. 15, 16 as (τ_st factor, J₂ factor, case number), in the
/// numbering of `scenarios/scenario3-robustness.toml` (our choice, [what the paper leaves open](crate::model::choices#what-the-paper-leaves-open); a test checks
/// that the file and this table agree).
pub const PAPER_CASES: [(f64, f64, u8); 9] = [
    (1.0, 1.0, 1),
    (0.5, 0.5, 2),
    (0.5, 1.0, 3),
    (0.5, 1.5, 4),
    (1.0, 0.5, 5),
    (1.0, 1.5, 6),
    (1.5, 0.5, 7),
    (1.5, 1.0, 8),
    (1.5, 1.5, 9),
];

/// The parameters an axis can vary, by their scenario-file names.
pub(crate) const PARAMS: [(&str, &str, ParamKind); 15] = [
    ("rho", "plant", ParamKind::Plant),
    ("G", "plant", ParamKind::Plant),
    ("gamma", "plant", ParamKind::Plant),
    ("L", "plant", ParamKind::Plant),
    ("I", "plant", ParamKind::Plant),
    ("J1", "plant", ParamKind::Plant),
    ("J2", "plant", ParamKind::Plant),
    ("beta", "plant", ParamKind::Plant),
    ("tau_co", "friction", ParamKind::Plant),
    ("tau_vi", "friction", ParamKind::Plant),
    ("tau_st", "friction", ParamKind::Plant),
    ("b_sb", "friction", ParamKind::Plant),
    ("tanh_steepness", "friction", ParamKind::Plant),
    ("design_slope", "design", ParamKind::Design),
    ("operating_speed", "design", ParamKind::Design),
];

fn param_mut<'a>(sc: &'a mut Scenario, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "rho" => &mut sc.plant.rho,
        "G" => &mut sc.plant.g,
        "gamma" => &mut sc.plant.gamma,
        "L" => &mut sc.plant.l,
        "I" => &mut sc.plant.i,
        "J1" => &mut sc.plant.j1,
        "J2" => &mut sc.plant.j2,
        "beta" => &mut sc.plant.beta,
        "tau_co" => &mut sc.friction.tau_co,
        "tau_vi" => &mut sc.friction.tau_vi,
        "tau_st" => &mut sc.friction.tau_st,
        "b_sb" => &mut sc.friction.b_sb,
        "tanh_steepness" => &mut sc.friction.tanh_steepness,
        "design_slope" => &mut sc.design.design_slope,
        "operating_speed" => &mut sc.design.operating_speed,
        _ => return None,
    })
}

/// An L_d of (23) to evaluate on the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LdChoice {
    pub name: String,
    /// Factors, each a polynomial with the highest power first (as `design.ld_factors`).
    pub factors: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LdFile {
    ld: Vec<LdChoice>,
}

/// Reads the designs of `--compare-ld`: a TOML file with one or more `[[ld]]` tables, each
/// with `name` and `factors`.
pub fn read_ld_file(path: &std::path::Path) -> Result<Vec<LdChoice>> {
    let text = std::fs::read_to_string(path).map_err(|e| crate::error::read_error("the L_d file", path, e))?;
    let f: LdFile = toml::from_str(&text).map_err(|e| Error::Parse { path: path.display().to_string(), source: e })?;
    if f.ld.is_empty() {
        return Err(invalid("ld", path.display(), "lists no [[ld]] table"));
    }
    Ok(f.ld)
}

/// Linear verdicts at a point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearVerdict {
    /// Stable k_P intervals of the PI loop (16) with the scenario's T_I [N m s/rad]
    /// (`null` upper end: unbounded).
    pub pi_stable: Vec<(f64, Option<f64>)>,
    /// Whether the scenario's k_P is in a stable interval.
    pub pi_stable_at_kp: bool,
    /// k* of the full-order loop on P̃ = P + F: stable for k > k* (`null`: no such k).
    pub k_star_full: Option<f64>,
    /// RHP zeros of the full-order P̃ (0: minimum phase; `null`: no PFC design).
    pub rhp_zeros: Option<i32>,
    /// Why there is no PFC design at this point, if there is none.
    pub design_error: Option<String>,
    /// Why the linear analysis failed at this point, if it did.
    pub error: Option<String>,
}

/// One point of the design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Index in the design (grid: row-major, the last axis fastest).
    pub index: usize,
    /// Grid indices, one per axis (empty for a sampled design).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub grid: Vec<usize>,
    /// Factors on the axes' nominal values, one per axis.
    pub factors: Vec<f64>,
    /// The parameter values, one per axis.
    pub values: Vec<f64>,
    pub linear: LinearVerdict,
    /// `None` if the simulation could not run (then `sim_error` says why).
    pub sim: Option<SimVerdict>,
    pub sim_error: Option<String>,
}

/// The atlas of one L_d.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignAtlas {
    pub name: String,
    pub ld_factors: Vec<Vec<f64>>,
    pub points: Vec<Point>,
}

/// An atlas (or a shard of one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Atlas {
    pub scenario: String,
    /// Full grid or sampled design.
    pub sampling: Sampling,
    /// The axes (grid) or parameter ranges (sampled), 1 or more.
    pub axes: Vec<Axis>,
    /// Points of the full design.
    pub total_points: usize,
    /// The shard this file holds (`null`: all points).
    pub shard: Option<Shard>,
    /// The scenario, so that a merged atlas says what it was computed from.
    pub scenario_toml: String,
    pub designs: Vec<DesignAtlas>,
}
