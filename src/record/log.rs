//! What goes into a recording: plain pfclab results turned into Rerun archetypes.
//! Time series and per-frame data go in column batches (`send_columns`); everything that
//! does not change with a timeline is logged static. Non-finite values are left out.

use super::style::{points, ramp, rerr, signal_color, tensor1, ui, PzSet, BLUE, CASE_PALETTE, GRAY, RED};
use super::{case_prefixes, kfr_scale, kfr_tick, KFR, SIM_TIME};
use crate::analysis::{Analysis, Core};
use crate::design::pfc::AsprCheck;
use crate::linear::poly::{self, fmt_g};
use crate::linear::tf::Locus;
use crate::linear::tridiag::C64;
use crate::scenario::Scenario;
use crate::signal::Signal;
use crate::sim::CaseResult;
use rerun::{
    BarChart, Color, LineStrips2D, Points2D, RecordingStream, RecordingStreamResult as R, Scalars, SeriesLines,
    SeriesPoints, Tensor, TensorBuffer, TensorData, TextDocument, TimeColumn,
};

/// Poles and zeros farther from the origin than this are left out of the maps [rad/s].
pub(crate) const PZ_CUTOFF: f64 = 25.0;
/// Root-locus points farther out than this are left out [rad/s].
pub(crate) const LOCUS_CUTOFF: f64 = 30.0;
/// Largest number of time columns of the space–time heat map (a scenario-1 run at
/// 25 frames/s over 60 s gives every 3rd frame, 501 columns).
pub(crate) const HEATMAP_COLUMNS: usize = 600;

/// Rows (time, value) of a series with the non-finite values left out.
fn finite_rows(t: &[f64], v: &[f64]) -> (Vec<f64>, Vec<f64>) {
    t.iter().zip(v).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).unzip()
}

/// Logs a scalar series on `timeline` (values already finite) with its styling.
fn series(
    rec: &RecordingStream,
    path: &str,
    time: TimeColumn,
    v: Vec<f64>,
    name: &str,
    color: [u8; 3],
    width: f32,
) -> R<()> {
    rec.log_static(path, &SeriesLines::new().with_names([name]).with_colors([color]).with_widths([width]))?;
    if !v.is_empty() {
        rec.send_columns(path, [time], Scalars::new(v).columns_of_unit_batches()?)?;
    }
    Ok(())
}

/// Signals and field of every case, each under `cases/<case>/` ([`super::case_prefixes`]);
/// with several cases the nominal one drawn wide in the signal colors, the others in one
/// color per case. A series is named by its [`Signal::description`] and [`Signal::unit`]
/// (and the case's name when there are several), which the views' legends show.
pub fn run(rec: &RecordingStream, sc: &Scenario, cases: &[CaseResult]) -> R<()> {
    let n = cases.len();
    let nom = sc.nominal_case();
    for ((i, c), p) in cases.iter().enumerate().zip(case_prefixes(cases)) {
        let nominal = n <= 1 || i == nom;
        let tr = &c.trace;
        for sig in Signal::TRACE {
            let (t, v) = finite_rows(&tr.t, tr.signal(sig));
            let (name, color) = (format!("{} [{}]", sig.description(), sig.unit()), signal_color(sig));
            let (name, color, width) = if n <= 1 {
                (name, color, 1.5)
            } else if nominal {
                (format!("{name}: {}", c.name), color, 3.0)
            } else {
                (format!("{name}: {}", c.name), CASE_PALETTE[i % CASE_PALETTE.len()], 1.0)
            };
            series(
                rec,
                &format!("{p}signals/{}", sig.name()),
                TimeColumn::new_duration_secs(SIM_TIME, t),
                v,
                &name,
                color,
                width,
            )?;
        }
        field(rec, &p, sc, c, nominal)?;
        closed_loop_poles(rec, &p, c)?;
    }
    Ok(())
}

