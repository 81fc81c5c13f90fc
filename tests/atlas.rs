//! The robustness atlas and the mesh study.

use pfclab::atlas::{self, Axis, AtlasSpec, Shard};
use pfclab::scenario::Scenario;
use std::process::Command;

fn pfclab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pfclab")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(std::path::Path::new(&format!("{}/scenarios/{name}", env!("CARGO_MANIFEST_DIR")))).unwrap()
}

fn box_axes(sc: &Scenario, count: usize) -> [Axis; 2] {
    [
        Axis::parse(&format!("tau_st=0.5:1.5:{count}"), sc).unwrap(),
        Axis::parse(&format!("J2=0.5:1.5:{count}"), sc).unwrap(),
    ]
}

/// A 3 × 3 atlas over the paper's box gives, at each point, the verdict and the measures of
/// the scenario-3 case with the same factors (same nominal controller, same plant).
#[test]
fn atlas_3x3_reproduces_scenario3_cases() {
    let mut sc = scenario("scenario3-robustness.toml");
    // coarser tolerances than the file's keep the test short; both sides use them
    sc.sim.rtol = 1e-4;
    sc.sim.atol = 1e-5;
    let cases = pfclab::sim::run_scenario(&sc).unwrap();
    let at = atlas::compute(&sc, &AtlasSpec { axes: box_axes(&sc, 3), shard: None, compare: vec![], jobs: Some(2) }).unwrap();
    let pts = &at.designs[0].points;
    assert_eq!(pts.len(), 9);
    for (c, r) in sc.cases.iter().zip(&cases) {
        let f = [c.tau_st.unwrap_or(1.0), c.j2.unwrap_or(1.0)];
        let p = pts.iter().find(|p| p.factors == f).unwrap_or_else(|| panic!("no grid point for {f:?}"));
        let s = p.sim.as_ref().unwrap();
        assert_eq!(s.bounded, r.divergence.is_none(), "{}", r.name);
        assert_eq!(s.stable, r.stable, "{}", r.name);
        assert_eq!(s.k_final, r.k_final, "{}", r.name);
        assert_eq!(s.omegal_overshoot_pct, r.omega_l.overshoot_pct, "{}", r.name);
        assert_eq!(s.omega0_t_rise, r.omega0.t_rise, "{}", r.name);
        // every case stays bounded (as the paper's Fig. 16 shows)
        assert!(s.bounded, "{}", r.name);
        // linear verdicts: P̃ with the nominal F stays minimum phase over the box, and the
        // adapted gain stays below the full-order k* (the ripple of the README)
        assert_eq!(p.linear.rhp_zeros, Some(0), "{}", r.name);
        let ks = p.linear.k_star_full.unwrap();
        assert!(ks > 5e4 && ks < 5e5 && s.k_final < ks, "{}: k* {ks}, k_final {}", r.name, s.k_final);
        assert!(p.linear.pi_stable_at_kp, "{}: PI k_P = {} should be inside {:?}", r.name, sc.controller.kp, p.linear.pi_stable);
    }
}

