//! Rerun view of a robustness atlas ([`crate::atlas`]): every measure as a heat-map image
//! over a chosen pair of axes ([`View`]: rows its first axis, largest value at the top;
//! columns its second), as a slice (the other axes at their nominal or middle grid value)
//! or a marginal (each cell the mean over the other axes; the verdict map the share of
//! stable points), the paper's nine cases of scenario 3 marked where the grid holds them,
//! and the summary with the worst points as a TextDocument that says which view it is.
//!
//! Entity paths: `atlas/<design>/<measure>/map` (Image, RGB, one block of up to 8×8 pixels per cell;
//! grey = no value, e.g. not simulated or diverged), `atlas/<design>/<measure>/cases`
//! (Points2D with labels), `report` (markdown). The colour scale of each measure
//! (viridis, low = dark) is stated in the report.

use super::style::{ui, viridis};
use super::{layout, rerr, slug, Recorder};
use crate::atlas::{
    summary_with_view, verdict_of, view_grid, Atlas, DesignAtlas, Point, View, ViewGrid, ViewMode, PAPER_CASES,
};
use crate::error::Result;
use rerun::blueprint::{Blueprint, ContainerLike, Grid, Horizontal, Spatial2DView, TextDocumentView};
use rerun::{Image, Points2D, TextDocument};
use std::fmt::Write as _;

/// Pixels per cell (blocks keep the cells crisp whatever the viewer's filtering): 8 for
/// small maps, fewer for large ones so that an image stays below about 1000² pixels.
fn cell_size(g: &ViewGrid) -> usize {
    (1000 / g.nrows.max(g.ncols).max(1)).clamp(1, 8)
}

type Measure = (&'static str, &'static str, fn(&Point) -> Option<f64>);

/// The measures shown as maps: entity name, title, value (a marginal cell shows the mean
/// over its points that have a value).
const MEASURES: [Measure; 10] = [
    ("verdict", "share of stable points (a slice: 1 stable, 0 any other verdict)", |p| Some(if verdict_of(p).is_stable() { 1.0 } else { 0.0 })),
    (
        "verdict_word",
        "verdict word, 0 stable · 1 not-adapted · 2 spillover · 3 unstable · 4 limit-cycle · 5 diverged (a marginal: the mean)",
        |p| p.sim.as_ref().map(|s| s.verdict.index() as f64),
    ),
    ("margin", "margin k_final / k*_full", |p| p.sim.as_ref().and_then(|s| s.margin)),
    ("omegaL_overshoot", "overshoot of φ̇L [%]", |p| p.sim.as_ref().filter(|s| s.bounded).map(|s| s.omegal_overshoot_pct)),
    ("omegaL_settle", "2 % settling time of φ̇L [s]", |p| p.sim.as_ref().filter(|s| s.bounded).and_then(|s| s.omegal_t_settle)),
    ("omega0_rise", "rise time of φ̇0 [s]", |p| p.sim.as_ref().filter(|s| s.bounded).and_then(|s| s.omega0_t_rise)),
    ("omega0_overshoot", "overshoot of φ̇0 [%]", |p| p.sim.as_ref().filter(|s| s.bounded).map(|s| s.omega0_overshoot_pct)),
    ("k_final", "final gain k [N m s/rad]", |p| p.sim.as_ref().filter(|s| s.bounded).map(|s| s.k_final)),
    ("k_star_full", "k* of the full-order P̃ (linear)", |p| p.linear.k_star_full),
    ("pi_kp_hi", "upper stable k_P of PI (16) (linear)", |p| p.linear.pi_stable.first().and_then(|iv| iv.1)),
];

/// Pixel centre of cell (r, c) (row r counted from the smallest value, drawn at the bottom).
fn pixel(g: &ViewGrid, r: usize, c: usize, cell: usize) -> [f32; 2] {
    let row = g.nrows.saturating_sub(1 + r);
    [((c * cell) as f32) + cell as f32 / 2.0, ((row * cell) as f32) + cell as f32 / 2.0]
}

/// Cells at the paper's factors {0.5, 1, 1.5}² of two grid axes, with their scenario-3 case
/// numbers ([`crate::atlas::PAPER_CASES`]) when the view's axes are (tau_st, J2), else
/// labelled by factors. None for a sampled design or a one-axis view.
fn paper_cases(a: &Atlas, v: &View, g: &ViewGrid) -> Vec<([f32; 2], String)> {
    const FACTORS: [f64; 3] = [0.5, 1.0, 1.5];
    let Some(ck) = v.cols else { return vec![] };
    if !a.sampling.is_grid() {
        return vec![];
    }
    let paper_axes =
        a.axes.get(v.rows).is_some_and(|x| x.name == "tau_st") && a.axes.get(ck).is_some_and(|x| x.name == "J2");
    let near = |x: f64, f: f64| (x - f).abs() < 1e-9;
    let mut out = Vec::new();
    for r in 0..g.nrows {
        for c in 0..g.ncols {
            let (fr, fc) = (g.row_range[r].0, g.col_range[c].0);
            if g.cell(r, c).is_empty() || !FACTORS.iter().any(|f| near(fr, *f)) || !FACTORS.iter().any(|f| near(fc, *f))
            {
                continue;
            }
            let label = PAPER_CASES
                .iter()
                .find(|k| paper_axes && near(k.0, fr) && near(k.1, fc))
                .map_or(format!("({fr}, {fc})"), |k| format!("case {}", k.2));
            out.push((pixel(g, r, c, cell_size(g)), label));
        }
    }
    out
}

