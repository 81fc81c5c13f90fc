//! The run figures: the time responses of a scenario (Figs. 5, 6, 11, 13, 14, 16), the field
//! φ̇(z, t) (Fig. 12) and the parameter box (Fig. 15).

use super::{opt, s, Figure, Heat, Mark, Panel, BLUE, GRAY, GREEN, PURPLE, RED};
use crate::error::{Error, Result};
use crate::linear::poly::fmt_g;
use crate::paper;
use crate::scenario::{ControllerKind, Scenario};
use crate::signal::Signal;
use crate::sim::CaseResult;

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
            let nom = sc.nominal_case();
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
    let c = &runs[if runs.len() > 1 { sc.nominal_case() } else { 0 }];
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
