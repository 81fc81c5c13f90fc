//! Rerun recordings: written with the adapter, read back with Rerun's own decoder, and
//! compared with what the numerics computed (exact equality: the recording stores f64
//! signals and field frames; the heat map stores f32).
#![cfg(feature = "rerun")]

mod common;

use common::{Pfclab, TempDir, SHORT_RUN};
use pfclab::record::{self, Playback, Rrd, Sink};
use pfclab::scenario::Scenario;
use pfclab::sim::CaseResult;
use std::path::PathBuf;

/// The scenario file `scenarios/FILE` run to `t_end` on a shaft of `n` intervals.
fn scenario(file: &str, t_end: f64, n: usize) -> Scenario {
    let mut sc = common::scenario(file);
    sc.sim.t_end = t_end;
    sc.plant.n = n;
    sc.validate().unwrap();
    sc
}

/// `sc` run and recorded to `TAG.rrd` in a scratch folder of that tag: the folder, the cases,
/// the recording read back, and its path.
fn run_and_record(sc: &Scenario, tag: &str) -> (TempDir, Vec<CaseResult>, Rrd, PathBuf) {
    let dir = TempDir::new(tag);
    let cases = pfclab::sim::run_scenario(sc).unwrap();
    let path = dir.join(format!("{tag}.rrd"));
    record::record_run(&Sink::Save(path.clone()), Playback::FromStart, sc, &cases, &pfclab::analysis::core(sc))
        .unwrap();
    let r = Rrd::open(&path).unwrap();
    (dir, cases, r, path)
}

fn nanos(t: f64) -> i64 {
    (1e9 * t).round() as i64
}

const SIGNALS: [&str; 8] = ["r", "y_r", "omega_0", "omega_L", "ytilde", "e", "u", "k"];

/// The one shape of a recording's entities: per-case data under `cases/<case>/{signals,shaft,
/// verdict}/…`, the scenario's analysis and report at the top, nothing else.
fn assert_one_shape(r: &Rrd) {
    for e in r.entity_paths() {
        let parts: Vec<&str> = e.split('/').collect();
        let ok = match parts[0] {
            "cases" => parts.len() > 3 && ["signals", "shaft", "verdict"].contains(&parts[2]),
            "analysis" | "report" | "__properties" => true,
            _ => false,
        };
        assert!(ok, "{e} is not of the one shape");
    }
}