/// One measure as an RGB image (grey where there is no value) and its value range; a
/// marginal cell shows the mean over its points.
fn image(
    d: &DesignAtlas,
    g: &ViewGrid,
    value: fn(&Point) -> Option<f64>,
    fixed: Option<(f64, f64)>,
    cell: usize,
) -> (Image, Option<(f64, f64)>) {
    let (n0, n1) = (g.nrows, g.ncols);
    let mut vals: Vec<(usize, usize, f64)> = Vec::new();
    for r in 0..n0 {
        for c in 0..n1 {
            let v: Vec<f64> = g
                .cell(r, c)
                .iter()
                .filter_map(|&i| d.points.get(i))
                .filter_map(value)
                .filter(|v| v.is_finite())
                .collect();
            if !v.is_empty() {
                vals.push((r, c, v.iter().sum::<f64>() / v.len() as f64));
            }
        }
    }
    let range = fixed.or_else(|| {
        vals.iter()
            .fold(None, |r: Option<(f64, f64)>, &(_, _, v)| Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v)))))
    });
    let (w, h) = (n1 * cell, n0 * cell);
    let mut px = vec![90u8; w * h * 3];
    for &(i, j, v) in &vals {
        let (lo, hi) = range.unwrap_or((0.0, 1.0));
        let c = viridis(if hi > lo { (v - lo) / (hi - lo) } else { 0.5 });
        let row = n0 - 1 - i;
        for y in row * cell..(row + 1) * cell {
            for x in j * cell..(j + 1) * cell {
                px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
            }
        }
    }
    (Image::from_rgb24(px, [w as u32, h as u32]), range)
}

/// The markdown report: axes, view, colour scales, summary and worst points.
fn report(a: &Atlas, v: &View, what: &str, ranges: &[(String, &str, Option<(f64, f64)>)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Robustness atlas of `{}`\n", a.scenario);
    let ax = |k: usize| {
        a.axes.get(k).map_or(String::new(), |x| format!("**{}** ×{} … ×{} of {}", x.name, x.from, x.to, x.nominal))
    };
    let _ = writeln!(
        s,
        "Rows: {} (largest at the top); columns: {}. {} ({}). \
         Each map is coloured low = dark violet … high = yellow; grey = no value (not simulated, or diverged).\n",
        ax(v.rows),
        v.cols.map_or("one".to_string(), ax),
        if v.mode == ViewMode::Slice { "A slice" } else { "A marginal: each cell is the mean over its points" },
        what
    );
    let _ = writeln!(s, "| map | low | high |\n|---|---|---|");
    for (path, title, r) in ranges {
        let (lo, hi) = r.map_or(("—".into(), "—".into()), |(lo, hi)| {
            (crate::linear::poly::fmt_g(lo, 4), crate::linear::poly::fmt_g(hi, 4))
        });
        let _ = writeln!(s, "| `{path}`: {title} | {lo} | {hi} |");
    }
    let _ = writeln!(s, "\n```text\n{}```", summary_with_view(a, v));
    s
}

impl Recorder {
    /// Logs an atlas: the maps of every design, the marked cases, the report.
    pub fn atlas(&self, a: &Atlas, v: &View) -> Result<()> {
        let rec = self.stream();
        let mut ranges = Vec::new();
        let mut what = String::new();
        for d in &a.designs {
            let ds = slug(&d.name);
            let g = view_grid(a, d, v);
            what = g.what.clone();
            let cell = cell_size(&g);
            let cases = paper_cases(a, v, &g);
            for (key, title, value) in MEASURES {
                let path = format!("atlas/{ds}/{key}");
                // the verdict share has a fixed scale: none stable dark, all stable yellow
                let fixed = (key == "verdict").then_some((0.0, 1.0));
                let (img, range) = image(d, &g, value, fixed, cell);
                rec.log_static(format!("{path}/map"), &img).map_err(|e| rerr("logging the atlas", e))?;
                if !cases.is_empty() {
                    let pts = Points2D::new(cases.iter().map(|c| c.0))
                        .with_labels(cases.iter().map(|c| c.1.clone()))
                        .with_colors(
                            cases.iter().map(|c| if c.1 == "case 1" { [255u8, 255, 255] } else { [255, 80, 80] }),
                        )
                        .with_radii([ui(4.0)]);
                    rec.log_static(format!("{path}/cases"), &pts).map_err(|e| rerr("logging the atlas", e))?;
                }
                ranges.push((path, title, range));
            }
        }
        rec.log_static("report", &TextDocument::from_markdown(report(a, v, &what, &ranges)))
            .map_err(|e| rerr("logging the atlas report", e))?;
        Ok(())
    }
}

/// The atlas layout: the maps of the first design in a grid, the report beside.
fn atlas_blueprint(a: &Atlas) -> Blueprint {
    let ds = a.designs.first().map_or("scenario".to_string(), |d| slug(&d.name));
    let views: Vec<ContainerLike> = MEASURES
        .iter()
        .map(|(key, title, _)| {
            Spatial2DView::new(format!("{title} ({ds})")).with_origin(format!("/atlas/{ds}/{key}")).into()
        })
        .collect();
    let root = Horizontal::new([
        Grid::new(views).with_grid_columns(3).into(),
        ContainerLike::from(TextDocumentView::new("atlas summary").with_origin("/report")),
    ])
    .with_column_shares([3.0, 1.0]);
    layout::frame(root, None)
}

/// Records an atlas to `sink`.
pub fn record_atlas(sink: &super::Sink, a: &Atlas, v: &View) -> Result<()> {
    let r = super::open(sink, &format!("{} (atlas)", a.scenario), Some(atlas_blueprint(a)))?;
    r.atlas(a, v)?;
    r.finish()
}
