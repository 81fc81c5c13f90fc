//! What an atlas says: per design the share of each verdict, the linear shares and worst
//! measures, a marginal table per parameter (the verdict shares in bins along it, over all
//! other parameters), a character map of a chosen pair of axes (a slice or a marginal) and
//! the worst points; and the CSV.
//!
//! A point's outcome is its [`Verdict`] ([`super::SimVerdict::verdict`]), or
//! [`Outcome::NotSimulated`] for a point that could not run; the tables show the outcomes
//! that occur, most frequent first.

use super::{Atlas, Axis, DesignAtlas, Point, Sampling};
use crate::error::{invalid, Result};
use crate::linear::poly::fmt_g;
use crate::sim::verdict::Verdict;
use std::collections::HashMap;
use std::fmt::Write as _;

/// What an atlas point came to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The simulation ran and this is its verdict.
    Verdict(Verdict),
    /// The simulation could not run (see [`Point::sim_error`]).
    NotSimulated,
}

impl Outcome {
    /// The word in the tables, maps and CSV (`not-simulated` for [`Outcome::NotSimulated`]).
    pub fn word(self) -> &'static str {
        match self {
            Outcome::Verdict(v) => v.word(),
            Outcome::NotSimulated => NOT_SIMULATED,
        }
    }

    /// The point is simulated and stable.
    pub fn is_stable(self) -> bool {
        self == Outcome::Verdict(Verdict::Stable)
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.word())
    }
}

/// The word of [`Outcome::NotSimulated`].
pub const NOT_SIMULATED: &str = "not-simulated";

/// The outcome of a point.
pub fn verdict_of(p: &Point) -> Outcome {
    p.sim.as_ref().map_or(Outcome::NotSimulated, |s| Outcome::Verdict(s.verdict))
}

/// The outcomes of these points, most frequent first (ties by word).
pub fn verdict_words<'a>(points: impl IntoIterator<Item = &'a Point>) -> Vec<Outcome> {
    let mut n: HashMap<Outcome, usize> = HashMap::new();
    for p in points {
        *n.entry(verdict_of(p)).or_default() += 1;
    }
    let mut v: Vec<(Outcome, usize)> = n.into_iter().collect();
    v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.word().cmp(b.0.word())));
    v.into_iter().map(|(w, _)| w).collect()
}

fn all_words(a: &Atlas) -> Vec<Outcome> {
    verdict_words(a.designs.iter().flat_map(|d| d.points.iter()))
}

/// How a map shows a pair of axes of a larger design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewMode {
    /// Only the points where every other axis is at its nominal grid value (factor 1), or
    /// at its middle grid value if the grid does not hold 1 (grids only).
    Slice,
    /// Every point, binned by the two axes: a cell shows the share over the other axes.
    Marginal,
}

/// A chosen pair of axes (or one axis) for the map and the Rerun view.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct View {
    /// Axis (index into [`Atlas::axes`]) along the rows (top: largest).
    pub rows: usize,
    /// Axis along the columns (`None`: a one-axis atlas, one column).
    pub cols: Option<usize>,
    pub mode: ViewMode,
    /// Cells along a sampled parameter (a grid axis has one cell per grid value), and bins
    /// of the marginal tables.
    pub bins: usize,
}

/// Bins of the marginal tables and of a sampled parameter in a map, by default.
pub const DEFAULT_BINS: usize = 10;

impl View {
    /// The first two axes; a slice for a grid, a marginal for a sampled design.
    pub fn default_for(a: &Atlas) -> View {
        View {
            rows: 0,
            cols: (a.axes.len() > 1).then_some(1),
            mode: if a.sampling.is_grid() { ViewMode::Slice } else { ViewMode::Marginal },
            bins: DEFAULT_BINS,
        }
    }

