//! Computing an atlas: every point of the design (or of the shard) in parallel, each
//! independent and deterministic.

use super::journal::Journal;
use super::spec::{design_points, DesignPoint};
use super::{param_mut, Atlas, Axis, DesignAtlas, LdChoice, LinearVerdict, ParamKind, Point, Sampling, Shard};
use crate::analysis;
use crate::error::{invalid, Error, Result};
use crate::scenario::Scenario;
use crate::sim::verdict::sim_verdict;
use crate::sim::{self, closed_loop::Controller};
use rayon::prelude::*;

/// Settings of an atlas run.
#[derive(Debug, Clone)]
pub struct AtlasSpec {
    /// Full grid or sampled design.
    pub sampling: Sampling,
    /// Grid axes ([`Axis::parse`]) or, for a sampled design, ranges ([`Axis::parse_range`]).
    pub axes: Vec<Axis>,
    pub shard: Option<Shard>,
    /// Extra L_d to compare with the scenario's.
    pub compare: Vec<LdChoice>,
    /// Worker threads (None: rayon's default).
    pub jobs: Option<usize>,
}

impl AtlasSpec {
    /// A full grid over `axes`, all points, no extra design, rayon's threads.
    pub fn grid(axes: Vec<Axis>) -> AtlasSpec {
        AtlasSpec { sampling: Sampling::Grid, axes, shard: None, compare: vec![], jobs: None }
    }
}

fn apply(sc: &mut Scenario, axis: &Axis, factor: f64, kinds: &[ParamKind]) {
    if kinds.contains(&axis.kind) {
        if let Some(v) = param_mut(sc, &axis.name) {
            *v = axis.nominal * factor;
        }
    }
}

/// The controller of the runs and the PFC design behind the linear verdicts.
#[derive(Debug, Clone)]
struct DesignCtx {
    ctrl: Controller,
    /// F and the sign of the λ-tracking law, or why the design failed.
    pfc: std::result::Result<(crate::design::pfc::Pfc, f64), String>,
}

fn design_ctx(sc: &Scenario) -> Result<DesignCtx> {
    let core = analysis::core(sc)?;
    let pfc = core.design.as_ref().map(|d| (d.pfc.clone(), d.aspr_reduced.feedback_sign())).map_err(|e| e.to_string());
    let ctrl = sim::controller_from_core(sc, &core)?;
    Ok(DesignCtx { ctrl, pfc })
}

fn linear_verdict(sc_point: &Scenario, ctx: &DesignCtx) -> Result<LinearVerdict> {
    let slope = analysis::design_slope(sc_point);
    let shaft = crate::model::shaft::Shaft::new(&sc_point.plant);
    let plant = shaft.velocity_realization(slope.kfr);
    let poles = plant.poles()?;
    let zeros = plant.zeros()?;
    let pi = analysis::pi_margins(&plant, &poles, &zeros, sc_point.controller.ti)?;
    let (k_star_full, rhp_zeros, design_error) = match &ctx.pfc {
        Ok((f, sign)) => {
            let m = analysis::pfc_margins(&plant, &poles, &zeros, f, *sign)?;
            (m.k_star(), Some(m.z_inf), None)
        }
        Err(e) => (None, None, Some(e.clone())),
    };
    Ok(LinearVerdict {
        pi_stable: pi.stable.iter().map(|&(a, b)| (a, b.is_finite().then_some(b))).collect(),
        pi_stable_at_kp: pi.is_stable_at(sc_point.controller.kp),
        k_star_full,
        rhp_zeros,
        design_error,
        error: None,
    })
}

