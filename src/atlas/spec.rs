//! What an atlas computes: its axes (grid axes `NAME=FROM:TO:COUNT` or sampled ranges
//! `NAME=FROM:TO`), its sampling (full grid, Sobol, Latin hypercube), the shard, and the
//! points of the design that a shard owns.

use super::{param_mut, ParamKind, PARAMS};
use crate::error::{invalid, Error, Result};
use crate::scenario::Scenario;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Points per grid axis at most.
pub const MAX_COUNT: usize = 1000;

/// Grid axes at most (a full grid over more dimensions is too large: sample it instead).
pub const MAX_AXES: usize = 6;

/// Points of one atlas at most (grid or sampled design), 10⁷.
pub const MAX_POINTS: usize = 10_000_000;

/// One parameter of the study: factors from `from` to `to` (inclusive) on the scenario's
/// value of `name`, either a grid axis of `count` evenly spaced factors or (count `None`) a
/// range a sampled design draws its factors from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Scenario-file name (without its table), e.g. "tau_st".
    pub name: String,
    pub kind: ParamKind,
    /// Smallest factor on the nominal value.
    pub from: f64,
    /// Largest factor on the nominal value.
    pub to: f64,
    /// Grid points along the axis; `None` for a sampled range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<usize>,
    /// The scenario's (nominal) value, in the unit of the scenario file.
    pub nominal: f64,
}

impl Axis {
    /// Parses a grid axis `NAME=FROM:TO:COUNT` (NAME may carry its table: `friction.tau_st`).
    pub fn parse(spec: &str, sc: &Scenario) -> Result<Axis> {
        parse_axis(spec, sc, "--grid", true)
    }

    /// Parses a sampled range `NAME=FROM:TO` (`--param`; FROM < TO).
    pub fn parse_range(spec: &str, sc: &Scenario) -> Result<Axis> {
        parse_axis(spec, sc, "--param", false)
    }

    /// The factors along a grid axis (empty for a sampled range).
    pub fn factors(&self) -> Vec<f64> {
        match self.count {
            None | Some(0) => vec![],
            Some(1) => vec![self.from],
            Some(c) => (0..c).map(|i| self.from + (self.to - self.from) * i as f64 / (c - 1) as f64).collect(),
        }
    }
}

fn parse_axis(spec: &str, sc: &Scenario, flag: &str, grid: bool) -> Result<Axis> {
    let form = if grid { "NAME=FROM:TO:COUNT, e.g. tau_st=0.5:1.5:41" } else { "NAME=FROM:TO, e.g. tau_st=0.5:1.5" };
    let bad = |why: &str| invalid(flag, spec, why);
    let (name, range) = spec.split_once('=').ok_or_else(|| bad(&format!("must be {form}")))?;
    let name = name.trim();
    let short = name.rsplit('.').next().unwrap_or(name);
    let Some(&(pname, table, kind)) =
        PARAMS.iter().find(|p| p.0 == short && (name == short || name == format!("{}.{}", p.1, p.0)))
    else {
        let names: Vec<String> = PARAMS.iter().map(|p| format!("{}.{}", p.1, p.0)).collect();
        return Err(bad(&format!("unknown parameter '{name}'; known: {}", names.join(", "))));
    };
    let parts: Vec<&str> = range.split(':').collect();
    if parts.len() != if grid { 3 } else { 2 } {
        return Err(bad(if grid {
            "the range must be FROM:TO:COUNT"
        } else {
            "the range must be FROM:TO (a sampled design has no COUNT)"
        }));
    }
    let num = |s: &str, what: &str| s.trim().parse::<f64>().map_err(|_| bad(&format!("{what} '{s}' is not a number")));
    let from = num(parts[0], "FROM")?;
    let to = num(parts[1], "TO")?;
    if !(from.is_finite() && to.is_finite()) || from <= 0.0 || to <= 0.0 {
        return Err(bad("FROM and TO are factors on the scenario's value and must be > 0"));
    }
    let count = if grid {
        let count: usize =
            parts[2].trim().parse().map_err(|_| bad(&format!("COUNT '{}' is not a whole number", parts[2])))?;
        if count == 0 || count > MAX_COUNT {
            return Err(bad(&format!("COUNT must be 1 … {MAX_COUNT}")));
        }
        if count == 1 && from != to {
            return Err(bad("COUNT = 1 needs FROM = TO"));
        }
        if from > to {
            return Err(bad("needs FROM <= TO (maps put the largest value at the top)"));
        }
        Some(count)
    } else {
        if from >= to {
            return Err(bad("needs FROM < TO (for a fixed value, set it in the scenario)"));
        }
        None
    };
    let mut probe = sc.clone();
    let nominal = *param_mut(&mut probe, pname).ok_or_else(|| bad("unknown parameter"))?;
    if nominal == 0.0 || !nominal.is_finite() {
        return Err(bad(&format!(
            "the scenario's {table}.{pname} is {nominal}: factors on it would not change anything"
        )));
    }
    if !(nominal * from).is_finite() || !(nominal * to).is_finite() {
        return Err(bad("the factors times the scenario's value overflow"));
    }
    // a design parameter the scenario's linearization does not use would give identical rows
    use crate::scenario::Linearize;
    match (pname, sc.design.linearize) {
        ("design_slope", Linearize::OperatingSpeed) => {
            return Err(bad("the scenario linearizes at design.operating_speed (design.linearize = \"operating_speed\"), so design_slope has no effect"))
        }
        ("operating_speed", Linearize::DesignSlope) => {
            return Err(bad("the scenario linearizes at design.design_slope (design.linearize = \"design_slope\"), so operating_speed has no effect"))
        }
        _ => {}
    }
    Ok(Axis { name: pname.to_string(), kind, from, to, count, nominal })
}