    /// Parses `--view A,B` (axis names; `A` alone for one axis), `--view-as slice|marginal`
    /// and `--bins`, each optional.
    pub fn parse(a: &Atlas, axes: Option<&str>, mode: Option<&str>, bins: Option<usize>) -> Result<View> {
        let mut v = View::default_for(a);
        if let Some(spec) = axes {
            let names: Vec<&str> = spec.split(',').map(str::trim).collect();
            let find = |n: &str| {
                let short = n.rsplit('.').next().unwrap_or(n);
                a.axes.iter().position(|x| x.name == short).ok_or_else(|| {
                    invalid(
                        "--view",
                        spec,
                        &format!(
                            "'{n}' is not an axis of this atlas ({})",
                            a.axes.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join(", ")
                        ),
                    )
                })
            };
            match names.as_slice() {
                [r] => {
                    v.rows = find(r)?;
                    v.cols = None;
                }
                [r, c] => {
                    v.rows = find(r)?;
                    v.cols = Some(find(c)?);
                    if v.cols == Some(v.rows) {
                        return Err(invalid("--view", spec, "needs two different axes"));
                    }
                }
                _ => return Err(invalid("--view", spec, "must be A,B (two axis names) or A")),
            }
        }
        if let Some(m) = mode {
            v.mode = match m.trim() {
                "slice" if !a.sampling.is_grid() => {
                    return Err(invalid(
                        "--view-as",
                        m,
                        "a sampled design has no slice (its points are scattered): use marginal",
                    ))
                }
                "slice" => ViewMode::Slice,
                "marginal" => ViewMode::Marginal,
                _ => return Err(invalid("--view-as", m, "must be slice or marginal")),
            };
        }
        if let Some(b) = bins {
            if !(1..=super::MAX_COUNT).contains(&b) {
                return Err(invalid("--bins", b, &format!("must be 1 … {}", super::MAX_COUNT)));
            }
            v.bins = b;
        }
        Ok(v)
    }
}

/// Cells of an axis in a view: grid values, or equal bins of a sampled range.
fn cells_along(a: &Axis, bins: usize) -> usize {
    a.count.unwrap_or(bins).max(1)
}

/// The bin of `f` among `nb` equal bins of the axis' range.
fn bin_of(f: f64, a: &Axis, nb: usize) -> usize {
    let u = if a.to > a.from { (f - a.from) / (a.to - a.from) } else { 0.0 };
    ((u * nb as f64).floor().max(0.0) as usize).min(nb.saturating_sub(1))
}

/// The cell of point `p` along axis `k` in a view (grid index or bin).
fn cell_of(a: &Atlas, p: &Point, k: usize, bins: usize) -> Option<usize> {
    let ax = a.axes.get(k)?;
    match ax.count {
        Some(c) => p.grid.get(k).copied().filter(|&g| g < c),
        None => p.factors.get(k).map(|&f| bin_of(f, ax, bins.max(1))),
    }
}

/// Factor range (lo, hi) of cell `c` of axis `k`.
fn cell_range(ax: &Axis, c: usize, bins: usize) -> (f64, f64) {
    match ax.count {
        Some(_) => {
            let f = ax.factors().get(c).copied().unwrap_or(f64::NAN);
            (f, f)
        }
        None => {
            let w = (ax.to - ax.from) / bins.max(1) as f64;
            (ax.from + w * c as f64, ax.from + w * (c + 1) as f64)
        }
    }
}

/// The points of a design arranged on the cells of a view.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewGrid {
    pub nrows: usize,
    pub ncols: usize,
    pub mode: ViewMode,
    /// Per cell, row-major from the smallest row value (`r * ncols + c`), the indices into
    /// the design's points that fall in it.
    pub cells: Vec<Vec<usize>>,
    /// Factor range of each row and column cell (equal ends for a grid value).
    pub row_range: Vec<(f64, f64)>,
    pub col_range: Vec<(f64, f64)>,
    /// What the view shows, in words: the slice's held axes, or what the marginal is over.
    pub what: String,
}

impl ViewGrid {
    /// The points of cell (r, c).
    pub fn cell(&self, r: usize, c: usize) -> &[usize] {
        self.cells.get(r * self.ncols + c).map_or(&[], |v| v.as_slice())
    }
}

/// The grid index a slice holds axis `ax` at: the grid value 1 (nominal), else the middle.
fn slice_index(ax: &Axis) -> (usize, &'static str) {
    let f = ax.factors();
    match f.iter().position(|x| (x - 1.0).abs() < 1e-9) {
        Some(i) => (i, "nominal"),
        None => (f.len() / 2, "middle"),
    }
}