/// Shards merged equal the unsharded atlas bit for bit; --jobs 1 and --jobs 2 agree.
#[test]
fn sharded_merged_equals_unsharded_and_jobs_do_not_matter() {
    let dir = std::env::temp_dir().join(format!("pfclab-atlas-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = |f: &str| dir.join(f).display().to_string();
    let common = ["atlas", "scenarios/scenario1-tracking.toml", "--grid", "tau_st=0.5:1.5:3", "--grid", "J2=0.8:1.2:2", "--t-end", "12", "--rtol", "1e-4", "--atol", "1e-5"];
    let run = |extra: &[&str]| {
        let mut a: Vec<&str> = common.to_vec();
        a.extend_from_slice(extra);
        let out = pfclab(&a);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let (full, j1, s1, s2, s3, merged) = (p("full.jsonl"), p("j1.jsonl"), p("s1.jsonl"), p("s2.jsonl"), p("s3.jsonl"), p("merged.jsonl"));
    let summary = run(&["--jobs", "2", "--out", &full]);
    assert!(summary.contains("bounded%") && summary.contains("worst points"), "{summary}");
    run(&["--jobs", "1", "--out", &j1]);
    run(&["--shard", "1/3", "--out", &s1]);
    run(&["--shard", "2/3", "--out", &s2]);
    run(&["--shard", "3/3", "--out", &s3]);
    let out = pfclab(&["atlas", "merge", &s3, &s1, &s2, "--out", &merged]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let read = |f: &str| std::fs::read_to_string(f).unwrap();
    // compared as text, line by line, so that a failure shows the first differing line
    let same = |a: &str, b: &str, what: &str| {
        let (ta, tb) = (read(a), read(b));
        if let Some((la, lb)) = ta.lines().zip(tb.lines()).find(|(x, y)| x != y) {
            panic!("{what}: first difference\n  {la}\n  {lb}");
        }
        assert_eq!(ta.len(), tb.len(), "{what}: lengths differ");
    };
    same(&full, &j1, "--jobs 1 vs --jobs 2");
    same(&full, &merged, "merged shards vs the unsharded atlas");
    // a shard holds only its points; a missing shard is an error that says so
    let part = atlas::read(std::path::Path::new(&s1)).unwrap();
    assert_eq!(part.designs[0].points.iter().map(|p| p.index).collect::<Vec<_>>(), vec![0, 3]);
    let out = pfclab(&["atlas", "merge", &s1, &s2, "--out", &merged]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"), "{}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn invalid_grid_spec_is_an_error_naming_it() {
    let sc = Scenario::paper();
    for (spec, says) in [
        ("tau_st=0.5:1.5", "FROM:TO:COUNT"),
        ("tau_st:0.5:1.5:3", "NAME=FROM:TO:COUNT"),
        ("omega=0.5:1.5:3", "unknown parameter 'omega'"),
        ("J2=0.5:x:3", "TO 'x' is not a number"),
        ("J2=-0.5:1.5:3", "must be > 0"),
        ("J2=0.5:1.5:0", "COUNT"),
    ] {
        let e = Axis::parse(spec, &sc).unwrap_err().to_string();
        assert!(e.contains("--grid") && e.contains(spec) && e.contains(says), "{spec}: {e}");
    }
    assert!(Axis::parse("friction.tau_st=0.5:1.5:3", &sc).is_ok());
    assert!(Shard::parse("3/2").is_err() && Shard::parse("0/2").is_err() && Shard::parse("2/2").is_ok());
    let out = pfclab(&["atlas", "scenarios/paper.toml", "--grid", "J2=0.5:1.5:3"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("exactly two --grid"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// A second L_d is evaluated on the same grid and reported beside the scenario's.
#[test]
fn compare_ld_adds_a_design() {
    let sc = Scenario::paper();
    let mut sc = sc;
    sc.sim.t_end = 12.0;
    sc.sim.rtol = 1e-4;
    sc.sim.atol = 1e-5;
    let alt = atlas::LdChoice { name: "faster".into(), factors: vec![vec![1.0, 1.6], vec![1.0, 0.8, 0.3], vec![1.0, 2.5, 3.2], vec![1.0, 4.7, 44.3], vec![1.0, 5.0, 51.0]] };
    let axes = [Axis::parse("tau_st=1:1:1", &sc).unwrap(), Axis::parse("J2=0.5:1.5:2", &sc).unwrap()];
    let at = atlas::compute(&sc, &AtlasSpec { axes, shard: None, compare: vec![alt], jobs: Some(1) }).unwrap();
    assert_eq!(at.designs.len(), 2);
    assert_eq!(at.designs[1].name, "faster");
    // a different F gives a different adapted gain at the same point
    let (a, b) = (&at.designs[0].points[0], &at.designs[1].points[0]);
    assert_eq!(a.factors, b.factors);
    assert_ne!(a.sim.as_ref().unwrap().k_final, b.sim.as_ref().unwrap().k_final);
    assert!(atlas::summary_text(&at).contains("faster"));
}

/// The mesh study: the real-pole crossing follows −(γL + βρh²/G) at every n (h = L/n), and
/// the lowest zero pair converges as n grows.
#[test]
fn mesh_study_tracks_the_grid() {
    let mut sc = Scenario::paper();
    sc.sim.t_end = 5.0;
    sc.sim.rtol = 1e-4;
    sc.sim.atol = 1e-5;
    let rows = pfclab::converge::study(&sc, &[25, 50, 100]).unwrap();
    let p = &sc.plant;
    for r in &rows {
        let h = p.l / r.n as f64;
        let expect = -(p.gamma * p.l + p.beta * p.rho * h * h / p.g);
        let got = r.real_pole_crossing_kfr.unwrap();
        assert!((got / expect - 1.0).abs() < 1e-5, "n = {}: {got} vs {expect}", r.n);
    }
    let z: Vec<f64> = rows.iter().map(|r| r.low_zeros[0].im).collect();
    assert!((z[2] - z[1]).abs() < (z[1] - z[0]).abs(), "lowest zero pair {z:?} does not converge");
    let text = pfclab::converge::text(&sc, &rows);
    assert!(text.contains("k*_full") && text.lines().count() >= 8, "{text}");
}

/// The atlas recording holds one map per measure and design, the nine paper cases marked
/// at their grid points, the summary as the report, and a blueprint.
#[cfg(feature = "rerun")]
#[test]
fn atlas_recording_reads_back() {
    let dir = std::env::temp_dir().join(format!("pfclab-atlas-rrd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rrd = dir.join("atlas.rrd");
    let out = pfclab(&[
        "atlas", "scenarios/scenario1-tracking.toml", "--grid", "tau_st=0.5:1.5:5", "--grid", "J2=0.5:1.5:3",
        "--t-end", "12", "--rtol", "1e-3", "--atol", "1e-4", "--save", rrd.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = pfclab::record::Rrd::open(&rrd).unwrap();
    let paths = r.entity_paths();
    for m in ["verdict", "omegaL_overshoot", "omegaL_settle", "omega0_rise", "omega0_overshoot", "k_final", "k_star_full", "pi_kp_hi"] {
        assert!(paths.iter().any(|p| p.trim_start_matches('/') == format!("atlas/scenario/{m}/map")), "no map for {m}: {paths:?}");
        assert_eq!(r.static_rows(&format!("atlas/scenario/{m}/map")), 1, "{m}");
    }
    // the grid holds all nine (tau_st, J2) ∈ {0.5, 1, 1.5}² points: rows 0, 2, 4 of 5, columns 0..3
    let cases = r.positions("atlas/scenario/verdict/cases", None);
    assert_eq!(cases.len(), 1);
    let mut px = cases[0].1.clone();
    px.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(px.len(), 9);
    let cell = 8.0;
    for p in &px {
        let (col, row) = ((p[0] / cell - 0.5).round(), (p[1] / cell - 0.5).round());
        assert!((0.0..3.0).contains(&col) && [0.0, 2.0, 4.0].contains(&row), "{p:?}");
    }
    let text = r.text("report").unwrap();
    assert!(text.contains("Robustness atlas") && text.contains("worst points") && text.contains("stability map"), "{text}");
    assert!(r.has_blueprint());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The case numbers the atlas maps print are those of scenarios/scenario3-robustness.toml.
#[test]
fn paper_case_table_matches_scenario3_file() {
    let sc = scenario("scenario3-robustness.toml");
    assert_eq!(sc.cases.len(), atlas::PAPER_CASES.len());
    for (k, c) in sc.cases.iter().enumerate() {
        let (t, j) = (c.tau_st.unwrap_or(1.0), c.j2.unwrap_or(1.0));
        let entry = atlas::PAPER_CASES.iter().find(|e| e.0 == t && e.1 == j).unwrap_or_else(|| panic!("case {} ({t}, {j}) not in the table", k + 1));
        assert_eq!(entry.2 as usize, k + 1, "{}", c.name);
    }
}

/// Axes that would silently do nothing, or run backwards, are errors; so is an atlas file
/// whose points do not fit its grid (never a panic).
#[test]
fn useless_axes_and_broken_atlas_files_are_errors() {
    let sc = Scenario::paper(); // linearizes at design_slope
    let e = Axis::parse("operating_speed=0.5:1.5:3", &sc).unwrap_err().to_string();
    assert!(e.contains("no effect"), "{e}");
    let e = Axis::parse("J2=1.5:0.5:3", &sc).unwrap_err().to_string();
    assert!(e.contains("FROM <= TO"), "{e}");
    let mut sc0 = sc.clone();
    sc0.plant.beta = 0.0;
    let e = Axis::parse("beta=0.5:1.5:3", &sc0).unwrap_err().to_string();
    assert!(e.contains("would not change anything"), "{e}");

    let dir = std::env::temp_dir().join(format!("pfclab-atlas-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.jsonl");
    let out = pfclab(&["atlas", "scenarios/paper.toml", "--grid", "J2=0.9:1.1:2", "--grid", "tau_st=1:1:1", "--t-end", "2", "--rtol", "1e-3", "--atol", "1e-4", "--out", good.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&good).unwrap();
    // a point moved outside the 2 × 1 grid, and a trailing blank line (which is fine)
    let bad = dir.join("bad.jsonl");
    std::fs::write(&bad, text.replacen("\"index\":1,\"i\":1,\"j\":0", "\"index\":7,\"i\":7,\"j\":0", 1) + "\n").unwrap();
    let merged = dir.join("m.jsonl");
    let out = pfclab(&["atlas", "merge", bad.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not fit") && !err.contains("panicked"), "{err}");
    std::fs::write(&bad, text.clone() + "\n\n").unwrap();
    let out = pfclab(&["atlas", "merge", bad.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&merged).unwrap(), text);
    let _ = std::fs::remove_dir_all(&dir);
}