/// The full-order closed loop at the end state ([`crate::sim::verdict`]): its poles with
/// |s| < 80 rad/s under `{p}verdict/closed_loop/`, the unstable ones red and labelled with
/// their growth rate and frequency.
fn closed_loop_poles(rec: &RecordingStream, p: &str, c: &CaseResult) -> R<()> {
    const CUT: f64 = 80.0;
    let Some(fo) = &c.stability.full_order else { return Ok(()) };
    let (un, st): (Vec<C64>, Vec<C64>) = fo.poles.iter().copied().filter(|z| z.norm() < CUT).partition(|z| z.re >= 0.0);
    let base = format!("{p}verdict/closed_loop");
    rec.log_static(
        format!("{base}/stable"),
        &Points2D::new(points(&st, CUT)).with_colors([BLUE]).with_radii([ui(3.0)]),
    )?;
    // labels on the three fastest-growing only (more overlap on the narrow strip near Re = 0)
    let mut upper: Vec<C64> = un.iter().copied().filter(|z| z.im >= 0.0).collect();
    upper.sort_by(|a, b| b.re.total_cmp(&a.re));
    let labels: Vec<String> = upper
        .iter()
        .enumerate()
        .map(|(i, z)| if i < 3 { format!("σ = {:+.4}, ω = {:.1}", z.re, z.im) } else { String::new() })
        .collect();
    rec.log_static(
        format!("{base}/unstable"),
        &Points2D::new(points(&upper, CUT))
            .with_colors([RED])
            .with_radii([ui(5.0)])
            .with_labels(labels)
            .with_show_labels(true),
    )?;
    let lower: Vec<C64> = un.iter().copied().filter(|z| z.im < 0.0).collect();
    rec.log_static(
        format!("{base}/unstable_conj"),
        &Points2D::new(points(&lower, CUT)).with_colors([RED]).with_radii([ui(5.0)]),
    )?;
    axes(rec, &format!("{base}/axes"), CUT)
}

/// The shaft's velocity field: a BarChart of φ̇(z_i) per frame over z \[m\] (for the nominal
/// case only when there are several, to keep the file small) and a static space–time
/// Tensor [z, t] (f32) of the same frames.
fn field(rec: &RecordingStream, p: &str, sc: &Scenario, c: &CaseResult, with_profile: bool) -> R<()> {
    let tr = &c.trace;
    let n1 = tr.field.first().map_or(0, Vec::len);
    if n1 < 2 {
        return Ok(());
    }
    let keep: Vec<usize> = (0..tr.field.len().min(tr.field_t.len()))
        .filter(|&j| tr.field[j].len() == n1 && tr.field_t[j].is_finite() && tr.field[j].iter().all(|v| v.is_finite()))
        .collect();
    if keep.is_empty() {
        return Ok(());
    }
    let dz = sc.plant.l / (n1 - 1) as f64;
    let z: Vec<f64> = (0..n1).map(|i| i as f64 * dz).collect();
    let profile = format!("{p}shaft/profile");
    if with_profile {
        rec.log_static(
            profile.as_str(),
            &BarChart::update_fields()
                .with_abscissa(tensor1(&z))
                .with_color(Color::from(BLUE))
                .with_widths(vec![dz as f32; n1]),
        )?;
        let values: Vec<rerun::components::TensorData> = keep.iter().map(|&j| tensor1(&tr.field[j]).into()).collect();
        rec.send_columns(
            profile.as_str(),
            [TimeColumn::new_duration_secs(SIM_TIME, keep.iter().map(|&j| tr.field_t[j]))],
            BarChart::update_fields().with_many_values(values).columns_of_unit_batches()?,
        )?;
    }
    // the heat map: at most HEATMAP_COLUMNS frames (every k-th), so that it stays a readable
    // strip below the other views
    let stride = keep.len().div_ceil(HEATMAP_COLUMNS).max(1);
    let cols: Vec<usize> = keep.iter().copied().step_by(stride).collect();
    let frames = cols.len();
    let mut buf = vec![0f32; n1 * frames];
    for (col, &j) in cols.iter().enumerate() {
        for (i, v) in tr.field[j].iter().enumerate() {
            buf[i * frames + col] = *v as f32;
        }
    }
    let data =
        TensorData::new(vec![n1 as u64, frames as u64], TensorBuffer::F32(buf.into())).with_dim_names(["z", "t"]);
    rec.log_static(format!("{p}shaft/heatmap"), &Tensor::new(data))?;
    if with_profile {
        super::shaft3d::log(rec, p, sc, c, &keep)?;
    }
    Ok(())
}

fn axes(rec: &RecordingStream, path: &str, cut: f64) -> R<()> {
    let c = cut as f32;
    rec.log_static(
        path,
        &LineStrips2D::new([vec![(-c, 0.0), (c, 0.0)], vec![(0.0, -c), (0.0, c)]])
            .with_colors([GRAY])
            .with_radii([ui(0.5)]),
    )
}