#[test]
fn run_recording_holds_the_simulated_signals_and_field() {
    let sc = scenario("scenario1-tracking.toml", 12.0, 40);
    let (_dir, cases, r, path) = run_and_record(&sc, "run");
    let tr = &cases[0].trace;

    // one case, the same shape as several: cases/<the scenario's name>/…
    const P: &str = "cases/scenario1-tracking/";
    assert_eq!(record::case_prefixes(&cases), [P]);
    assert_one_shape(&r);
    assert_eq!(r.cases().into_iter().collect::<Vec<_>>(), ["scenario1-tracking"]);
    let ents = r.entity_paths();
    for k in SIGNALS {
        assert!(ents.contains(&format!("{P}signals/{k}")), "{P}signals/{k} missing: {ents:?}");
    }
    for e in [
        &format!("{P}shaft/profile"),
        &format!("{P}shaft/heatmap"),
        "analysis/pz/plant/poles",
        "analysis/pz/plant/zeros",
        "analysis/pz/pfc/poles",
        "report",
    ] {
        assert!(ents.contains(e), "{e} missing: {ents:?}");
    }
    // the series are named with their units (Signal::description, Signal::unit)
    assert_eq!(r.labels(&format!("{P}signals/omega_0"), "SeriesLines:names"), ["φ̇₀ (motor) [rad/s]"]);
    assert_eq!(r.labels(&format!("{P}signals/u"), "SeriesLines:names"), ["u (control torque) [N m]"]);
    assert_eq!(r.labels(&format!("{P}signals/k"), "SeriesLines:names"), ["k(t) (adaptive gain) [N m s/rad]"]);
    assert!(r.has_blueprint(), "no blueprint in the recording");
    assert_eq!(r.recordings, 1);
    // the default layout: signals, field (profile and heat map), pole-zero map, report
    let views = r.blueprint_views();
    let has = |class: &str, origin: &str| views.iter().any(|v| v.0 == class && v.1 == origin);
    assert_eq!(views.iter().filter(|v| v.0 == "TimeSeries").count(), 4, "{views:?}");
    assert!(
        has("BarChart", &format!("/{P}shaft/profile")) && has("Tensor", &format!("/{P}shaft/heatmap")),
        "{views:?}"
    );
    assert!(has("2D", "/analysis/pz") && has("TextDocument", "/report"), "{views:?}");
    // the full-order closed loop at the end state (the verdict's evidence)
    assert!(has("2D", &format!("/{P}verdict/closed_loop")), "{views:?}");
    assert!(
        ents.contains(&format!("{P}verdict/closed_loop/stable"))
            && ents.contains(&format!("{P}verdict/closed_loop/unstable")),
        "{ents:?}"
    );
    assert!(has("3D", &format!("/{P}shaft/3d")), "the shaft in 3D: {views:?}");
    assert_eq!(views.len(), 10, "{views:?}");
    // every view shows data: each of its queries selects an entity of the recording
    let queries = r.blueprint_view_queries();
    assert_eq!(queries.len(), 10);
    for (class, name, q) in &queries {
        assert!(!q.is_empty() && q.iter().all(|q| !r.matching(q).is_empty()), "{class} '{name}': {q:?}");
    }
    let titles: Vec<&str> = queries.iter().filter(|v| v.0 == "TimeSeries").map(|v| v.1.as_str()).collect();
    for t in
        ["speeds r, y_r, φ̇0, φ̇L, ỹ [rad/s]", "error e [rad/s]", "control u [N m]", "adaptive gain k(t) [N m s/rad]"]
    {
        assert!(titles.contains(&t), "{t}: {titles:?}");
    }
    assert!(queries.iter().any(|v| v.1 == "error e [rad/s]" && v.2 == [format!("/{P}signals/e")]), "{queries:?}");
    // the 3D shaft: static disks, one row of colours and stripes per field frame
    assert_eq!(r.static_rows(&format!("{P}shaft/3d/disks")), 1);
    assert_eq!(r.rows(&format!("{P}shaft/3d/disks"), "sim_time"), r.rows(&format!("{P}shaft/profile"), "sim_time"));
    assert!(r.rows(&format!("{P}shaft/3d/disks"), "sim_time") > 10);
    assert!(r.timelines().contains("sim_time"));
    shaft_in_3d(&r, &sc, tr, P, 41);
    assert!(record::read::verify(&path).unwrap().contains("1 case(s) under cases/"));

    // every signal: one row per output sample, times and values exactly the trace's
    let by_key = |k: &str| -> &Vec<f64> {
        match k {
            "r" => &tr.r,
            "y_r" => &tr.yr,
            "omega_0" => &tr.omega0,
            "omega_L" => &tr.omega_l,
            "ytilde" => &tr.ytilde,
            "e" => &tr.e,
            "u" => &tr.u,
            _ => &tr.k,
        }
    };
    assert_eq!(tr.t.len(), 1201, "12 s at output_dt = 0.01 s");
    for k in SIGNALS {
        let s = r.scalars(&format!("{P}signals/{k}"), "sim_time");
        assert_eq!(s.len(), tr.t.len(), "rows of signals/{k}");
        assert_eq!(r.rows(&format!("{P}signals/{k}"), "sim_time"), tr.t.len());
        for (i, (t, v)) in s.iter().enumerate() {
            assert_eq!(*t, nanos(tr.t[i]), "time of row {i} of {k}");
            assert_eq!(*v, by_key(k)[i], "value of row {i} of {k}");
        }
    }

    // the field: one bar chart per frame (25 frames/s of sim time), n + 1 values each
    let frames = r.tensors(&format!("{P}shaft/profile"), "BarChart:values", Some("sim_time"));
    assert_eq!(tr.field.len(), 301, "12 s at 25 frames/s, both ends");
    assert_eq!(frames.len(), tr.field.len());
    for (j, (t, shape, v)) in frames.iter().enumerate() {
        assert_eq!(*t, nanos(tr.field_t[j]));
        assert_eq!(shape, &vec![41u64], "n + 1 = 41 nodes");
        assert_eq!(v, &tr.field[j]);
    }
    let z = r.tensors(&format!("{P}shaft/profile"), "BarChart:abscissa", None);
    assert_eq!(z.len(), 1);
    assert_eq!(z[0].2.len(), 41);
    assert!((z[0].2[40] - sc.plant.l).abs() < 1e-9 * sc.plant.l, "abscissa ends at z = L");

    // the heat map: [n + 1, frames], f32
    let h = r.tensors(&format!("{P}shaft/heatmap"), "Tensor:data", None);
    assert_eq!(h.len(), 1);
    assert_eq!(h[0].1, vec![41u64, 301]);
    let (i, j) = (17, 250);
    assert_eq!(h[0].2[i * 301 + j], tr.field[j][i] as f32 as f64);

    // the report names the scenario and carries the measures and the design
    let text = r.text("report").unwrap();
    assert!(text.contains("scenario1-tracking") && text.contains("Measures") && text.contains("F(s)"), "{text}");
    assert!(text.contains("units: times in s, overshoots in % of the step, k_final in N m s/rad"), "{text}");
    // poles of the design's full model below the cutoff
    let core = pfclab::analysis::core(&sc).unwrap();
    let p = r.positions("analysis/pz/plant/poles", None);
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].1.len(), core.poles.iter().filter(|z| z.norm() < 25.0).count());
}

