//! `pfclab figures`: the paper's figures (2, 4, 5, 6, 8, 9, 11–16) redrawn from pfclab's own
//! results, as SVG and PNG (plotters; the PNG text is drawn with the Ubuntu font that egui
//! bundles, so no system font is needed; that font has no combining marks, so the PNG backend
//! draws the dot of φ̇ and the tilde of P̃, ỹ itself, see `Marks`). Each figure has axis labels with units, a legend
//! and a caption that names the paper's figure and gives pfclab's and the paper's key
//! numbers ([`crate::paper`]). A figure is plain data ([`Figure`]): built by the functions
//! here, drawn by [`write()`].

mod analysis;
mod marks;
mod render;
mod run;

pub use analysis::fig4;
pub use render::{size, write};
pub use run::run_figures;

use crate::error::{Error, Result};
use crate::linear::poly::fmt_g;
use crate::linear::tridiag::C64;
use crate::scenario::Scenario;
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mark {
    /// Solid line of this width \[px\].
    Line(u32),
    /// Dashed line of this width \[px\].
    Dashed(u32),
    /// Filled dots of this radius \[px\].
    Dot(u32),
    /// Crosses (poles) of this size \[px\].
    Cross(u32),
    /// Open circles (zeros) of this radius \[px\].
    Circle(u32),
}

/// One data set of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry (empty: none).
    pub name: String,
    /// RGB colour.
    pub color: [u8; 3],
    /// Line or marker.
    pub mark: Mark,
    /// (x, y) points; non-finite ones are left out.
    pub pts: Vec<(f64, f64)>,
}

/// A colour map over a rectangle: `v[row * cols + col]`, row 0 at `y\[0\]`.
#[derive(Debug, Clone)]
pub struct Heat {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub rows: usize,
    pub cols: usize,
    pub v: Vec<f64>,
    pub v_range: [f64; 2],
}

/// One plot of a figure.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Shaded x intervals (the friction curve's negative slope, the RHP).
    pub spans: Vec<(f64, f64)>,
    pub heat: Option<Heat>,
    /// x is log10 of the quantity: ticks are labelled `1e<k>`.
    pub x_log10: bool,
    /// y is log10 of the quantity.
    pub y_log10: bool,
    /// Axis ranges (None: from the data).
    pub x: Option<[f64; 2]>,
    pub y: Option<[f64; 2]>,
}

/// A figure: panels side by side and a caption below.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem, e.g. "fig04-pi-root-locus".
    pub file: String,
    /// Caption (first sentence names the paper's figure).
    pub caption: String,
    pub panels: Vec<Panel>,
}

fn s(name: &str, color: [u8; 3], mark: Mark, pts: Vec<(f64, f64)>) -> Series {
    Series { name: name.into(), color, mark, pts }
}

fn cpts(v: &[C64], radius: f64) -> Vec<(f64, f64)> {
    v.iter().filter(|z| z.norm() < radius).map(|z| (z.re, z.im)).collect()
}

const BLUE: [u8; 3] = [31, 119, 180];
const GREEN: [u8; 3] = [44, 160, 44];
const RED: [u8; 3] = [214, 39, 40];
const ORANGE: [u8; 3] = [255, 127, 14];
const GRAY: [u8; 3] = [128, 128, 128];
const PURPLE: [u8; 3] = [148, 103, 189];
const LIGHT_RED: [u8; 3] = [255, 215, 215];

fn opt(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| fmt_g(v, 3))
}

/// The bundled scenarios of the paper's figures, in figure order.
pub const PAPER_SET: [&str; 7] = [
    "paper",
    "pi-kp405",
    "pi-kp2e5",
    "scenario1-tracking",
    "scenario1-disturbance",
    "scenario2-noise",
    "scenario3-robustness",
];

/// Writes the figures of `scenarios` (default: [`PAPER_SET`] from `scenario_dir`) to `out`:
/// the analysis figures (2, 4, 8, 9) of the first scenario, the run figures of each, and
/// `figures.md` with every caption. Returns the files written.
pub fn write_all(scenarios: &[(Scenario, String)], out: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).map_err(|e| crate::fsio::create_folder_error("the figures folder", out, e))?;
    let Some((first, _)) = scenarios.first() else { return Err(Error::Usage("figures: no scenario given".into())) };
    let mut figs = analysis::analysis_figures(first)?;
    // the paper's nominal design gives the analysis figures only
    let runs_of = if first.name == "paper" && scenarios.len() > 1 { &scenarios[1..] } else { scenarios };
    for (sc, _) in runs_of {
        let runs = crate::sim::run_scenario(sc)?;
        figs.extend(run_figures(sc, &runs)?);
    }
    figs.sort_by(|a, b| a.file.cmp(&b.file));
    let mut written = Vec::new();
    let mut md = String::from(
        "# pfclab figures\n\nThe paper's figures redrawn by `pfclab figures`; numbers in brackets are the paper's.\n\n",
    );
    for f in &figs {
        let [svg, png] = write(f, out)?;
        md.push_str(&format!(
            "## {}\n\n![{}]({})\n\n{}\n\n",
            f.file,
            f.file,
            png.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned()),
            f.caption
        ));
        written.push(svg);
        written.push(png);
    }
    let mdp = out.join("figures.md");
    crate::fsio::write_atomic(&mdp, md.as_bytes(), "the figure captions")?;
    written.push(mdp);
    Ok(written)
}