/// Arranges the points of `d` on the cells of `v`.
pub fn view_grid(a: &Atlas, d: &DesignAtlas, v: &View) -> ViewGrid {
    let bins = v.bins.max(1);
    let ncell = |k: Option<usize>| k.and_then(|k| a.axes.get(k)).map_or(1, |ax| cells_along(ax, bins));
    let (nrows, ncols) = (ncell(Some(v.rows)), ncell(v.cols));
    let others: Vec<usize> = (0..a.axes.len()).filter(|&k| k != v.rows && Some(k) != v.cols).collect();
    let slice = v.mode == ViewMode::Slice && a.sampling.is_grid();
    let held: Vec<(usize, usize, &'static str)> = if slice {
        others
            .iter()
            .map(|&k| {
                let (i, why) = slice_index(&a.axes[k]);
                (k, i, why)
            })
            .collect()
    } else {
        vec![]
    };
    let mut cells = vec![Vec::new(); nrows * ncols];
    for (n, p) in d.points.iter().enumerate() {
        if held.iter().any(|&(k, i, _)| p.grid.get(k) != Some(&i)) {
            continue;
        }
        let Some(r) = cell_of(a, p, v.rows, bins) else { continue };
        let c = match v.cols {
            Some(k) => match cell_of(a, p, k, bins) {
                Some(c) => c,
                None => continue,
            },
            None => 0,
        };
        if r < nrows && c < ncols {
            cells[r * ncols + c].push(n);
        }
    }
    let range = |k: Option<usize>, n: usize| -> Vec<(f64, f64)> {
        match k.and_then(|k| a.axes.get(k)) {
            Some(ax) => (0..n).map(|c| cell_range(ax, c, bins)).collect(),
            None => vec![(1.0, 1.0)],
        }
    };
    let names =
        |ks: &[usize]| ks.iter().filter_map(|&k| a.axes.get(k)).map(|x| x.name.clone()).collect::<Vec<_>>().join(", ");
    let what = if others.is_empty() {
        "all points".to_string()
    } else if slice {
        let h: Vec<String> = held
            .iter()
            .map(|&(k, i, why)| {
                format!(
                    "{} ×{} ({why})",
                    a.axes[k].name,
                    fmt_g(a.axes[k].factors().get(i).copied().unwrap_or(f64::NAN), 4)
                )
            })
            .collect();
        format!("slice at {}", h.join(", "))
    } else {
        format!("marginal over {}", names(&others))
    };
    let what = if !a.sampling.is_grid() { format!("{what}; sampled parameters in {bins} bins") } else { what };
    ViewGrid {
        nrows,
        ncols,
        mode: if slice { ViewMode::Slice } else { ViewMode::Marginal },
        cells,
        row_range: range(Some(v.rows), nrows),
        col_range: range(v.cols, ncols),
        what,
    }
}

/// One bin of a marginal table.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginalBin {
    /// Factor range of the points in the bin (grid: its smallest and largest grid value).
    pub lo: f64,
    pub hi: f64,
    /// Points in the bin.
    pub points: usize,
    /// Points per verdict, in the order of [`Marginal::words`].
    pub counts: Vec<usize>,
}

impl MarginalBin {
    /// Share of verdict `k` of [`Marginal::words`] in the bin [%] (NaN for an empty bin).
    pub fn share_pct(&self, k: usize) -> f64 {
        if self.points == 0 {
            f64::NAN
        } else {
            100.0 * self.counts.get(k).copied().unwrap_or(0) as f64 / self.points as f64
        }
    }
}

/// How the verdict shares change along one parameter: the points in bins along it, over all
/// other parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Marginal {
    /// The axis (index into [`Atlas::axes`]).
    pub axis: usize,
    pub words: Vec<Outcome>,
    pub bins: Vec<MarginalBin>,
}