/// The 3D shaft of a run recording (`p`: the case prefix `cases/<case>/`, `n1` = n + 1 nodes): n + 1 disks
/// over the drawn length, coloured by φ̇ over the fixed range, two stripes turned by the
/// twist relative to the motor times the factor on the load label, and the default camera
/// and floor grid in the blueprint.
fn shaft_in_3d(r: &Rrd, sc: &Scenario, tr: &pfclab::sim::Trace, p: &str, n1: usize) -> f64 {
    use pfclab::record::shaft3d::{self, colour_range, twist_scale, twists, viridis, DRAWN_LENGTH, EYE, STRIPE_ANGLES};
    let e = |s: &str| format!("{p}shaft/3d/{s}");
    let c = r.vec3s(&e("disks"), "Cylinders3D:centers", None);
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].1.len(), n1, "n + 1 disks");
    assert_eq!((c[0].1[0][2], c[0].1[n1 - 1][2]), (0.0, DRAWN_LENGTH), "z from the motor to the load, compressed");
    let frames = tr.field.len();
    assert!(frames <= shaft3d::MAX_FRAMES);
    let keep: Vec<usize> = (0..frames).collect();
    let tw = twists(&tr.field_t, &tr.field, &keep);
    let f = twist_scale(&tw);
    let labels = r.labels(&e("labels"), "Points3D:labels");
    assert!(
        labels.iter().any(|l| l.contains(&format!("z = {} m", sc.plant.l))
            && l.ends_with(&format!("twist {}", shaft3d::fmt_scale(f)))),
        "{labels:?}"
    );
    let (lo, hi) = colour_range(sc);
    let bar = r.labels(&e("colour_bar/labels"), "Points3D:labels");
    assert!(
        bar.first().is_some_and(|l| l.contains(&format!("{lo} rad/s")))
            && bar.last().is_some_and(|l| l.contains(&format!("{hi} rad/s"))),
        "{bar:?}"
    );
    let cols = r.colors(&e("disks"), "Cylinders3D:colors", Some("sim_time"));
    let strips = r.strips3d(&e("stripes"), Some("sim_time"));
    assert_eq!((cols.len(), strips.len()), (frames, frames));
    for j in [0, frames / 2, frames - 1] {
        assert_eq!(cols[j].0, nanos(tr.field_t[j]));
        for i in [0, n1 / 2, n1 - 1] {
            assert_eq!(
                cols[j].1[i],
                viridis((tr.field[j][i] - lo) / (hi - lo)).0 .0,
                "colour of disk {i} in frame {j}"
            );
            for (s, a0) in STRIPE_ANGLES.iter().enumerate() {
                let q = strips[j].1[s][i];
                let d = (q[1] as f64).atan2(q[0] as f64) - (a0 + f * tw[j][i]);
                let d = d - (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
                assert!(d.abs() < 1e-5, "stripe {s}, disk {i}, frame {j}: off by {d} rad");
            }
        }
    }
    // the default camera and the floor of the 3D view
    let v = r.blueprint_view_path("3D", &format!("/{p}shaft/3d")).expect("3D view");
    assert_eq!(r.blueprint_vec3(&format!("{v}/EyeControls3D"), "EyeControls3D:position"), vec![EYE.0]);
    assert_eq!(r.blueprint_vec3(&format!("{v}/EyeControls3D"), "EyeControls3D:look_target"), vec![EYE.1]);
    assert_eq!(r.blueprint_vec3(&format!("{v}/EyeControls3D"), "EyeControls3D:eye_up"), vec![EYE.2]);
    assert!(r.blueprint_components(&format!("{v}/LineGrid3D")).contains("LineGrid3D:plane"));
    let name = r.blueprint_views().into_iter().find(|x| x.0 == "3D").map(|x| x.2).unwrap_or_default();
    assert!(
        name.contains("z compressed")
            && name.contains(&format!("L = {} m", sc.plant.l))
            && name.contains(&format!("from {lo} (purple) to {hi} rad/s")),
        "{name}"
    );
    // the largest drawn twist: between 36° and 90°
    let m = tw.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs())) * f;
    assert!(m > std::f64::consts::FRAC_PI_2 / 2.5 && m <= std::f64::consts::FRAC_PI_2 + 1e-9, "{m}");
    f
}

