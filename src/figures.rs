//! `pfclab figures`: the paper's figures (2, 4, 5, 6, 8, 9, 11–16) redrawn from pfclab's own
//! results, as SVG and PNG (plotters; the PNG text is drawn with the Ubuntu font that egui
//! bundles, so no system font is needed; that font has no combining marks, so the PNG backend
//! draws the dot of φ̇ and the tilde of P̃, ỹ itself, see `Marks`). Each figure has axis labels with units, a legend
//! and a caption that names the paper's figure and gives pfclab's and the paper's key
//! numbers ([`crate::paper`]). A figure is plain data ([`Figure`]): built by the functions
//! here, drawn by [`write()`].

use crate::analysis::{self, Core};
use crate::error::{Error, Result};
use crate::linear::freq::log_gains;
use crate::linear::poly::fmt_g;
use crate::linear::tridiag::C64;
use crate::model::friction::Friction;
use crate::paper;
use crate::scenario::{ControllerKind, Scenario};
use crate::signal::Signal;
use crate::sim::CaseResult;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};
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

/// Fig. 2: the friction curve (4) with its negative slope, and the low poles and zeros over
/// k_fr (the sweep).
pub(crate) fn fig2(sc: &Scenario) -> Result<Figure> {
    let f = Friction::from(&sc.friction);
    let curve: Vec<(f64, f64)> = (0..=600).map(|i| 6.0 * i as f64 / 600.0).map(|w| (w, f.torque(w))).collect();
    let neg = f.negative_slope_intervals(6.0);
    let left = Panel {
        title: "friction curve (4)".into(),
        x_label: "φ̇_L [rad/s]".into(),
        y_label: "τ_fr [N m]".into(),
        series: vec![s("τ_fr(φ̇_L) (4)", BLUE, Mark::Line(3), curve)],
        spans: neg.clone(),
        ..Default::default()
    };
    let sw = analysis::sweep(sc)?;
    let (mut pl, mut pr, mut zl, mut zr) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (ps, zs) in sw.low_poles.iter().zip(&sw.low_zeros) {
        for p in ps.iter().filter(|z| z.norm() < 6.0) {
            if p.re > 0.0 {
                pr.push((p.re, p.im))
            } else {
                pl.push((p.re, p.im))
            }
        }
        for z in zs.iter().filter(|z| z.norm() < 6.0) {
            if z.re > 0.0 {
                zr.push((z.re, z.im))
            } else {
                zl.push((z.re, z.im))
            }
        }
    }
    let right = Panel {
        title: format!(
            "low poles and zeros for k_fr = {} … {} N m s",
            fmt_g(sw.kfr[0], 3),
            fmt_g(*sw.kfr.last().unwrap_or(&0.0), 3)
        ),
        x_label: "Re s [1/s]".into(),
        y_label: "Im s [1/s]".into(),
        series: vec![
            s("poles (LHP)", BLUE, Mark::Cross(4), pl),
            s("zeros (LHP)", GREEN, Mark::Circle(3), zl),
            s("poles in the RHP", RED, Mark::Cross(5), pr),
            s("zeros in the RHP", ORANGE, Mark::Circle(4), zr),
        ],
        spans: vec![(0.0, 1e9)],
        ..Default::default()
    };
    let negtxt = neg.iter().map(|(a, b)| format!("{a:.2} … {b:.2}")).collect::<Vec<_>>().join(", ");
    Ok(Figure {
        file: "fig02-friction-and-poles-zeros-over-kfr".into(),
        caption: format!(
            "Fig. 2 of the paper. Left: friction curve (4), negative slope (shaded) for φ̇_L in {negtxt} rad/s [paper: negative slope up to 5 rad/s, unstable operating points ≈ 0.1 … 4 rad/s]. Right: low-frequency poles and zeros of (10)–(11) over k_fr. pfclab: the zero pair enters the RHP for k_fr < {}, the real pole for k_fr < {} N m s [paper: −5, −15].",
            opt(sw.zero_crossing_kfr),
            opt(sw.real_pole_crossing_kfr)
        ),
        panels: vec![left, right],
    })
}