/// How the points of an atlas are placed in the box of its axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Sampling {
    /// The full grid of the axes' factors, row-major (the last axis varies fastest).
    Grid,
    /// `points` points of a Sobol sequence (Joe–Kuo direction numbers), digitally shifted by
    /// a random shift per parameter drawn from `seed` (ChaCha8), so that a seed gives one
    /// reproducible randomized quasi-Monte Carlo design.
    Sobol { points: usize, seed: u64 },
    /// A Latin hypercube of `points` points: along each parameter one point in each of
    /// `points` equal strata, jittered inside it, strata paired at random (ChaCha8 from `seed`).
    Lhs { points: usize, seed: u64 },
}

impl Sampling {
    /// Parses `--sample` (`sobol:N` or `lhs:N`) with its `--seed`.
    pub fn parse(spec: &str, seed: u64) -> Result<Sampling> {
        let bad = |why: &str| invalid("--sample", spec, why);
        let (method, n) = spec.split_once(':').ok_or_else(|| bad("must be sobol:N or lhs:N, e.g. sobol:4096"))?;
        let points: usize = n.trim().parse().map_err(|_| bad(&format!("N '{n}' is not a whole number")))?;
        if points == 0 || points > MAX_POINTS {
            return Err(bad(&format!("N must be 1 … {MAX_POINTS}")));
        }
        match method.trim() {
            "sobol" => Ok(Sampling::Sobol { points, seed }),
            "lhs" => Ok(Sampling::Lhs { points, seed }),
            m => Err(bad(&format!("unknown method '{m}': sobol or lhs"))),
        }
    }

    /// Whether this is a full grid.
    pub(crate) fn is_grid(&self) -> bool {
        matches!(self, Sampling::Grid)
    }

    /// One line saying what the design is.
    pub(crate) fn describe(&self) -> String {
        match self {
            Sampling::Grid => "full grid".into(),
            Sampling::Sobol { points, seed } => format!("Sobol design of {points} points (seed {seed})"),
            Sampling::Lhs { points, seed } => format!("Latin hypercube of {points} points (seed {seed})"),
        }
    }
}