#[test]
fn stick_slip_is_visible_on_the_3d_shaft() {
    // PI with k_P = 2e5 (Fig. 6): the load sticks and slips while the motor holds r = 2 rad/s
    let sc = scenario("pi-kp2e5.toml", 20.0, 20);
    let (_dir, cases, r, _) = run_and_record(&sc, "stick-slip");
    let tr = &cases[0].trace;
    let f = shaft_in_3d(&r, &sc, tr, "cases/pi-kp2e5/", 21);
    // over the last 10 s the load end's drawn twist swings by more than 20°, and its colour
    // runs from standstill (φ̇_L < 0.5 rad/s) to faster than the motor
    let keep: Vec<usize> = (0..tr.field.len()).collect();
    let tw = pfclab::record::shaft3d::twists(&tr.field_t, &tr.field, &keep);
    let late: Vec<usize> = keep.iter().copied().filter(|&j| tr.field_t[j] >= 10.0).collect();
    let (a, b) =
        late.iter().map(|&j| f * tw[j][20]).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    assert!(b - a > 20f64.to_radians(), "drawn twist swing {:.1}°", (b - a).to_degrees());
    let (lo, hi) = late
        .iter()
        .map(|&j| tr.field[j][20])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    assert!(lo < 0.5 && hi > 2.5, "φ̇_L in {lo} … {hi}");
}