/// The marginal table of design `d` along axis `axis` with at most `bins` bins: a grid axis
/// of `count` values is cut into min(count, bins) groups of consecutive values (one value
/// each when count ≤ bins), a sampled range into `bins` equal bins. Verdict columns: `words`
/// (e.g. [`verdict_words`] of the atlas).
pub fn marginal(a: &Atlas, d: &DesignAtlas, axis: usize, bins: usize, words: &[Outcome]) -> Marginal {
    let bins = bins.max(1);
    let Some(ax) = a.axes.get(axis) else {
        return Marginal { axis, words: words.to_vec(), bins: vec![] };
    };
    let (nb, bin): (usize, Box<dyn Fn(&Point) -> Option<usize>>) = match ax.count {
        Some(c) => {
            let nb = c.min(bins).max(1);
            (nb, Box::new(move |p: &Point| p.grid.get(axis).filter(|&&g| g < c).map(|&g| g * nb / c)))
        }
        None => (bins, Box::new(move |p: &Point| p.factors.get(axis).map(|&f| bin_of(f, ax, bins)))),
    };
    let mut out: Vec<MarginalBin> = (0..nb)
        .map(|b| {
            let (lo, hi) = match ax.count {
                Some(c) => {
                    let f = ax.factors();
                    let idx: Vec<usize> = (0..c).filter(|g| g * nb / c == b).collect();
                    (idx.first().map_or(f64::NAN, |&i| f[i]), idx.last().map_or(f64::NAN, |&i| f[i]))
                }
                None => cell_range(ax, b, bins),
            };
            MarginalBin { lo, hi, points: 0, counts: vec![0; words.len()] }
        })
        .collect();
    for p in &d.points {
        if let Some(b) = bin(p).and_then(|b| out.get_mut(b)) {
            b.points += 1;
            if let Some(k) = words.iter().position(|&w| w == verdict_of(p)) {
                b.counts[k] += 1;
            }
        }
    }
    Marginal { axis, words: words.to_vec(), bins: out }
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

/// CSV with one row per design and point: the axes' factors and values, the verdict, its
/// margin, the linear verdicts and the measures.
pub fn csv(a: &Atlas) -> String {
    let mut s = String::new();
    let f: Vec<String> = a.axes.iter().map(|x| format!("{}_factor", x.name)).collect();
    let v: Vec<String> = a.axes.iter().map(|x| x.name.clone()).collect();
    let _ = writeln!(
        s,
        "design,index,{},{},verdict,margin,pi_stable_at_kp,pi_kp_lo,pi_kp_hi,k_star_full,rhp_zeros,bounded,stable,\
omega0_t_rise,omega0_t_settle,omega0_overshoot_pct,omegaL_t_rise,omegaL_t_settle,omegaL_overshoot_pct,t_adapted,k_final,k_final_above_k_star,note",
        f.join(","),
        v.join(",")
    );
    for d in &a.designs {
        for p in &d.points {
            let (lo, hi) = p.linear.pi_stable.first().map_or((None, None), |iv| (Some(iv.0), iv.1));
            let sim = p.sim.as_ref();
            let note = p
                .sim_error
                .clone()
                .or_else(|| sim.and_then(|s| s.note.clone()))
                .or_else(|| p.linear.error.clone())
                .or_else(|| p.linear.design_error.as_ref().map(|e| format!("no PFC design: {e}")))
                .unwrap_or_default();
            let above = match (sim, p.linear.k_star_full) {
                (Some(s), Some(k)) => (s.k_final > k).to_string(),
                _ => String::new(),
            };
            let join = |x: &[f64]| x.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",");
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
                d.name,
                p.index,
                join(&p.factors),
                join(&p.values),
                verdict_of(p),
                opt(sim.and_then(|s| s.margin)),
                p.linear.pi_stable_at_kp,
                opt(lo),
                opt(hi),
                opt(p.linear.k_star_full),
                p.linear.rhp_zeros.map_or(String::new(), |z| z.to_string()),
                sim.is_some_and(|s| s.bounded),
                sim.is_some_and(|s| s.verdict.is_stable()),
                opt(sim.and_then(|s| s.omega0_t_rise)),
                opt(sim.and_then(|s| s.omega0_t_settle)),
                sim.map_or(String::new(), |s| format!("{}", s.omega0_overshoot_pct)),
                opt(sim.and_then(|s| s.omegal_t_rise)),
                opt(sim.and_then(|s| s.omegal_t_settle)),
                sim.map_or(String::new(), |s| format!("{}", s.omegal_overshoot_pct)),
                opt(sim.and_then(|s| s.t_adapted)),
                sim.map_or(String::new(), |s| format!("{}", s.k_final)),
                above,
                note.replace('"', "'")
            );
        }
    }
    s
}