/// Fig. 4: the PI loop's root locus over k_P (T_I of the scenario), with k_P = 405 and 2·10⁵.
pub fn fig4(sc: &Scenario, core: &Core) -> Result<Figure> {
    let ti = sc.controller.ti;
    let gains = analysis::log_gains(1.0, 1e6, 40);
    let locus = analysis::rlocus_pi(&core.plant, ti, &gains)?;
    let at =
        |kp: f64| analysis::rlocus_pi(&core.plant, ti, &[kp]).map(|v| v.poles.into_iter().next().unwrap_or_default());
    let (p405, p2e5) = (at(405.0)?, at(2e5)?);
    let th = analysis::thresholds(sc, core)?;
    let iv = th
        .pi_kp_stable
        .iter()
        .map(|(a, b)| format!("{} … {}", fmt_g(*a, 3), fmt_g(*b, 3)))
        .collect::<Vec<_>>()
        .join(", ");
    let panel = |r: f64, title: &str| {
        let all: Vec<(f64, f64)> = locus.poles.iter().flat_map(|v| cpts(v, r)).collect();
        Panel {
            title: title.into(),
            x_label: "Re s [1/s]".into(),
            y_label: "Im s [1/s]".into(),
            series: vec![
                s("closed-loop poles, k_P = 1 … 1e6", GRAY, Mark::Dot(1), all),
                s("open-loop poles", BLUE, Mark::Cross(6), cpts(&core.poles, r)),
                s("zeros", PURPLE, Mark::Circle(5), cpts(&core.zeros, r)),
                s("k_P = 405", GREEN, Mark::Dot(5), cpts(&p405, r)),
                s("k_P = 2·10⁵", RED, Mark::Dot(5), cpts(&p2e5, r)),
            ],
            spans: vec![(0.0, 1e9)],
            ..Default::default()
        }
    };
    Ok(Figure {
        file: "fig04-pi-root-locus".into(),
        caption: format!(
            "Fig. 4 of the paper: root locus of the PI loop (16), T_I = {ti} s, k_fr = {} N m s, over k_P. pfclab: stable for k_P in {iv} [paper: {} … {}]; k_P = 405 stable and slow, k_P = 2·10⁵ unstable (poles at the RHP zeros).",
            fmt_g(core.slope.kfr, 3),
            paper::PI_KP_STABLE[0],
            paper::PI_KP_STABLE[1]
        ),
        panels: vec![panel(30.0, "low-frequency part (|s| < 30)"), panel(4.0, "zoom: the four low modes (|s| < 4)")],
    })
}

/// Fig. 8: Bode diagram of the full and the reduced model.
pub(crate) fn fig8(core: &Core) -> Result<Figure> {
    let omega = log_gains(1e-2, 1e3, 60);
    let analysis::Bodes { full, reduced: red } = analysis::bode_full_reduced(core, &omega)?;
    let lx: Vec<f64> = omega.iter().map(|w| w.log10()).collect();
    let xy = |y: &[f64]| lx.iter().zip(y).map(|(a, b)| (*a, *b)).collect::<Vec<_>>();
    let nr = core.reduced.poles.len();
    let mag = Panel {
        title: "magnitude".into(),
        x_label: "ω [rad/s]".into(),
        y_label: "|P(jω)| [dB]".into(),
        series: vec![
            s(&format!("full model (n = {})", core.shaft.n), BLUE, Mark::Line(3), xy(&full.mag_db)),
            s(&format!("reduced (n_r = {nr})"), GREEN, Mark::Dashed(3), xy(&red.mag_db)),
        ],
        x_log10: true,
        ..Default::default()
    };
    let ph = Panel {
        title: "phase".into(),
        x_label: "ω [rad/s]".into(),
        y_label: "arg P(jω) [deg]".into(),
        series: vec![
            s("full model", BLUE, Mark::Line(3), xy(&full.phase_deg)),
            s("reduced", GREEN, Mark::Dashed(3), xy(&red.phase_deg)),
        ],
        x_log10: true,
        ..Default::default()
    };
    Ok(Figure {
        file: "fig08-bode-full-vs-reduced".into(),
        caption: format!("Fig. 8 of the paper: Bode diagram of the linearized plant, full order (solid) and modal truncation to n_r = {nr} (dashed) [paper: n_r = {}].", paper::REDUCED_ORDER),
        panels: vec![mag, ph],
    })
}

/// Fig. 9: root locus of P̃_r = P_r + F under u = sign·k·e.
pub(crate) fn fig9(sc: &Scenario, core: &Core) -> Result<Figure> {
    let d = core
        .design
        .as_ref()
        .map_err(|e| Error::NeedsDesign { what: "Fig. 9 needs the PFC design".into(), source: Box::new(e.clone()) })?;
    let gains = analysis::log_gains(1.0, 1e8, 30);
    let locus = analysis::rlocus_pfc_reduced(core, d, &gains)?;
    let r = 40.0;
    let all: Vec<(f64, f64)> = locus.poles.iter().flat_map(|v| cpts(v, r)).collect();
    let ol = [core.reduced.poles.clone(), d.pfc.poles.clone()].concat();
    let th = analysis::thresholds(sc, core)?;
    Ok(Figure {
        file: "fig09-root-locus-p-tilde".into(),
        caption: format!(
            "Fig. 9 of the paper: root locus of the augmented reduced plant P̃ = P_r + F under u = −k e, k = 1 … 1e8. pfclab: stable for k > {} [paper: k > {}]; F's gain {} [paper (24): {}].",
            opt(th.k_star_reduced),
            fmt_g(paper::K_STAR, 3),
            fmt_g(d.pfc.gain, 3),
            paper::PFC_GAIN
        ),
        panels: vec![Panel {
            title: "P̃_r = P_r + F over k".into(),
            x_label: "Re s [1/s]".into(),
            y_label: "Im s [1/s]".into(),
            series: vec![
                s("closed-loop poles over k", GRAY, Mark::Dot(1), all),
                s("open-loop poles (P_r and F)", BLUE, Mark::Cross(6), cpts(&ol, r)),
                s("zeros of P̃ (roots of L_d)", GREEN, Mark::Circle(5), cpts(&d.aspr_reduced.zeros, r)),
            ],
            spans: vec![(0.0, 1e9)],
            ..Default::default()
        }],
    })
}