#[test]
fn analysis_recording_has_the_sweep_on_the_kfr_timeline() {
    let mut sc = Scenario::paper();
    sc.plant.n = 30;
    sc.analysis.sweep_points = 41;
    let a = pfclab::analysis::analyze(&sc).unwrap();
    let dir = TempDir::new("analysis");
    let path = dir.join("analysis.rrd");
    record::record_analysis(&Sink::Save(path.clone()), Playback::FromStart, &sc, &a).unwrap();
    let r = Rrd::open(&path).unwrap();
    assert!(r.has_blueprint());
    assert!(r.timelines().contains("k_fr"));
    let views = r.blueprint_views();
    for origin in ["/analysis/pz", "/analysis/sweep/map", "/analysis/locus/pi", "/analysis/locus/p_tilde"] {
        assert!(views.iter().any(|v| v.0 == "2D" && v.1 == origin), "{origin}: {views:?}");
    }
    for origin in ["/analysis/friction", "/analysis/bode/magnitude", "/analysis/bode/phase"] {
        assert!(views.iter().any(|v| v.0 == "BarChart" && v.1 == origin), "{origin}: {views:?}");
    }
    assert!(views.iter().any(|v| v.0 == "TimeSeries" && v.2.contains("over k_fr")), "{views:?}");

    // one row per slope of the sweep, at k_fr in 10⁻³ N m s, with the low poles of that slope
    let s = &a.sweep;
    assert_eq!(s.kfr.len(), 41);
    assert_eq!(r.rows("analysis/sweep/map/poles", "k_fr"), s.kfr.len());
    assert_eq!(r.rows("analysis/sweep/map/zeros", "k_fr"), s.kfr.len());
    let rows = r.positions("analysis/sweep/map/poles", Some("k_fr"));
    assert_eq!(rows.len(), s.kfr.len());
    for (i, (t, pts)) in rows.iter().enumerate() {
        assert_eq!(*t, record::kfr_tick(s.kfr[i], record::kfr_scale(&s.kfr)));
        assert_eq!(pts.len(), s.low_poles[i].iter().filter(|z| z.norm() < 25.0).count());
    }
    let zr = r.scalars("analysis/sweep/max_re/zeros", "k_fr");
    assert_eq!(zr.len(), s.kfr.len());
    for (i, (_, v)) in zr.iter().enumerate() {
        let m = s.low_zeros[i].iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(*v, m);
    }
    let nc = [s.zero_crossing_kfr, s.real_pole_crossing_kfr, s.complex_pole_crossing_kfr].iter().flatten().count();
    assert!(nc >= 2, "the paper's design has RHP crossings in [-100, 20]");
    let cr = r.scalars("analysis/sweep/crossings", "k_fr");
    assert_eq!(cr.len(), nc);
    assert_eq!(record::kfr_scale(&s.kfr), 1.0, "steps of 3 N m s");
    assert!(cr.iter().any(|(t, _)| *t == s.zero_crossing_kfr.unwrap().round() as i64));
    assert_eq!(record::kfr_scale(&[-1.0, -0.5, 0.0]), 10.0);
    assert_eq!(record::kfr_scale(&[-1.0, -0.99]), 100.0);

    // static maps and curves
    let ents = r.entity_paths();
    for e in [
        "analysis/pz/plant/poles",
        "analysis/pz/reduced/poles",
        "analysis/pz/p_tilde/zeros",
        "analysis/pz/pfc/poles",
        "analysis/pz/pfc/zeros",
        "analysis/friction/torque",
        "analysis/friction/negative_slope",
        "analysis/bode/magnitude/full",
        "analysis/bode/magnitude/reduced",
        "analysis/bode/phase/full",
        "analysis/locus/pi/poles",
        "analysis/locus/p_tilde/poles",
        "report",
    ] {
        assert!(ents.contains(e), "{e} missing: {ents:?}");
    }
    let red = r.positions("analysis/pz/reduced/poles", None);
    assert_eq!(red[0].1.len(), 5, "n_r = 5");
    let bode = r.tensors("analysis/bode/magnitude/full", "BarChart:values", None);
    assert_eq!(bode[0].2, a.bode.full.mag_db);
    // the negative-slope bars lie inside the negative-slope interval of (4)
    let iv = a.friction_negative_slope[0];
    let w = r.tensors("analysis/friction/negative_slope", "BarChart:abscissa", None);
    assert!(!w[0].2.is_empty() && w[0].2.iter().all(|x| *x >= iv.0 && *x <= iv.1));
    assert!(r.text("report").unwrap().contains("paper vs pfclab"));
}