/// Checks that `axes` fit `sampling` and returns the number of points of the design.
pub fn check_design(sampling: &Sampling, axes: &[Axis]) -> Result<usize> {
    let flag = if sampling.is_grid() { "--grid" } else { "--param" };
    if axes.is_empty() {
        return Err(invalid(flag, "", "give at least one axis"));
    }
    for (k, a) in axes.iter().enumerate() {
        if axes[..k].iter().any(|b| b.name == a.name) {
            return Err(invalid(flag, &a.name, "two axes vary the same parameter"));
        }
        if !PARAMS.iter().any(|p| p.0 == a.name && p.2 == a.kind) {
            return Err(invalid(flag, &a.name, "unknown parameter"));
        }
        if !(a.from.is_finite()
            && a.to.is_finite()
            && a.from > 0.0
            && a.from <= a.to
            && a.nominal.is_finite()
            && a.nominal != 0.0)
        {
            return Err(invalid(
                flag,
                &a.name,
                &format!(
                    "needs finite factors 0 < FROM <= TO on a finite, non-zero value (got {} … {} of {})",
                    a.from, a.to, a.nominal
                ),
            ));
        }
    }
    match sampling {
        Sampling::Grid => {
            if axes.len() > MAX_AXES {
                return Err(invalid("--grid", axes.len(), &format!("a full grid takes 1 … {MAX_AXES} axes; sample more dimensions with --sample sobol:N / lhs:N and --param")));
            }
            let mut total: usize = 1;
            for a in axes {
                let c = match a.count {
                    Some(c) if (1..=MAX_COUNT).contains(&c) => c,
                    c => return Err(invalid("--grid", &a.name, &format!("needs 1 … {MAX_COUNT} points (got {c:?})"))),
                };
                total = total.checked_mul(c).filter(|&t| t <= MAX_POINTS).ok_or_else(|| {
                    invalid(
                        "--grid",
                        &a.name,
                        &format!(
                            "the grid has more than {MAX_POINTS} points; sample it with --sample sobol:N or lhs:N"
                        ),
                    )
                })?;
            }
            Ok(total)
        }
        Sampling::Sobol { points, .. } | Sampling::Lhs { points, .. } => {
            if let Some(a) = axes.iter().find(|a| a.count.is_some()) {
                return Err(invalid(
                    "--param",
                    &a.name,
                    "a sampled design takes ranges NAME=FROM:TO (--param), not grid axes",
                ));
            }
            if let Some(a) = axes.iter().find(|a| a.from >= a.to) {
                return Err(invalid("--param", &a.name, "needs FROM < TO"));
            }
            if *points == 0 || *points > MAX_POINTS {
                return Err(invalid("--sample", points, &format!("needs 1 … {MAX_POINTS} points")));
            }
            Ok(*points)
        }
    }
}

/// A point of the design: its index, its grid indices (empty for a sampled design) and its
/// factors, one per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignPoint {
    pub index: usize,
    pub grid: Vec<usize>,
    pub factors: Vec<f64>,
}

/// The grid indices of point `index` of a row-major grid with these counts.
pub fn grid_indices(counts: &[usize], index: usize) -> Vec<usize> {
    let mut rest = index;
    let mut idx = vec![0; counts.len()];
    for (k, &c) in counts.iter().enumerate().rev() {
        let c = c.max(1);
        idx[k] = rest % c;
        rest /= c;
    }
    idx
}