/// How bad a point is, for the worst-point lists: not simulated, then unbounded, then any
/// other verdict than stable, then by the margin k_final/k*_full and the overshoot.
fn severity(p: &Point) -> (u8, f64, f64) {
    match &p.sim {
        None => (3, 0.0, 0.0),
        Some(v) => {
            let class = if !v.bounded {
                2
            } else if !v.verdict.is_stable() {
                1
            } else {
                0
            };
            (class, v.margin.unwrap_or(0.0), v.omegal_overshoot_pct)
        }
    }
}

/// One line per axis: name, range, grid points, nominal value, kind.
fn axes_text(a: &Atlas) -> String {
    let mut s = String::new();
    for x in &a.axes {
        let pts = x.count.map_or("sampled".to_string(), |c| format!("{c} points"));
        let _ = writeln!(
            s,
            "  {:<16} ×{} … ×{} ({pts}) of {} ({:?})",
            x.name,
            fmt_g(x.from, 4),
            fmt_g(x.to, 4),
            fmt_g(x.nominal, 4),
            x.kind
        );
    }
    s
}

/// Summary with the default view ([`View::default_for`]).
pub fn summary_text(a: &Atlas) -> String {
    summary_with_view(a, &View::default_for(a))
}

/// Summary: the design and its axes; per L_d the share of each verdict, the linear shares
/// and worst measures; per L_d and parameter the marginal table; the map of `view`; the
/// five worst points per L_d.
pub fn summary_with_view(a: &Atlas, view: &View) -> String {
    let mut s = String::new();
    let design = match a.sampling {
        Sampling::Grid => format!("full grid over {} axes", a.axes.len()),
        _ => format!("{} over {} parameters", a.sampling.describe(), a.axes.len()),
    };
    let _ = writeln!(
        s,
        "atlas of '{}': {design}, {} points{}",
        a.scenario,
        a.total_points,
        a.shard.map_or(String::new(), |sh| format!(" (shard {}/{})", sh.k, sh.n))
    );
    s += &axes_text(a);
    let words = all_words(a);
    let _ = write!(s, "verdicts [% of the points]:\n{:<18} {:>7}", "design", "points");
    for w in &words {
        let _ = write!(s, " {:>w$}", w, w = w.word().len().max(7));
    }
    s.push('\n');
    for d in &a.designs {
        let _ = write!(s, "{:<18} {:>7}", d.name.chars().take(18).collect::<String>(), d.points.len());
        let np = d.points.len().max(1) as f64;
        for w in &words {
            let c = d.points.iter().filter(|p| verdict_of(p) == *w).count();
            let _ = write!(s, " {:>w$.1}", 100.0 * c as f64 / np, w = w.word().len().max(7));
        }
        s.push('\n');
    }
    let _ = writeln!(s, "linear verdicts and worst measures:");
    let _ = writeln!(
        s,
        "{:<18} {:>7} {:>11} {:>11} {:>10} {:>10} {:>12} {:>12} {:>10}",
        "design", "points", "P~ min-ph%", "PI @k_P ok%", "k>k*_full%", "max k/k*", "max OS_L %", "max Ts_L s", "max k"
    );
    for d in &a.designs {
        let np = d.points.len().max(1) as f64;
        let sims: Vec<&super::SimVerdict> = d.points.iter().filter_map(|p| p.sim.as_ref()).collect();
        let pct = |c: usize| 100.0 * c as f64 / np;
        let mp = d.points.iter().filter(|p| p.linear.error.is_none() && p.linear.rhp_zeros == Some(0)).count();
        let pi = d.points.iter().filter(|p| p.linear.pi_stable_at_kp).count();
        let above = d
            .points
            .iter()
            .filter(|p| matches!((&p.sim, p.linear.k_star_full), (Some(v), Some(k)) if v.k_final > k))
            .count();
        let max_m = sims.iter().filter_map(|v| v.margin).fold(f64::NAN, f64::max);
        let max_os = sims.iter().filter(|v| v.bounded).map(|v| v.omegal_overshoot_pct).fold(f64::NAN, f64::max);
        let max_ts = sims.iter().filter(|v| v.bounded).filter_map(|v| v.omegal_t_settle).fold(f64::NAN, f64::max);
        let max_k = sims.iter().map(|v| v.k_final).fold(f64::NAN, f64::max);
        let num = |x: f64, d: usize| if x.is_finite() { format!("{x:.d$}") } else { "-".into() };
        let _ = writeln!(
            s,
            "{:<18} {:>7} {:>11.1} {:>11.1} {:>10.1} {:>10} {:>12} {:>12} {:>10}",
            d.name.chars().take(18).collect::<String>(),
            d.points.len(),
            pct(mp),
            pct(pi),
            pct(above),
            num(max_m, 3),
            num(max_os, 2),
            num(max_ts, 2),
            if max_k.is_finite() { fmt_g(max_k, 4) } else { "-".into() }
        );
    }
    for d in &a.designs {
        s += &marginal_text(a, d, view.bins, &words);
    }
    for d in &a.designs {
        s += &stability_map_view(a, d, view);
    }
    for d in &a.designs {
        let mut worst: Vec<&Point> = d.points.iter().collect();
        worst.sort_by(|x, y| {
            let (a1, b1, c1) = severity(x);
            let (a2, b2, c2) = severity(y);
            a2.cmp(&a1).then(b2.total_cmp(&b1)).then(c2.total_cmp(&c1)).then(x.index.cmp(&y.index))
        });
        let _ = writeln!(s, "worst points ({}):", d.name);
        for p in worst.iter().take(5) {
            let what = match &p.sim {
                None => format!("{NOT_SIMULATED}: {}", p.sim_error.as_deref().unwrap_or("")),
                Some(v) => format!(
                    "{} OS_L {:.2} %, Ts_L {}, k_final {}{}{}",
                    v.verdict,
                    v.omegal_overshoot_pct,
                    v.omegal_t_settle.map_or("-".into(), |t| format!("{t:.2} s")),
                    fmt_g(v.k_final, 4),
                    v.margin.map_or(String::new(), |m| format!(", k/k* {m:.3}")),
                    v.note.as_ref().map_or(String::new(), |n| format!(" ({n})"))
                ),
            };
            let at: Vec<String> = a
                .axes
                .iter()
                .zip(p.values.iter().zip(&p.factors))
                .map(|(x, (v, f))| format!("{} = {} (×{})", x.name, fmt_g(*v, 4), fmt_g(*f, 4)))
                .collect();
            let _ = writeln!(s, "  {}: {what}", at.join(", "));
        }
    }
    s
}