/// The case without factors (the nominal one), else the first.
fn nominal(sc: &Scenario) -> usize {
    sc.cases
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

fn tr(c: &CaseResult, v: &[f64]) -> Vec<(f64, f64)> {
    c.trace.t.iter().zip(v).map(|(a, b)| (*a, *b)).collect()
}

fn speeds(c: &CaseResult, with_ytilde: bool, title: &str) -> Panel {
    let mut series = vec![
        s("r", GRAY, Mark::Dashed(2), tr(c, &c.trace.r)),
        s(Signal::Omega0.description(), BLUE, Mark::Line(2), tr(c, c.trace.signal(Signal::Omega0))),
        s(Signal::OmegaL.description(), GREEN, Mark::Dashed(2), tr(c, c.trace.signal(Signal::OmegaL))),
    ];
    if with_ytilde {
        series.push(s("ỹ = φ̇₀ + y_F", RED, Mark::Line(1), tr(c, &c.trace.ytilde)));
    }
    Panel {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: "angular velocity [rad/s]".into(),
        series,
        ..Default::default()
    }
}

fn gain_panel(c: &CaseResult) -> Panel {
    let lk: Vec<f64> = c.trace.k.iter().map(|k| k.max(1e-12).log10()).collect();
    let t0 = c.trace.t.first().copied().unwrap_or(0.0);
    let t1 = c.trace.t.last().copied().unwrap_or(1.0);
    Panel {
        title: "adaptive gain (27)".into(),
        x_label: "t [s]".into(),
        y_label: "k(t)".into(),
        series: vec![
            s("k(t)", PURPLE, Mark::Line(2), tr(c, &lk)),
            s(
                "paper: 2.25e4",
                GRAY,
                Mark::Dashed(1),
                vec![(t0, paper::K_ADAPTED.log10()), (t1, paper::K_ADAPTED.log10())],
            ),
        ],
        y_log10: true,
        ..Default::default()
    }
}

/// The measures of a case as caption text, with Table 2 (case `i`) beside them.
fn measures(c: &CaseResult, i: Option<usize>) -> String {
    let p = |v: &[f64; 9]| i.filter(|&i| i < 9).map_or(String::new(), |i| format!(" [{}]", v[i]));
    format!(
        "φ̇₀ after the step: rise {} s{}, settle {} s{}, overshoot {:.2} %{}",
        opt(c.omega0.t_rise),
        p(&paper::TABLE2_T_RISE),
        opt(c.omega0.t_settle),
        p(&paper::TABLE2_T_SETTLE),
        c.omega0.overshoot_pct,
        p(&paper::TABLE2_OVERSHOOT)
    )
}

/// The paper's figure a bundled scenario reproduces (None for other scenarios).
pub(crate) fn paper_figure(name: &str) -> Option<u32> {
    match name {
        "pi-kp405" => Some(5),
        "pi-kp2e5" => Some(6),
        "scenario1-tracking" => Some(11),
        "scenario1-disturbance" => Some(13),
        "scenario2-noise" => Some(14),
        "scenario3-robustness" => Some(16),
        _ => None,
    }
}

/// The run figures of a scenario: the time responses (Figs. 5, 6, 11, 13, 14 or 16 by
/// scenario), the field φ̇(z, t) (Fig. 12) and, for several cases, the box (Fig. 15).
pub fn run_figures(sc: &Scenario, runs: &[CaseResult]) -> Result<Vec<Figure>> {
    let Some(c) = runs.first() else {
        return Err(Error::Usage(format!("scenario {}: no case was simulated", sc.name)));
    };
    let num = paper_figure(&sc.name);
    let refer = |n: u32| {
        if num == Some(n) {
            format!("Fig. {n} of the paper")
        } else {
            format!("Scenario '{}' (cf. Fig. {n} of the paper)", sc.name)
        }
    };
    let verdict = &c.stability.text;
    let mut out = Vec::new();
    let stem = |n: u32, what: &str| format!("fig{n:02}-{}-{what}", sc.name);
    match sc.controller.kind {
        ControllerKind::Pi | ControllerKind::None => {
            let n = num.unwrap_or(if sc.controller.kp > 1500.0 { 6 } else { 5 });
            out.push(Figure {
                file: stem(n, "step-response"),
                caption: format!(
                    "{}: step response of the nonlinear loop, {}. pfclab's verdict: {verdict}. {}.",
                    refer(n),
                    if sc.controller.kind == ControllerKind::Pi {
                        format!("PI (16) with k_P = {}, T_I = {} s", fmt_g(sc.controller.kp, 3), sc.controller.ti)
                    } else {
                        "open loop".into()
                    },
                    measures(c, None)
                ),
                panels: vec![speeds(c, false, &format!("{} (n = {})", sc.name, sc.plant.n))],
            });
        }
        ControllerKind::Pfc if runs.len() > 1 => {
            let nom = nominal(sc);
            let mut series = Vec::new();
            for (i, r) in runs.iter().enumerate() {
                let (name, color, mark) = if i == nom {
                    (format!("{} (nominal)", r.name), BLUE, Mark::Line(3))
                } else {
                    (
                        if i == usize::from(nom == 0) { "other cases".to_string() } else { String::new() },
                        GREEN,
                        Mark::Dashed(1),
                    )
                };
                series.push(s(&name, color, mark, tr(r, &r.trace.omega0)));
            }
            let stable = runs.iter().filter(|r| r.is_stable()).count();
            out.push(Figure {
                file: stem(16, "cases"),
                caption: format!(
                    "{}: φ̇₀ of all {} cases, controller designed for the nominal case. pfclab: {stable} of {} cases stable [paper: all]. Nominal case: {}.",
                    refer(16),
                    runs.len(),
                    runs.len(),
                    measures(&runs[nom], Some(0))
                ),
                panels: vec![Panel { title: format!("{}: φ̇₀ of every case", sc.name), x_label: "t [s]".into(), y_label: "φ̇₀ [rad/s]".into(), series, ..Default::default() }],
            });
            let pts: Vec<(f64, f64)> =
                sc.cases.iter().map(|k| (k.tau_st.unwrap_or(1.0), k.j2.unwrap_or(1.0))).collect();
            let mut series = vec![s(
                "box of ±50 %",
                GRAY,
                Mark::Line(1),
                vec![(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5), (0.5, 0.5)],
            )];
            for (i, p) in pts.iter().enumerate() {
                let ok = runs.get(i).is_some_and(|r| r.is_stable());
                let name = match (i, ok) {
                    (0, _) => "case 1 (nominal)",
                    (_, true)
                        if pts
                            .iter()
                            .take(i)
                            .enumerate()
                            .skip(1)
                            .all(|(j, _)| runs.get(j).is_some_and(|r| !r.is_stable())) =>
                    {
                        "stable"
                    }
                    (_, false)
                        if pts
                            .iter()
                            .take(i)
                            .enumerate()
                            .skip(1)
                            .all(|(j, _)| runs.get(j).is_some_and(|r| r.is_stable())) =>
                    {
                        "not stable"
                    }
                    _ => "",
                };
                series.push(s(
                    name,
                    if i == 0 {
                        BLUE
                    } else if ok {
                        GREEN
                    } else {
                        RED
                    },
                    Mark::Dot(8),
                    vec![*p],
                ));
            }
            out.push(Figure {
                file: stem(15, "parameter-box"),
                caption: format!("{}: the domain of parameter variation, factors on τ_st and J₂, and pfclab's verdict per case ({stable} of {} stable).", refer(15), runs.len()),
                panels: vec![Panel { title: "cases of the parameter box".into(), x_label: "τ_st / τ_st,nominal".into(), y_label: "J₂ / J₂,nominal".into(), series, x: Some([0.3, 1.7]), y: Some([0.3, 1.7]), ..Default::default() }],
            });
        }
        ControllerKind::Pfc => {
            let n = num.unwrap_or(11);
            let extra = if n == 11 {
                format!(
                    " pfclab: k(t_end) = {}, |e| ≤ λ from t = {} s [paper: k = {} after {} s].",
                    fmt_g(c.k_final, 3),
                    opt(c.t_adapted),
                    fmt_g(paper::K_ADAPTED, 3),
                    paper::T_ADAPTED
                )
            } else {
                format!(" k(t_end) = {}.", fmt_g(c.k_final, 3))
            };
            let table = if n == 11 { Some(0) } else { None };
            out.push(Figure {
                file: stem(n, "transients"),
                caption: format!(
                    "{}: transients of the PFC loop with λ-tracking (λ = {}). pfclab's verdict: {verdict}.{extra} {}.",
                    refer(n),
                    sc.controller.lambda,
                    measures(c, table)
                ),
                panels: vec![speeds(c, true, &format!("{} (n = {})", sc.name, sc.plant.n)), gain_panel(c)],
            });
        }
    }
    // the field (Fig. 12) of the first / nominal case
    let c = &runs[if runs.len() > 1 { nominal(sc) } else { 0 }];
    // of the paper's scenarios only Fig. 12 (scenario 1) and the stick–slip of Fig. 6
    if let Some(h) = heat(sc, c).filter(|_| matches!(num, None | Some(11) | Some(6))) {
        out.push(Figure {
            file: stem(12, "field"),
            caption: format!("{} field: φ̇(z, t) of the shaft, z = 0 at the motor, z = L at the load; colour from {:.2} to {:.2} rad/s (cf. Fig. 12 of the paper).", if num == Some(11) { "Fig. 12 of the paper:" } else { sc.name.as_str() }, h.v_range[0], h.v_range[1]),
            panels: vec![Panel { title: format!("φ̇(z, t), {}", sc.name), x_label: "t [s]".into(), y_label: "z [m]".into(), heat: Some(h), ..Default::default() }],
        });
    }
    Ok(out)
}

/// The field of a run, coarsened to at most 41 × 300 cells.
fn heat(sc: &Scenario, c: &CaseResult) -> Option<Heat> {
    let f = &c.trace.field;
    let n1 = f.first()?.len();
    let frames = f.len().min(c.trace.field_t.len());
    if n1 < 2 || frames < 2 {
        return None;
    }
    let rows = n1.min(41);
    let cols = frames.min(300);
    let mut v = vec![0.0; rows * cols];
    for (r, row) in v.chunks_mut(cols).enumerate() {
        let i = r * (n1 - 1) / (rows - 1).max(1);
        for (k, x) in row.iter_mut().enumerate() {
            let j = k * (frames - 1) / (cols - 1).max(1);
            *x = f[j].get(i).copied().unwrap_or(f64::NAN);
        }
    }
    let fin = v.iter().copied().filter(|x| x.is_finite());
    let lo = fin.clone().fold(f64::INFINITY, f64::min);
    let hi = fin.fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    Some(Heat {
        x: [c.trace.field_t[0], c.trace.field_t[frames - 1]],
        y: [0.0, sc.plant.l],
        rows,
        cols,
        v,
        v_range: [lo, hi.max(lo + 1e-9)],
    })
}

/// The analysis figures (2, 4, 8, 9) of a scenario's design.
pub(crate) fn analysis_figures(sc: &Scenario) -> Result<Vec<Figure>> {
    let core = analysis::core(sc)?;
    let mut v = vec![fig2(sc)?, fig4(sc, &core)?, fig8(&core)?];
    v.push(fig9(sc, &core)?);
    Ok(v)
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

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

/// Figure size \[px\]: 900 wide per panel (at most two), 640 high with the caption.
pub fn size(f: &Figure) -> (u32, u32) {
    (if f.panels.len() > 1 { 1700 } else { 1100 }, 720)
}

/// Writes `f` as `DIR/<file>.svg` and `DIR/<file>.png`; returns both paths.
pub fn write(f: &Figure, dir: &Path) -> Result<[PathBuf; 2]> {
    register_font();
    let io = |p: &Path, reason: String| Error::Figure { path: p.to_path_buf(), reason };
    let (w, h) = size(f);
    let svg_path = dir.join(format!("{}.svg", f.file));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw(f, &root).map_err(|e| io(&svg_path, e))?;
        root.present().map_err(|e| io(&svg_path, e.to_string()))?;
    }
    crate::fsio::write_atomic(&svg_path, svg.as_bytes(), "the figure")?;
    let png_path = dir.join(format!("{}.png", f.file));
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = Marks(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
        draw(f, &root).map_err(|e| io(&png_path, e))?;
        root.present().map_err(|e| io(&png_path, e.to_string()))?;
    }
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &buf,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| Error::FigureEncode { path: png_path.clone(), source: std::sync::Arc::new(e) })?;
    crate::fsio::write_atomic(&png_path, &png, "the figure")?;
    Ok([svg_path, png_path])
}