/// One legend entry per colored set, stacked in a column to the right of the map (outside
/// the axes' ±cut square, so no label covers a pole or zero). Rerun's 2D views draw y
/// downwards, so the list starts at −y (the top); labels are centered on their points.
fn legend(rec: &RecordingStream, path: &str, cut: f64, entries: &[(String, [u8; 3])]) -> R<()> {
    let pos: Vec<(f32, f32)> =
        (0..entries.len()).map(|k| ((1.5 * cut) as f32, (-0.9 * cut + 0.12 * cut * k as f64) as f32)).collect();
    let colors: Vec<Color> = entries.iter().map(|e| Color::from(e.1)).collect();
    let labels: Vec<String> = entries.iter().map(|e| e.0.clone()).collect();
    rec.log_static(
        path,
        &Points2D::new(pos).with_colors(colors).with_labels(labels).with_show_labels(true).with_radii([ui(4.0)]),
    )
}

/// Logs one pole–zero set at `analysis/pz/<path>` (static, or at the current time when
/// `fixed` is false: the session's steps), the points with |s| < `cut`.
pub(crate) fn pz_points(rec: &RecordingStream, set: PzSet, v: &[C64], cut: f64, fixed: bool) -> R<()> {
    let path = format!("analysis/pz/{}", set.path());
    let pts = Points2D::new(points(v, cut)).with_colors([set.color()]).with_radii([ui(set.radius())]);
    if fixed {
        rec.log_static(path, &pts)
    } else {
        rec.log(path, &pts)
    }
}

/// Static pole–zero map: full model P, reduced P_r, P̃ = P_r + F (and the full P + F if
/// computed), and F, with |s| < `PZ_CUTOFF`.
pub(crate) fn pole_zero_map(rec: &RecordingStream, core: &Core, full: Option<&AsprCheck>) -> R<()> {
    let mut sets: Vec<(PzSet, &[C64])> = vec![
        (PzSet::PlantPoles, &core.poles),
        (PzSet::PlantZeros, &core.zeros),
        (PzSet::ReducedPoles, &core.reduced.poles),
        (PzSet::ReducedZeros, &core.reduced.zeros),
    ];
    if let Ok(d) = &core.design {
        sets.push((PzSet::PTildeZeros, &d.aspr_reduced.zeros));
        sets.push((PzSet::PfcPoles, &d.pfc.poles));
        sets.push((PzSet::PfcZeros, &d.pfc.zeros));
    }
    if let Some(f) = full {
        sets.push((PzSet::PTildeFullZeros, &f.zeros));
    }
    let mut entries = Vec::new();
    for (set, v) in sets {
        pz_points(rec, set, v, PZ_CUTOFF, true)?;
        entries.push((set.label().to_string(), set.color()));
    }
    axes(rec, "analysis/pz/axes", PZ_CUTOFF)?;
    legend(rec, "analysis/pz/legend", PZ_CUTOFF, &entries)
}

fn max_re(v: &[C64], pick: impl Fn(&C64) -> bool) -> f64 {
    v.iter().filter(|z| pick(z)).map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
}

/// The k_fr sweep on the `k_fr` timeline: low poles and zeros per slope (RHP points red), the
/// largest real parts as series, and the bisected crossings as markers at 0.
fn sweep(rec: &RecordingStream, a: &Analysis) -> R<()> {
    let s = &a.sweep;
    let scale = kfr_scale(&s.kfr);
    let seq: Vec<i64> = s.kfr.iter().map(|k| kfr_tick(*k, scale)).collect();
    for (name, lists, lhp) in [("poles", &s.low_poles, [31u8, 119, 180]), ("zeros", &s.low_zeros, [44, 160, 44])] {
        let (mut pos, mut cols, mut lens) = (Vec::new(), Vec::new(), Vec::new());
        for l in lists.iter() {
            let p = points(l, PZ_CUTOFF);
            lens.push(p.len());
            cols.extend(p.iter().map(|z| if z.0 > 0.0 { RED } else { lhp }));
            pos.extend(p);
        }
        let path = format!("analysis/sweep/map/{name}");
        rec.log_static(
            path.as_str(),
            &Points2D::update_fields().with_radii([ui(if name == "poles" { 5.0 } else { 3.5 })]),
        )?;
        rec.send_columns(
            path.as_str(),
            [TimeColumn::new_sequence(KFR, seq.clone())],
            Points2D::update_fields().with_positions(pos).with_colors(cols).columns(lens)?,
        )?;
    }
    axes(rec, "analysis/sweep/map/axes", PZ_CUTOFF)?;
    legend(
        rec,
        "analysis/sweep/map/legend",
        PZ_CUTOFF,
        &[("poles (LHP)".into(), [31, 119, 180]), ("zeros (LHP)".into(), [44, 160, 44]), ("in the RHP".into(), RED)],
    )?;
    type Pick = fn(&C64) -> bool;
    let picks: [(&str, &str, Pick, &[Vec<C64>], [u8; 3]); 3] = [
        ("zeros", "max Re of the zeros", |_| true, &s.low_zeros, [44, 160, 44]),
        ("real_pole", "max Re of the real poles", |z| z.im == 0.0, &s.low_poles, [31, 119, 180]),
        ("complex_poles", "max Re of the complex poles", |z| z.im != 0.0, &s.low_poles, [255, 127, 14]),
    ];
    for (key, name, pick, lists, color) in picks {
        let (t, v): (Vec<i64>, Vec<f64>) =
            seq.iter().zip(lists.iter()).map(|(k, l)| (*k, max_re(l, pick))).filter(|(_, v)| v.is_finite()).unzip();
        series(rec, &format!("analysis/sweep/max_re/{key}"), TimeColumn::new_sequence(KFR, t), v, name, color, 2.0)?;
    }
    let cr: Vec<i64> = [s.zero_crossing_kfr, s.real_pole_crossing_kfr, s.complex_pole_crossing_kfr]
        .into_iter()
        .flatten()
        .filter(|k| k.is_finite())
        .map(|k| kfr_tick(k, scale))
        .collect();
    let path = "analysis/sweep/crossings";
    rec.log_static(
        path,
        &SeriesPoints::new().with_names(["RHP crossing (bisected)"]).with_colors([RED]).with_marker_sizes([6.0]),
    )?;
    if !cr.is_empty() {
        let zeros = vec![0.0; cr.len()];
        rec.send_columns(path, [TimeColumn::new_sequence(KFR, cr)], Scalars::new(zeros).columns_of_unit_batches()?)?;
    }
    Ok(())
}