/// `×0.5` or `×0.5–0.6`.
fn range_text(lo: f64, hi: f64) -> String {
    if lo == hi {
        format!("×{}", fmt_g(lo, 4))
    } else {
        format!("×{}–{}", fmt_g(lo, 4), fmt_g(hi, 4))
    }
}

/// The marginal tables of design `d`, one per axis.
fn marginal_text(a: &Atlas, d: &DesignAtlas, bins: usize, words: &[Outcome]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "marginal verdict shares [%] ({}), along each parameter over all others:", d.name);
    for k in 0..a.axes.len() {
        let m = marginal(a, d, k, bins, words);
        let _ = write!(s, "  {:<22} {:>7}", a.axes[k].name, "points");
        for w in words {
            let _ = write!(s, " {:>w$}", w, w = w.word().len().max(7));
        }
        s.push('\n');
        for b in &m.bins {
            let _ = write!(s, "  {:<22} {:>7}", range_text(b.lo, b.hi), b.points);
            for (k, word) in words.iter().enumerate() {
                let x = b.share_pct(k);
                let _ = write!(
                    s,
                    " {:>w$}",
                    if x.is_finite() { format!("{x:.1}") } else { "-".into() },
                    w = word.word().len().max(7)
                );
            }
            s.push('\n');
        }
    }
    s
}