/// Combining marks of the labels (dot of φ̇, tilde of P̃) and the spacing forms the figure
/// font has (Ubuntu Light has U+02D9, U+02DC, U+00AF, U+02C6 but no U+0300–U+036F).
const MARKS: [(char, char); 4] =
    [('\u{307}', '\u{2d9}'), ('\u{303}', '\u{2dc}'), ('\u{304}', '\u{af}'), ('\u{302}', '\u{2c6}')];

/// Precomposed letters of the labels that the figure font lacks (ỹ of ỹ = φ̇₀ + y_F): base
/// letter and spacing mark.
const PRECOMPOSED: [(char, char, char); 1] = [('\u{1ef9}', 'y', '\u{2dc}')];

/// `text` without the combining marks of `MARKS` (and with `PRECOMPOSED` letters split), and each mark as (its spacing form, the
/// index of the character it sits on in the stripped text). A mark at the start is dropped.
pub(crate) fn split_marks(text: &str) -> (String, Vec<(char, usize)>) {
    let mut s = String::with_capacity(text.len());
    let mut marks = Vec::new();
    let mut n = 0usize;
    for c in text.chars() {
        // precomposed letters the font lacks: the base letter and its mark
        if let Some(&(_, b, m)) = PRECOMPOSED.iter().find(|p| p.0 == c) {
            s.push(b);
            marks.push((m, n));
            n += 1;
            continue;
        }
        if let Some(&(_, m)) = MARKS.iter().find(|m| m.0 == c) {
            if n > 0 {
                marks.push((m, n - 1));
            }
            continue;
        }
        s.push(c);
        n += 1;
    }
    (s, marks)
}