/// The points of the design that `owns` selects, in index order. Deterministic: a point
/// has the same factors whichever shard computes it.
pub fn design_points(sampling: &Sampling, axes: &[Axis], owns: impl Fn(usize) -> bool) -> Result<Vec<DesignPoint>> {
    let total = check_design(sampling, axes)?;
    let scale = |a: &Axis, u: f64| a.from + (a.to - a.from) * u;
    Ok(match *sampling {
        Sampling::Grid => {
            let counts: Vec<usize> = axes.iter().map(|a| a.count.unwrap_or(1)).collect();
            let factors: Vec<Vec<f64>> = axes.iter().map(Axis::factors).collect();
            (0..total)
                .filter(|&i| owns(i))
                .map(|index| {
                    let grid = grid_indices(&counts, index);
                    let f = grid.iter().zip(&factors).map(|(&g, fs)| fs[g]).collect();
                    DesignPoint { index, grid, factors: f }
                })
                .collect()
        }
        Sampling::Sobol { points, seed } => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let shifts: Vec<u32> = axes.iter().map(|_| rng.random()).collect();
            let params = sobol::params::JoeKuoD6::minimal();
            let seq = sobol::Sobol::<u32>::new(axes.len(), &params);
            seq.take(points)
                .enumerate()
                .filter(|(i, _)| owns(*i))
                .map(|(index, v)| {
                    let f = axes
                        .iter()
                        .zip(v.iter().zip(&shifts))
                        .map(|(a, (&x, &s))| scale(a, f64::from(x ^ s) / 4_294_967_296.0))
                        .collect();
                    DesignPoint { index, grid: vec![], factors: f }
                })
                .collect()
        }
        Sampling::Lhs { points, seed } => {
            // every stratum and jitter is drawn for every point, in the same order whatever
            // the shard, but only the owned points are kept
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let owned: Vec<usize> = (0..points).filter(|&i| owns(i)).collect();
            let mut slot = vec![usize::MAX; points];
            for (s, &i) in owned.iter().enumerate() {
                slot[i] = s;
            }
            let d = axes.len();
            let mut u = vec![0.0; owned.len() * d];
            let mut perm: Vec<usize> = (0..points).collect();
            for k in 0..d {
                perm.shuffle(&mut rng);
                for (i, &stratum) in perm.iter().enumerate() {
                    let jitter: f64 = rng.random();
                    if slot[i] != usize::MAX {
                        u[slot[i] * d + k] = (stratum as f64 + jitter) / points as f64;
                    }
                }
            }
            owned
                .iter()
                .enumerate()
                .map(|(s, &index)| DesignPoint {
                    index,
                    grid: vec![],
                    factors: axes.iter().enumerate().map(|(k, a)| scale(a, u[s * d + k]).min(a.to)).collect(),
                })
                .collect()
        }
    })
}

/// `K/N`: compute only shard K (1-based) of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// Parses `K/N`.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = |why: &str| invalid("--shard", s, why);
        let (k, n) = s.split_once('/').ok_or_else(|| bad("must be K/N, e.g. 3/8, or auto (in a Slurm job array)"))?;
        let k: usize = k.trim().parse().map_err(|_| bad("K is not a whole number"))?;
        let n: usize = n.trim().parse().map_err(|_| bad("N is not a whole number"))?;
        if n == 0 || k == 0 || k > n {
            return Err(bad("needs 1 <= K <= N"));
        }
        Ok(Shard { k, n })
    }

    /// The shard of this Slurm array task, from the environment as `var` reads it:
    /// K = SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN + 1, N = SLURM_ARRAY_TASK_COUNT (so an
    /// array `--array=0-15` or `--array=1-16` both give shards 1 … 16). The array must be
    /// contiguous (COUNT = MAX − MIN + 1): re-run single shards with `--shard K/N`.
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Result<Shard> {
        let get = |name: &str| -> Result<Option<usize>> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| invalid("--shard auto", format!("{name}={v}"), "is not a whole number")),
            }
        };
        let (Some(id), Some(count)) = (get("SLURM_ARRAY_TASK_ID")?, get("SLURM_ARRAY_TASK_COUNT")?) else {
            return Err(Error::Usage(
                "--shard auto: SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT are not set, so this is not a task of a Slurm job array \
                 (submit with `sbatch --array=1-N`, see deploy/slurm/atlas.sbatch); outside Slurm give --shard K/N"
                    .into(),
            ));
        };
        let min = get("SLURM_ARRAY_TASK_MIN")?.unwrap_or(1);
        if let Some(max) = get("SLURM_ARRAY_TASK_MAX")? {
            if max < min || max - min + 1 != count {
                return Err(invalid(
                    "--shard auto",
                    format!("array {min}-{max} with {count} tasks"),
                    "is not a contiguous array --array=MIN-MAX, so the task ID does not number the shards; give --shard K/N (the template does with PFCLAB_SHARDS=N)",
                ));
            }
        }
        if id < min || id - min + 1 > count {
            return Err(invalid(
                "--shard auto",
                format!("SLURM_ARRAY_TASK_ID={id}"),
                &format!("is outside the array (MIN {min}, {count} tasks)"),
            ));
        }
        Shard::parse(&format!("{}/{count}", id - min + 1))
    }

    /// Whether grid point `index` belongs to this shard (round robin: neighbouring points,
    /// which cost about the same, go to different shards).
    pub fn owns(&self, index: usize) -> bool {
        self.n > 0 && index % self.n == self.k.wrapping_sub(1)
    }
}