#[test]
fn every_case_of_scenario3_has_its_own_path() {
    let sc = scenario("scenario3-robustness.toml", 2.0, 20);
    let (_dir, cases, r, path) = run_and_record(&sc, "cases");
    assert_eq!(cases.len(), 9);
    // the same shape as one case: cases/<the slug of the case's name>/…
    let slugs = [
        "case_1_nominal",
        "case_2_0_5_0_5",
        "case_3_0_5_1_0",
        "case_4_0_5_1_5",
        "case_5_1_0_0_5",
        "case_6_1_0_1_5",
        "case_7_1_5_0_5",
        "case_8_1_5_1_0",
        "case_9_1_5_1_5",
    ];
    assert_eq!(record::case_slugs(&cases.iter().map(|c| c.name.as_str()).collect::<Vec<_>>()), slugs);
    assert_eq!(r.cases().into_iter().collect::<Vec<_>>(), slugs);
    assert_one_shape(&r);
    for (i, c) in cases.iter().enumerate() {
        let p = format!("cases/{}/", slugs[i]);
        let s = r.scalars(&format!("{p}signals/omega_0"), "sim_time");
        assert_eq!(s.len(), c.trace.t.len());
        assert!(s.iter().zip(&c.trace.omega0).all(|(a, b)| a.1 == *b), "case {}", i + 1);
        for k in SIGNALS {
            assert!(r.rows(&format!("{p}signals/{k}"), "sim_time") > 0, "{p}signals/{k}");
        }
        // the profile for the nominal case only, the heat map for every case
        let f = r.tensors(&format!("{p}shaft/profile"), "BarChart:values", Some("sim_time"));
        assert_eq!(f.len(), if i == 0 { c.trace.field.len() } else { 0 });
        assert!(f.iter().all(|x| x.1 == vec![21u64]));
        let h = r.tensors(&format!("{p}shaft/heatmap"), "Tensor:data", None);
        assert_eq!(h[0].1, vec![21u64, c.trace.field.len() as u64]);
        // the legend names the case
        assert_eq!(
            r.labels(&format!("{p}signals/omega_0"), "SeriesLines:names"),
            [format!("φ̇₀ (motor) [rad/s]: {}", c.name)]
        );
    }
    assert_eq!(sc.nominal_case(), 0);
    assert!(r.has_blueprint());
    // the views: every case's φ̇0, φ̇L and k(t), the nominal case's field, 3D shaft and poles;
    // each query selects data
    let queries = r.blueprint_view_queries();
    assert_eq!(queries.len(), 10, "{queries:?}");
    for (class, name, q) in &queries {
        assert!(!q.is_empty() && q.iter().all(|q| !r.matching(q).is_empty()), "{class} '{name}': {q:?}");
    }
    let every = queries.iter().find(|v| v.1.starts_with("φ̇0 [rad/s] of every case")).expect("the Fig. 16 view");
    assert_eq!(every.2, slugs.map(|c| format!("/cases/{c}/signals/omega_0")));
    let views = r.blueprint_views();
    let has = |class: &str, origin: &str| views.iter().any(|v| v.0 == class && v.1 == origin);
    let nom = "/cases/case_1_nominal/";
    assert!(
        has("BarChart", &format!("{nom}shaft/profile"))
            && has("Tensor", &format!("{nom}shaft/heatmap"))
            && has("2D", &format!("{nom}verdict/closed_loop")),
        "{views:?}"
    );
    shaft_in_3d(&r, &sc, &cases[0].trace, "cases/case_1_nominal/", 21);
    assert!(record::read::verify(&path).unwrap().contains("9 case(s) under cases/"));
}

#[test]
fn verify_refuses_per_case_data_at_the_top_and_views_without_data() {
    use rerun::blueprint::{Blueprint, Horizontal, TextDocumentView, TimeSeriesView};
    let dir = TempDir::new("shape");
    let write = |name: &str, entity: &str, view_of: &str| -> PathBuf {
        let p = dir.join(name);
        let bp = Blueprint::new(Horizontal::new([
            TextDocumentView::new("report").with_origin("/report").into(),
            TimeSeriesView::new("speeds").with_origin("/").with_contents([format!("+ /{view_of}")]).into(),
        ]));
        let rec = rerun::RecordingStreamBuilder::new(record::APP_ID).with_blueprint(bp).save(&p).unwrap();
        rec.log_static("report", &rerun::TextDocument::new("a report")).unwrap();
        rec.set_duration_secs(record::SIM_TIME, 0.0);
        rec.log(entity, &rerun::Scalars::single(1.0)).unwrap();
        rec.flush_blocking().unwrap();
        drop(rec);
        p
    };
    let good = write("shape-good.rrd", "cases/a/signals/omega_0", "cases/a/signals/omega_0");
    let ok = record::read::verify(&good).unwrap();
    assert!(ok.contains(": ok,") && ok.contains("1 case(s)"), "{ok}");
    let top = write("shape-top.rrd", "signals/omega_0", "signals/omega_0");
    let e = record::read::verify(&top).unwrap_err().to_string();
    assert!(e.contains("per-case data at the top (signals/omega_0)"), "{e}");
    let odd = write("shape-odd.rrd", "cases/a/omega_0", "cases/a/omega_0");
    let e = record::read::verify(&odd).unwrap_err().to_string();
    assert!(e.contains("cases/a/omega_0 is not of the shape"), "{e}");
    // a view of a path that has no data: the panel would be empty
    let empty = write("shape-empty.rrd", "cases/a/signals/omega_0", "cases/b/signals/omega_0");
    let e = record::read::verify(&empty).unwrap_err().to_string();
    assert!(e.contains("'speeds' shows an entity that has no data: /cases/b/signals/omega_0"), "{e}");
}