/// A static BarChart of y over x (bars as wide as the grid spacing).
fn bars(rec: &RecordingStream, path: &str, x: &[f64], y: &[f64], color: [u8; 4]) -> R<()> {
    let (x, y): (Vec<f64>, Vec<f64>) =
        x.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).unzip();
    if x.is_empty() {
        return Ok(());
    }
    let w = if x.len() > 1 { ((x[x.len() - 1] - x[0]) / (x.len() - 1) as f64).abs() as f32 } else { 1.0 };
    bar_chart(rec, path, &x, &y, color, w)
}

/// A static BarChart of y over x, bars `w` wide.
fn bar_chart(rec: &RecordingStream, path: &str, x: &[f64], y: &[f64], color: [u8; 4], w: f32) -> R<()> {
    rec.log_static(
        path,
        &BarChart::new(tensor1(y))
            .with_abscissa(tensor1(x))
            .with_color(Color::from(color))
            .with_widths(vec![w; x.len()]),
    )
}

/// Friction curve (4) over φ̇_L in (0, w_max], the negative-slope region in red (Fig. 2 left).
fn friction(rec: &RecordingStream, a: &Analysis) -> R<()> {
    let neg = |w: f64| a.friction_negative_slope.iter().any(|iv| w >= iv.0 && w <= iv.1);
    let (mut wp, mut tp, mut wn, mut tn) = (vec![], vec![], vec![], vec![]);
    for &[w, t] in &a.friction_curve {
        if neg(w) {
            wn.push(w);
            tn.push(t);
        } else {
            wp.push(w);
            tp.push(t);
        }
    }
    // bar width: the sample spacing
    let w = a.friction_curve.get(1).zip(a.friction_curve.first()).map_or(0.02, |(b, a)| (b[0] - a[0]) as f32);
    for (path, x, y, c) in [
        ("analysis/friction/torque", wp, tp, [31u8, 119, 180, 255]),
        ("analysis/friction/negative_slope", wn, tn, [220, 30, 30, 255]),
    ] {
        if !x.is_empty() {
            bar_chart(rec, path, &x, &y, c, w)?;
        }
    }
    Ok(())
}

/// Bode magnitude and phase of the full and the reduced model over log10 ω (Fig. 8).
fn bode(rec: &RecordingStream, a: &Analysis) -> R<()> {
    let (full, red) = (&a.bode.full, &a.bode.reduced);
    let lw: Vec<f64> = full.omega.iter().map(|w| w.log10()).collect();
    bars(rec, "analysis/bode/magnitude/full", &lw, &full.mag_db, [31, 119, 180, 255])?;
    bars(rec, "analysis/bode/magnitude/reduced", &lw, &red.mag_db, [255, 127, 14, 150])?;
    bars(rec, "analysis/bode/phase/full", &lw, &full.phase_deg, [31, 119, 180, 255])?;
    bars(rec, "analysis/bode/phase/reduced", &lw, &red.phase_deg, [255, 127, 14, 150])
}