fn eval_point(
    sc: &Scenario,
    axes: &[Axis],
    dp: &DesignPoint,
    nominal: &Option<DesignCtx>,
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<Point> {
    let factors = dp.factors.clone();
    let values: Vec<f64> = axes.iter().zip(&factors).map(|(a, f)| a.nominal * f).collect();
    // the design sees only design-axis changes; the plant all of them
    let mut sc_design = sc.clone();
    let mut sc_point = sc.clone();
    for (a, &f) in axes.iter().zip(&factors) {
        apply(&mut sc_design, a, f, &[ParamKind::Design]);
        apply(&mut sc_point, a, f, &[ParamKind::Plant, ParamKind::Design]);
    }
    let ctx = match nominal {
        Some(c) => Ok(c.clone()),
        None => sc_design.validate().and_then(|_| design_ctx(&sc_design)),
    };
    let fail = |e: &Error| LinearVerdict {
        pi_stable: vec![],
        pi_stable_at_kp: false,
        k_star_full: None,
        rhp_zeros: None,
        design_error: None,
        error: Some(e.to_string()),
    };
    let (linear, sim, sim_error) = match (sc_point.validate(), ctx) {
        (Err(e), _) | (Ok(()), Err(e)) => (fail(&e), None, Some(e.to_string())),
        (Ok(()), Ok(ctx)) => {
            let linear = linear_verdict(&sc_point, &ctx).unwrap_or_else(|e| fail(&e));
            let (s, se) = match sim::simulate_cancellable(&sc_point, ctx.ctrl, "point", cancel) {
                Ok(r) => {
                    let mut v = sim_verdict(&r);
                    if v.margin.is_none() {
                        // the run could not linearize its end state: the design point's k*
                        v.margin = linear.k_star_full.filter(|k| *k > 0.0).map(|k| v.k_final / k);
                    }
                    (Some(v), None)
                }
                Err(Error::Cancelled) => return Err(Error::Cancelled),
                Err(e) => (None, Some(e.to_string())),
            };
            (linear, s, se)
        }
    };
    Ok(Point { index: dp.index, grid: dp.grid.clone(), factors, values, linear, sim, sim_error })
}

/// Computes the atlas (or the spec's shard of it).
///
/// # Example
///
/// The paper's design on two load inertias, J₂ × 0.9 and × 1.1, at loose tolerances:
///
/// ```
/// use pfclab::atlas::{self, AtlasSpec, Axis};
/// use pfclab::scenario::Scenario;
///
/// let mut sc = Scenario::paper();
/// (sc.sim.rtol, sc.sim.atol, sc.sim.t_end) = (1e-3, 1e-4, 20.0);
/// let spec = AtlasSpec::grid(vec![Axis::parse("J2=0.9:1.1:2", &sc)?]);
/// let a = atlas::compute(&sc, &spec)?;
/// assert_eq!(a.designs[0].points.len(), 2);
/// for p in &a.designs[0].points {
///     println!("J2 × {}: {}", p.factors[0], atlas::verdict_of(p));
/// }
/// # Ok::<(), pfclab::Error>(())
/// ```
pub fn compute(sc: &Scenario, spec: &AtlasSpec) -> Result<Atlas> {
    compute_with_progress(sc, spec, &|| {})
}

/// [`compute`], calling `done` once after each point (of every design) is finished, from
/// the worker threads (for a progress display).
pub fn compute_with_progress(sc: &Scenario, spec: &AtlasSpec, done: &(dyn Fn() + Sync)) -> Result<Atlas> {
    compute_cancellable(sc, spec, done, &|| false)
}

/// [`compute_with_progress`] that stops with [`Error::Cancelled`] as soon as `cancel()` says
/// so: it is asked before each point and during each point's simulation.
pub fn compute_cancellable(
    sc: &Scenario,
    spec: &AtlasSpec,
    done: &(dyn Fn() + Sync),
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<Atlas> {
    compute_inner(sc, spec, done, cancel, None)
}

/// [`compute_with_progress`] with a journal ([`super::journal`]): the points an earlier run
/// finished are taken from it, every new one is recorded in it as soon as it is done.
pub fn compute_journaled(
    sc: &Scenario,
    spec: &AtlasSpec,
    done: &(dyn Fn() + Sync),
    journal: &Journal,
) -> Result<Atlas> {
    compute_inner(sc, spec, done, &|| false, Some(journal))
}

/// The designs of a study: the scenario's L_d, then those to compare.
fn designs_of(sc: &Scenario, spec: &AtlasSpec) -> Vec<LdChoice> {
    let mut designs = vec![LdChoice { name: "scenario".into(), factors: sc.design.ld_factors.clone() }];
    designs.extend(spec.compare.iter().cloned());
    designs
}

/// The atlas of the study without its points (what its file's header says: the scenario,
/// the design, the axes, the L_d list and the shard).
pub fn empty_atlas(sc: &Scenario, spec: &AtlasSpec) -> Result<Atlas> {
    let total = super::spec::check_design(&spec.sampling, &spec.axes)?;
    Ok(Atlas {
        scenario: sc.name.clone(),
        sampling: spec.sampling,
        axes: spec.axes.clone(),
        total_points: total,
        shard: spec.shard,
        scenario_toml: sc.to_toml().unwrap_or_default(),
        designs: designs_of(sc, spec)
            .into_iter()
            .map(|d| DesignAtlas { name: d.name, ld_factors: d.factors, points: vec![] })
            .collect(),
    })
}

fn compute_inner(
    sc: &Scenario,
    spec: &AtlasSpec,
    done: &(dyn Fn() + Sync),
    cancel: &(dyn Fn() -> bool + Sync),
    journal: Option<&Journal>,
) -> Result<Atlas> {
    sc.validate()?;
    let mut atlas = empty_atlas(sc, spec)?;
    let points = design_points(&spec.sampling, &spec.axes, |i| spec.shard.is_none_or(|s| s.owns(i)))?;
    let designs = designs_of(sc, spec);
    let has_design_axis = spec.axes.iter().any(|a| a.kind == ParamKind::Design);
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(j) = spec.jobs {
            if j == 0 {
                return Err(invalid("--jobs", j, "needs at least 1 thread"));
            }
            b = b.num_threads(j);
        }
        b.build().map_err(|e| Error::Threads(std::sync::Arc::new(e)))?
    };
    for (k, d) in designs.into_iter().enumerate() {
        let mut sc_d = sc.clone();
        sc_d.design.ld_factors = d.factors.clone();
        // a plant-only grid shares one controller, designed once for the nominal plant
        let nominal = if has_design_axis {
            None
        } else {
            Some(
                design_ctx(&sc_d)
                    .map_err(|e| Error::NeedsDesign { what: format!("design '{}'", d.name), source: Box::new(e) })?,
            )
        };
        let pts: Vec<Point> = pool.install(|| {
            points
                .par_iter()
                .map(|dp| {
                    if let Some(p) = journal.and_then(|j| j.finished(k, dp.index)) {
                        done();
                        return Ok(p);
                    }
                    if cancel() {
                        return Err(Error::Cancelled);
                    }
                    let p = eval_point(&sc_d, &spec.axes, dp, &nominal, cancel)?;
                    if let Some(j) = journal {
                        j.record(k, &p)?;
                    }
                    done();
                    Ok(p)
                })
                .collect::<Result<Vec<Point>>>()
        })?;
        atlas.designs[k].points = pts;
    }
    Ok(atlas)
}