/// A drawing backend that draws text with combining marks the font lacks: the text without
/// the marks, then each mark as a shape (a disc for the dot, a short wave for the tilde)
/// centred over the ink of its base character and just above it (the font rasteriser of plotters places glyphs by advance only, so a
/// combining glyph would land beside its base even in a font that has it). Everything else
/// goes to the wrapped backend unchanged.
pub(crate) struct Marks<B>(pub B);

type Ink = Vec<(i32, i32, plotters_backend::BackendColor)>;

fn ink<S: plotters_backend::BackendTextStyle>(style: &S, text: &str) -> std::result::Result<Ink, S::FontError> {
    let mut buf = Vec::new();
    let _ = style.draw(text, (0, 0), |x, y, c| {
        if c.alpha > 0.0 {
            buf.push((x, y, c));
        }
        Ok::<(), std::convert::Infallible>(())
    })?;
    Ok(buf)
}

impl<B: DrawingBackend> DrawingBackend for Marks<B> {
    type ErrorType = B::ErrorType;
    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(
        &mut self,
        p: BackendCoord,
        c: plotters_backend::BackendColor,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_pixel(p, c)
    }
    fn draw_line<S: plotters_backend::BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_line(a, b, s)
    }
    fn draw_rect<S: plotters_backend::BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
        fill: bool,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_rect(a, b, s, fill)
    }
    fn draw_path<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_path(path, s)
    }
    fn draw_circle<S: plotters_backend::BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        s: &S,
        fill: bool,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_circle(c, r, s, fill)
    }
    fn fill_polygon<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        v: I,
        s: &S,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.fill_polygon(v, s)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }
    fn estimate_text_size<S: plotters_backend::BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> std::result::Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        self.0.estimate_text_size(&split_marks(text).0, style)
    }
    fn draw_text<S: plotters_backend::BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        let (s, marks) = split_marks(text);
        self.0.draw_text(&s, style, pos)?;
        if marks.is_empty() || style.color().alpha == 0.0 {
            return Ok(());
        }
        let fe = |e: S::FontError| DrawingErrorKind::FontError(Box::new(e));
        // the placement of the wrapped backend's default `draw_text`
        let ((min_x, min_y), (max_x, max_y)) = style.layout_box(&s).map_err(fe)?;
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            plotters_backend::text_anchor::HPos::Left => 0,
            plotters_backend::text_anchor::HPos::Right => -(max_x - min_x),
            plotters_backend::text_anchor::HPos::Center => -(max_x - min_x) / 2,
        };
        let dy = match anchor.v_pos {
            plotters_backend::text_anchor::VPos::Top => 0,
            plotters_backend::text_anchor::VPos::Center => -(max_y - min_y) / 2,
            plotters_backend::text_anchor::VPos::Bottom => -(max_y - min_y),
        };
        let trans = style.transform();
        let (w, h) = self.0.get_size();
        let chars: Vec<char> = s.chars().collect();
        let width = |t: &str| style.layout_box(t).map(|((a, _), (b, _))| b - a);
        for (m, k) in marks {
            let base = chars[k].to_string();
            let upto: String = chars[..=k].iter().collect();
            let pen = width(&upto).map_err(fe)? - width(&base).map_err(fe)?;
            let b = ink(style, &base).map_err(fe)?;
            if b.is_empty() {
                continue;
            }
            let span = |f: fn(&(i32, i32, plotters_backend::BackendColor)) -> i32| {
                b.iter().map(f).fold((i32::MAX, i32::MIN), |(a, z), q| (a.min(q), z.max(q)))
            };
            let ((bx0, bx1), (by0, _)) = (span(|p| p.0), span(|p| p.1));
            // the mark is drawn as a shape (the font's spacing glyphs vanish at some sizes):
            // a dot, or a tilde / bar / hat as a short stroke, above the base's ink
            let sz = style.size();
            let r = (0.07 * sz).max(1.0);
            let cx = (pen + (bx0 + bx1) / 2) as f64;
            let cy = by0 as f64 - (0.1 * sz).max(2.0) - r;
            let at = |x: f64, y: f64| {
                let (x, y) = trans.transform(x.round() as i32 + dx - min_x, y.round() as i32 + dy - min_y);
                (pos.0 + x, pos.1 + y)
            };
            let c = style.color();
            let colour = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
            let half = 0.22 * (bx1 - bx0).max(2) as f64 + r;
            let pts: Vec<BackendCoord> = match m {
                '\u{2d9}' => {
                    self.0.draw_circle(at(cx, cy), r.round().max(1.0) as u32, &colour.filled(), true)?;
                    continue;
                }
                '\u{2dc}' => (0..=8)
                    .map(|k| {
                        let t = -1.0 + k as f64 / 4.0;
                        at(cx + half * t, cy - 0.8 * r * (std::f64::consts::PI * t).sin())
                    })
                    .collect(),
                '\u{2c6}' => vec![at(cx - half, cy + r), at(cx, cy - r), at(cx + half, cy + r)],
                _ => vec![at(cx - half, cy), at(cx + half, cy)],
            };
            self.0.draw_path(pts, &colour.stroke_width((0.6 * r).round().max(1.0) as u32))?;
            let _ = (w, h);
        }
        Ok(())
    }
}

fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in text.split(' ') {
        if !cur.is_empty() && cur.chars().count() + word.chars().count() + 1 > width {
            lines.push(std::mem::take(&mut cur));
        } else if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(word);
    }
    lines.push(cur);
    lines
}

fn draw<DB: DrawingBackend>(f: &Figure, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (w, h) = root.dim_in_pixel();
    let lines = wrap(&f.caption, (w as usize / 9).max(40));
    let cap_h = 20 + 22 * lines.len() as u32;
    let (plots, cap) = root.split_vertically(h.saturating_sub(cap_h));
    for (k, l) in lines.iter().enumerate() {
        cap.draw_text(l, &TextStyle::from(("sans-serif", 18).into_font()).color(&BLACK), (20, 8 + 22 * k as i32))
            .map_err(e)?;
    }
    let areas = plots.split_evenly((1, f.panels.len().max(1)));
    for (p, a) in f.panels.iter().zip(&areas) {
        panel(p, a)?;
    }
    Ok(())
}

fn range(p: &Panel) -> ([f64; 2], [f64; 2]) {
    let mut x = [f64::INFINITY, f64::NEG_INFINITY];
    let mut y = x;
    for (a, b) in p.series.iter().flat_map(|s| s.pts.iter()).filter(|(a, b)| a.is_finite() && b.is_finite()) {
        x = [x[0].min(*a), x[1].max(*a)];
        y = [y[0].min(*b), y[1].max(*b)];
    }
    if let Some(hm) = &p.heat {
        x = hm.x;
        y = hm.y;
    }
    let pad = |r: [f64; 2], f: f64| {
        if !r[0].is_finite() {
            return [0.0, 1.0];
        }
        let d = (r[1] - r[0]).max(1e-9 * r[1].abs().max(1.0));
        [r[0] - f * d, r[1] + f * d]
    };
    (
        p.x.unwrap_or_else(|| pad(x, if p.heat.is_some() { 0.0 } else { 0.03 })),
        p.y.unwrap_or_else(|| pad(y, if p.heat.is_some() { 0.0 } else { 0.06 })),
    )
}