/// The characters of the slice map: `.` stable, `X` diverged, `!` not
/// simulated, any other verdict the first free letter of its word (upper case).
fn legend(words: &[Outcome]) -> Vec<(Outcome, char)> {
    let mut out: Vec<(Outcome, char)> = Vec::new();
    let fixed = [
        (Outcome::Verdict(Verdict::Stable), '.'),
        (Outcome::Verdict(Verdict::Diverged), 'X'),
        (Outcome::NotSimulated, '!'),
    ];
    let mut taken: Vec<char> = vec!['*', ' ', '.', 'X', '!'];
    for &w in words {
        let c = match fixed.iter().find(|f| f.0 == w) {
            Some(f) => f.1,
            None => {
                let c = w
                    .word()
                    .chars()
                    .filter(|c| c.is_alphanumeric())
                    .map(|c| c.to_ascii_uppercase())
                    .chain("ABCDEFGHIJKLMNOPQRSTUVWYZ0123456789".chars())
                    .find(|c| !taken.contains(c))
                    .unwrap_or('?');
                taken.push(c);
                c
            }
        };
        out.push((w, c));
    }
    out
}

/// The map of the default view ([`View::default_for`]).
pub fn stability_map(a: &Atlas, d: &DesignAtlas) -> String {
    stability_map_view(a, d, &View::default_for(a))
}

/// The verdicts as a character map of `view`: rows the view's first axis (top: its largest
/// value), columns the second. A slice shows one character per point (see the legend it
/// prints; `*` marks a stable point whose P̃ is not minimum phase, a design that works
/// beyond its linear guarantee; ` ` not in this shard). A marginal shows per cell `.` if
/// all its points are stable, else the tenths of its points that are (`0` … `9`).
pub fn stability_map_view(a: &Atlas, d: &DesignAtlas, view: &View) -> String {
    let g = view_grid(a, d, view);
    let words = all_words(a);
    let leg = legend(&words);
    let ch = |w: Outcome| leg.iter().find(|l| l.0 == w).map_or('?', |l| l.1);
    let mut s = String::new();
    let Some(ra) = a.axes.get(view.rows) else { return s };
    let ca = view.cols.and_then(|k| a.axes.get(k));
    let key = match g.mode {
        ViewMode::Slice => {
            let mut k: Vec<String> = leg.iter().map(|(w, c)| format!("'{c}' {w}")).collect();
            k.push("'*' stable but P~ not minimum phase".into());
            k.join(", ")
        }
        ViewMode::Marginal => {
            "'.' every point of the cell stable, '0'…'9' tenths of its points stable, ' ' no point".into()
        }
    };
    let _ = writeln!(
        s,
        "stability map ({}): rows {} ×{}…×{} (top = largest){}; {}; {key}",
        d.name,
        ra.name,
        fmt_g(ra.from, 4),
        fmt_g(ra.to, 4),
        ca.map_or(String::new(), |c| format!(", columns {} ×{}…×{}", c.name, fmt_g(c.from, 4), fmt_g(c.to, 4))),
        g.what
    );
    for r in (0..g.nrows).rev() {
        let row: String = (0..g.ncols)
            .map(|c| {
                let pts: Vec<&Point> = g.cell(r, c).iter().filter_map(|&i| d.points.get(i)).collect();
                match (g.mode, pts.as_slice()) {
                    (_, []) => ' ',
                    (ViewMode::Slice, [p, ..]) => {
                        if verdict_of(p).is_stable() && p.linear.rhp_zeros.is_some_and(|z| z > 0) {
                            '*'
                        } else {
                            ch(verdict_of(p))
                        }
                    }
                    (ViewMode::Marginal, ps) => {
                        let st = ps.iter().filter(|p| verdict_of(p).is_stable()).count();
                        if st == ps.len() {
                            '.'
                        } else {
                            char::from_digit((10 * st / ps.len()).min(9) as u32, 10).unwrap_or('?')
                        }
                    }
                }
            })
            .collect();
        let (lo, hi) = g.row_range.get(r).copied().unwrap_or((f64::NAN, f64::NAN));
        let _ = writeln!(s, "  {:>8.3} |{}|", 0.5 * (lo + hi), row);
    }
    let (c0, c1) = (g.col_range.first().map_or(f64::NAN, |r| r.0), g.col_range.last().map_or(f64::NAN, |r| r.1));
    let _ = writeln!(
        s,
        "  {:>8} +{}+  {}",
        "",
        "-".repeat(g.ncols),
        ca.map_or("(one column)".to_string(), |c| format!("{} ×{:.3} … ×{:.3}", c.name, c0, c1))
    );
    s
}