/// A root locus as static points, coloured by gain ([`ramp`]: dark = low gain).
fn locus(rec: &RecordingStream, path: &str, locus: &Locus) -> R<()> {
    let (mut pos, mut cols) = (vec![], vec![]);
    let m = locus.len().max(2) - 1;
    for (i, r) in locus.poles.iter().enumerate() {
        let p = points(r, LOCUS_CUTOFF);
        cols.extend(std::iter::repeat_n(ramp(i as f64 / m as f64), p.len()));
        pos.extend(p);
    }
    rec.log_static(path, &Points2D::new(pos).with_colors(cols).with_radii([ui(2.0)]))
}

/// What [`analysis`] says it was doing when it fails.
const WHAT: &str = "logging the analysis";

/// Root loci: PI (16) on the full model over k_P (Fig. 4) and u = ∓k e on the reduced P̃
/// over k (Fig. 9); color from dark (low gain) to yellow (high gain).
fn loci(rec: &RecordingStream, a: &Analysis) -> crate::Result<()> {
    let loci =
        a.loci.as_ref().map_err(|e| crate::Error::RecordingInput { what: WHAT.into(), source: Box::new(e.clone()) })?;
    let e = |e| rerr(WHAT, e);
    locus(rec, "analysis/locus/pi/poles", &loci.pi).map_err(e)?;
    axes(rec, "analysis/locus/pi/axes", LOCUS_CUTOFF).map_err(e)?;
    if let Some(pt) = &loci.p_tilde_reduced {
        locus(rec, "analysis/locus/p_tilde/poles", pt).map_err(e)?;
        axes(rec, "analysis/locus/p_tilde/axes", LOCUS_CUTOFF).map_err(e)?;
    }
    Ok(())
}

/// Everything of an analysis.
pub fn analysis(rec: &RecordingStream, a: &Analysis) -> crate::Result<()> {
    let e = |e| rerr(WHAT, e);
    let full = a.aspr_full.as_ref().and_then(|r| r.as_ref().ok());
    pole_zero_map(rec, &a.core, full).map_err(e)?;
    sweep(rec, a).map_err(e)?;
    friction(rec, a).map_err(e)?;
    bode(rec, a).map_err(e)?;
    loci(rec, a)
}

/// The report: one static markdown TextDocument.
pub fn report(rec: &RecordingStream, markdown: &str) -> R<()> {
    rec.log_static("report", &TextDocument::from_markdown(markdown))
}

fn scenario_toml(sc: &Scenario) -> String {
    sc.to_toml().unwrap_or_else(|e| format!("# not serializable: {e}"))
}

/// The markdown report of an analysis.
pub(crate) fn analysis_markdown(sc: &Scenario, a: &Analysis) -> String {
    format!(
        "# {} — analysis\n\n{}\n\n```text\n{}```\n\n## Scenario\n\n```toml\n{}```\n",
        sc.name,
        sc.description,
        crate::report::analysis_text(sc, a),
        scenario_toml(sc)
    )
}

/// The design in a few lines: F(s) and L_d (or why there is none).
fn design_markdown(core: &crate::Result<Core>) -> String {
    match core {
        Ok(core) => match &core.design {
            Ok(d) => format!(
                "- F(s) = ({}) / ({})\n- L_d(s) = {}\n- P~ = P_r + F: hf gain {}, ASPR {}, law u = {}k(t) e(t)\n",
                poly::format(&d.pfc.num),
                poly::format(&d.pfc.den),
                poly::format(&d.ld),
                fmt_g(d.aspr_reduced.hf_gain, 4),
                d.aspr_reduced.aspr,
                if d.aspr_reduced.feedback_sign() < 0.0 { "−" } else { "+" }
            ),
            Err(e) => format!("- PFC design failed: {e}\n"),
        },
        Err(e) => format!("- analysis failed: {e}\n"),
    }
}

/// The markdown report of a run (with the analysis text when there is one), the design from
/// `core` (the nominal scenario's core analysis).
pub(crate) fn run_markdown(
    sc: &Scenario,
    cases: &[CaseResult],
    core: &crate::Result<Core>,
    a: Option<&Analysis>,
) -> String {
    let mut s = format!(
        "# {} — run\n\n{}\n\n## Measures\n\n```text\n{}```\n\n## Design (controller `{:?}`)\n\n{}",
        sc.name,
        sc.description,
        crate::report::run_text(sc, cases),
        sc.controller.kind,
        design_markdown(core)
    );
    if let Some(a) = a {
        s.push_str(&format!("\n## Analysis\n\n```text\n{}```\n", crate::report::analysis_text(sc, a)));
    }
    s.push_str(&format!("\n## Scenario\n\n```toml\n{}```\n", scenario_toml(sc)));
    s
}