fn viridis(t: f64) -> RGBColor {
    // a five-stop approximation of viridis
    const S: [[f64; 3]; 5] =
        [[68.0, 1.0, 84.0], [59.0, 82.0, 139.0], [33.0, 145.0, 140.0], [94.0, 201.0, 98.0], [253.0, 231.0, 37.0]];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) * 4.0 } else { 0.0 };
    let i = (t.floor() as usize).min(3);
    let u = t - i as f64;
    let c = |k: usize| (S[i][k] + u * (S[i + 1][k] - S[i][k])) as u8;
    RGBColor(c(0), c(1), c(2))
}

fn panel<DB: DrawingBackend>(p: &Panel, area: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let ([x0, x1], [y0, y1]) = range(p);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 24))
        .margin(14)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let logfmt = |v: &f64| format!("1e{}", v.round() as i64);
    let plain = |v: &f64| fmt_g(*v, 3);
    let (xf, yf): (&dyn Fn(&f64) -> String, &dyn Fn(&f64) -> String) =
        (if p.x_log10 { &logfmt } else { &plain }, if p.y_log10 { &logfmt } else { &plain });
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 20))
        .x_label_formatter(xf)
        .y_label_formatter(yf)
        .x_labels(if p.x_log10 { ((x1 - x0).round() as usize + 1).max(2) } else { 8 })
        .y_labels(if p.y_log10 { ((y1 - y0).round() as usize + 1).max(2) } else { 8 })
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    let shade = RGBColor(LIGHT_RED[0], LIGHT_RED[1], LIGHT_RED[2]);
    for (a, b) in &p.spans {
        let (a, b) = (a.max(x0), b.min(x1));
        if a < b {
            chart
                .draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], shade.mix(0.6).filled())))
                .map_err(e)?;
        }
    }
    if let Some(hm) = &p.heat {
        let (dx, dy) = ((hm.x[1] - hm.x[0]) / hm.cols as f64, (hm.y[1] - hm.y[0]) / hm.rows as f64);
        let span = hm.v_range[1] - hm.v_range[0];
        chart
            .draw_series((0..hm.rows).flat_map(|r| (0..hm.cols).map(move |k| (r, k))).map(|(r, k)| {
                let v = (hm.v[r * hm.cols + k] - hm.v_range[0]) / span;
                let (xa, ya) = (hm.x[0] + k as f64 * dx, hm.y[0] + r as f64 * dy);
                Rectangle::new([(xa, ya), (xa + dx, ya + dy)], viridis(v).filled())
            }))
            .map_err(e)?;
    }
    let mut any_legend = false;
    for sr in &p.series {
        let c = RGBColor(sr.color[0], sr.color[1], sr.color[2]);
        let pts: Vec<(f64, f64)> = sr
            .pts
            .iter()
            .copied()
            .filter(|(a, b)| {
                a.is_finite() && b.is_finite() && *a >= x0 && *a <= x1 && *b >= y0 && *b <= y1
                    || matches!(sr.mark, Mark::Line(_) | Mark::Dashed(_)) && a.is_finite() && b.is_finite()
            })
            .collect();
        let anno = match sr.mark {
            Mark::Line(wd) => chart.draw_series(LineSeries::new(pts, c.stroke_width(wd))).map_err(e)?,
            Mark::Dashed(wd) => chart.draw_series(DashedLineSeries::new(pts, 10, 6, c.stroke_width(wd))).map_err(e)?,
            Mark::Dot(r) => chart.draw_series(pts.into_iter().map(|q| Circle::new(q, r, c.filled()))).map_err(e)?,
            Mark::Circle(r) => {
                chart.draw_series(pts.into_iter().map(|q| Circle::new(q, r, c.stroke_width(2)))).map_err(e)?
            }
            Mark::Cross(r) => {
                chart.draw_series(pts.into_iter().map(|q| Cross::new(q, r, c.stroke_width(2)))).map_err(e)?
            }
        };
        if !sr.name.is_empty() {
            any_legend = true;
            let m = sr.mark;
            anno.label(sr.name.as_str()).legend(move |(x, y)| -> DynElement<'static, _, _> {
                match m {
                    Mark::Line(wd) | Mark::Dashed(wd) => {
                        PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(wd)).into_dyn()
                    }
                    Mark::Cross(r) => Cross::new((x + 12, y), r as i32, c.stroke_width(2)).into_dyn(),
                    Mark::Circle(r) => Circle::new((x + 12, y), r as i32, c.stroke_width(2)).into_dyn(),
                    Mark::Dot(r) => Circle::new((x + 12, y), r.clamp(3, 6) as i32, c.filled()).into_dyn(),
                }
            });
        }
    }
    if any_legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 17))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Writes the figures of `scenarios` (default: [`PAPER_SET`] from `scenario_dir`) to `out`:
/// the analysis figures (2, 4, 8, 9) of the first scenario, the run figures of each, and
/// `figures.md` with every caption. Returns the files written.
pub fn write_all(scenarios: &[(Scenario, String)], out: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).map_err(|e| crate::fsio::create_folder_error("the figures folder", out, e))?;
    let Some((first, _)) = scenarios.first() else { return Err(Error::Usage("figures: no scenario given".into())) };
    let mut figs = analysis_figures(first)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Dark pixels of `text` drawn at size 48 on a white 160 × 100 PNG backend with marks.
    fn ink_of(text: &str) -> Vec<(u32, u32)> {
        register_font();
        let (w, h) = (160u32, 100u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = Marks(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
            root.draw_text(text, &TextStyle::from(("sans-serif", 48).into_font()).color(&BLACK), (20, 20)).unwrap();
            root.present().unwrap();
        }
        (0..w * h).filter(|k| buf[(3 * k) as usize] < 128).map(|k| (k % w, k / w)).collect()
    }

    #[test]
    fn marks_are_split_off_their_base() {
        assert_eq!(split_marks("φ̇_L [rad/s]"), ("φ_L [rad/s]".to_string(), vec![('\u{2d9}', 0)]));
        assert_eq!(
            split_marks("ỹ = φ̇₀ + P̃"),
            ("y = φ₀ + P".to_string(), vec![('\u{2dc}', 0), ('\u{2d9}', 4), ('\u{2dc}', 9)])
        );
        assert_eq!(split_marks("\u{307}x"), ("x".to_string(), vec![]));
    }

    #[test]
    fn the_dot_of_phi_dot_is_drawn_over_the_phi() {
        let phi = ink_of("φ");
        let dot = ink_of("φ̇");
        assert!(!phi.is_empty());
        let extra: Vec<_> = dot.iter().filter(|p| !phi.contains(p)).collect();
        assert!(extra.len() >= 6, "no dot: {} extra pixels", extra.len());
        let (x0, x1) = (phi.iter().map(|p| p.0).min().unwrap(), phi.iter().map(|p| p.0).max().unwrap());
        let top = phi.iter().map(|p| p.1).min().unwrap();
        // above the φ, and centred over it within a fifth of its width
        assert!(extra.iter().all(|p| p.1 < top), "the dot overlaps the φ");
        let cx = extra.iter().map(|p| p.0 as f64).sum::<f64>() / extra.len() as f64;
        let mid = 0.5 * (x0 + x1) as f64;
        assert!((cx - mid).abs() < 0.2 * (x1 - x0) as f64, "dot at x = {cx}, φ centre {mid}");
        // the rest of the label is where it is without the mark
        assert_eq!(ink_of("φ̇_L").len() - ink_of("φ_L").len(), extra.len());
    }
}