#[test]
fn the_same_scenario_gives_the_same_logged_values() {
    let sc = scenario("scenario2-noise.toml", 3.0, 20);
    let (_dir_a, _, a, _) = run_and_record(&sc, "same0");
    let (_dir_b, _, b, _) = run_and_record(&sc, "same1");
    let (a, b) = (&a, &b);
    assert_eq!(a.entity_paths(), b.entity_paths());
    assert_eq!(a.rows_per_timeline(), b.rows_per_timeline());
    const P: &str = "cases/scenario2-noise/";
    for k in SIGNALS {
        let e = format!("{P}signals/{k}");
        let (x, y) = (a.scalars(&e, "sim_time"), b.scalars(&e, "sim_time"));
        assert!(!x.is_empty());
        assert_eq!(x, y, "{e}");
    }
    let (profile, heat) = (format!("{P}shaft/profile"), format!("{P}shaft/heatmap"));
    assert!(!a.tensors(&profile, "BarChart:values", Some("sim_time")).is_empty());
    assert_eq!(
        a.tensors(&profile, "BarChart:values", Some("sim_time")),
        b.tensors(&profile, "BarChart:values", Some("sim_time"))
    );
    assert_eq!(a.tensors(&heat, "Tensor:data", None), b.tensors(&heat, "Tensor:data", None));
    // the report too, except for the wall-clock times it states
    let strip = |t: Option<String>| {
        t.unwrap().lines().filter(|l| !l.contains("wall") && !l.contains("timing:")).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(strip(a.text("report")), strip(b.text("report")));
}

#[test]
fn record_cli_writes_one_file_per_scenario_and_verifies_it() {
    let dir = TempDir::new("cli-out");
    let stdout = Pfclab::new(["record", "scenarios/scenario1-tracking.toml", "scenarios/pi-kp405.toml", "--out"])
        .arg(&dir)
        .args(["--t-end", "2", "--n", "20", "--no-analysis"])
        .ok();
    assert_eq!(stdout.lines().filter(|l| l.contains(": ok,")).count(), 2, "{stdout}");
    for name in ["scenario1-tracking", "pi-kp405"] {
        let p = dir.join(format!("{name}.rrd"));
        Pfclab::new(["record", "--verify"]).arg(&p).ok();
        let r = Rrd::open(&p).unwrap();
        assert_eq!(r.scalars(&format!("cases/{name}/signals/omega_0"), "sim_time").len(), 201);
    }
    // a file that is not a recording: a clear error naming it
    let bogus = dir.join("bogus.rrd");
    std::fs::write(&bogus, b"not a recording").unwrap();
    Pfclab::new(["record", "--verify"]).arg(&bogus).fails(&["bogus.rrd"]);
}

#[test]
fn sink_errors_name_what_is_wrong() {
    // unwritable path
    Pfclab::line(SHORT_RUN).words("--save /nonexistent-dir/x.rrd").fails(&["/nonexistent-dir"]);
    // no viewer on PATH
    Pfclab::new(["analyze", "--n", "10", "--spawn"])
        .env("PATH", "/nonexistent-bin")
        .fails(&["rerun-sdk==0.36.3", "cargo install rerun-cli"]);
    // no viewer listening (a port nothing serves)
    Pfclab::new(["analyze", "--n", "10", "--connect=rerun+http://127.0.0.1:9/proxy"])
        .fails(&["no Rerun viewer listening at rerun+http://127.0.0.1:9/proxy"]);
    // one sink at a time
    Pfclab::new(["analyze", "--n", "10", "--spawn", "--save", "/tmp/x.rrd"]).fails(&[]);
    // --save writes a readable analysis recording
    let dir = TempDir::new("cli-analysis");
    let p = dir.join("cli-analysis.rrd");
    Pfclab::new(["analyze", "--n", "20", "--save"]).arg(&p).ok();
    let r = Rrd::open(&p).unwrap();
    assert!(r.has_blueprint());
    assert_eq!(r.rows("analysis/sweep/map/poles", "k_fr"), Scenario::paper().analysis.sweep_points);
}
