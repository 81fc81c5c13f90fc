//! The robustness atlas and the mesh study.

mod common;

use common::{entries, scenario, Pfclab, TempDir, SMALL_ATLAS};
use pfclab::atlas::{self, AtlasSpec, Axis, Sampling, Shard};
use pfclab::scenario::Scenario;
use pfclab::sim::verdict::Verdict;
use std::path::Path;
use std::time::Duration;

fn box_axes(sc: &Scenario, count: usize) -> Vec<Axis> {
    vec![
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
    (sc.sim.rtol, sc.sim.atol) = (1e-4, 1e-5);
    let cases = pfclab::sim::run_scenario(&sc).unwrap();
    let at = atlas::compute(&sc, &AtlasSpec { jobs: Some(2), ..AtlasSpec::grid(box_axes(&sc, 3)) }).unwrap();
    let pts = &at.designs[0].points;
    assert_eq!(pts.len(), 9);
    for (c, r) in sc.cases.iter().zip(&cases) {
        let f = [c.tau_st.unwrap_or(1.0), c.j2.unwrap_or(1.0)];
        let p = pts.iter().find(|p| p.factors == f).unwrap_or_else(|| panic!("no grid point for {f:?}"));
        let s = p.sim.as_ref().unwrap();
        assert_eq!(s.bounded, r.divergence.is_none(), "{}", r.name);
        assert_eq!(s.stable, r.is_stable(), "{}", r.name);
        assert_eq!(s.verdict, r.stability.verdict, "{}", r.name);
        // the paper's box: every case is spillover (the full-order loop at the adapted gain)
        assert_eq!(s.verdict.word(), "spillover", "{}", r.name);
        // the margin is the run's own, at its end state; the design point's k* agrees to 0.5 %
        // (k*_full hardly depends on the friction slope: it is set by the highest shaft modes)
        let fo = r.stability.full_order.as_ref().unwrap();
        assert_eq!(s.margin, fo.margin, "{}", r.name);
        let lin = s.k_final / p.linear.k_star_full.unwrap();
        assert!((s.margin.unwrap() - lin).abs() < 5e-3 * lin, "{}: {:?} vs {lin}", r.name, s.margin);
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
        assert!(
            p.linear.pi_stable_at_kp,
            "{}: PI k_P = {} should be inside {:?}",
            r.name, sc.controller.kp, p.linear.pi_stable
        );
    }
}

/// Shards merged equal the unsharded atlas bit for bit; --jobs 1 and --jobs 2 agree.
#[test]
fn sharded_merged_equals_unsharded_and_jobs_do_not_matter() {
    let dir = TempDir::new("shards");
    let p = |f: &str| dir.file(f);
    let base = "atlas scenarios/scenario1-tracking.toml --grid tau_st=0.5:1.5:3 --grid J2=0.8:1.2:2 --t-end 12 \
        --rtol 1e-4 --atol 1e-5";
    let run = |extra: &[&str]| Pfclab::line(base).args(extra).ok();
    let (full, j1, s1, s2, s3, merged) =
        (p("full.jsonl"), p("j1.jsonl"), p("s1.jsonl"), p("s2.jsonl"), p("s3.jsonl"), p("merged.jsonl"));
    let summary = run(&["--jobs", "2", "--out", &full]);
    assert!(
        summary.contains("verdicts [% of the points]")
            && summary.contains("worst points")
            && summary.contains("marginal verdict shares"),
        "{summary}"
    );
    run(&["--jobs", "1", "--out", &j1]);
    run(&["--shard", "1/3", "--out", &s1]);
    run(&["--shard", "2/3", "--out", &s2]);
    run(&["--shard", "3/3", "--out", &s3]);
    Pfclab::new(["atlas", "merge", &s3, &s1, &s2, "--out", &merged]).ok();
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
    let part = atlas::read(Path::new(&s1)).unwrap();
    assert_eq!(part.designs[0].points.iter().map(|p| p.index).collect::<Vec<_>>(), vec![0, 3]);
    Pfclab::new(["atlas", "merge", &s1, &s2, "--out", &merged]).fails(&["missing"]);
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
    // sampled ranges have no COUNT and need FROM < TO; a sample needs a method and a size
    assert!(Axis::parse_range("J2=0.5:1.5", &sc).unwrap().count.is_none());
    for (spec, says) in [("J2=0.5:1.5:3", "FROM:TO (a sampled design has no COUNT)"), ("J2=1:1", "FROM < TO")] {
        let e = Axis::parse_range(spec, &sc).unwrap_err().to_string();
        assert!(e.contains("--param") && e.contains(says), "{spec}: {e}");
    }
    for (spec, says) in [
        ("sobol", "sobol:N or lhs:N"),
        ("halton:8", "unknown method 'halton'"),
        ("lhs:0", "N must be"),
        ("lhs:x", "not a whole number"),
    ] {
        let e = Sampling::parse(spec, 1).unwrap_err().to_string();
        assert!(e.contains("--sample") && e.contains(says), "{spec}: {e}");
    }
    // 1 … 6 grid axes; seven is an error that points to sampling
    let seven: Vec<String> =
        ["rho", "G", "gamma", "L", "J1", "J2", "beta"].iter().map(|n| format!("--grid={n}=1:1:1")).collect();
    Pfclab::new(["atlas", "scenarios/paper.toml"]).args(&seven).fails(&["1 to 6 --grid"]);
    let axes: Vec<Axis> = ["rho", "G", "gamma", "L", "J1", "J2", "beta"]
        .iter()
        .map(|n| Axis::parse(&format!("{n}=1:1:1"), &sc).unwrap())
        .collect();
    let e = atlas::check_design(&Sampling::Grid, &axes).unwrap_err().to_string();
    assert!(e.contains("--sample sobol:N"), "{e}");
    let e = atlas::check_design(&Sampling::Grid, &[axes[0].clone(), axes[0].clone()]).unwrap_err().to_string();
    assert!(e.contains("same parameter"), "{e}");
}

/// A second L_d is evaluated on the same grid and reported beside the scenario's.
#[test]
fn compare_ld_adds_a_design() {
    let sc = Scenario::paper();
    let mut sc = sc;
    sc.sim.t_end = 12.0;
    (sc.sim.rtol, sc.sim.atol) = (1e-4, 1e-5);
    // the paper's L_d with a faster real root
    let mut factors = sc.design.ld_factors.clone();
    factors[0] = vec![1.0, 1.6];
    let alt = atlas::LdChoice { name: "faster".into(), factors };
    let axes = vec![Axis::parse("tau_st=1:1:1", &sc).unwrap(), Axis::parse("J2=0.5:1.5:2", &sc).unwrap()];
    let at = atlas::compute(&sc, &AtlasSpec { compare: vec![alt], jobs: Some(1), ..AtlasSpec::grid(axes) }).unwrap();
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
    (sc.sim.rtol, sc.sim.atol) = (1e-4, 1e-5);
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
    let dir = TempDir::new("rrd");
    let rrd = dir.join("atlas.rrd");
    Pfclab::line("atlas scenarios/scenario1-tracking.toml --grid tau_st=0.5:1.5:5 --grid J2=0.5:1.5:3 --t-end 12")
        .words("--rtol 1e-3 --atol 1e-4 --save")
        .arg(&rrd)
        .ok();
    let r = pfclab::record::Rrd::open(&rrd).unwrap();
    let paths = r.entity_paths();
    for m in [
        "verdict",
        "omegaL_overshoot",
        "omegaL_settle",
        "omega0_rise",
        "omega0_overshoot",
        "k_final",
        "k_star_full",
        "pi_kp_hi",
    ] {
        assert!(
            paths.iter().any(|p| p.trim_start_matches('/') == format!("atlas/scenario/{m}/map")),
            "no map for {m}: {paths:?}"
        );
        assert_eq!(r.static_rows(&format!("atlas/scenario/{m}/map")), 1, "{m}");
    }
    assert_eq!(r.static_rows("atlas/scenario/margin/map"), 1);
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
    assert!(
        text.contains("Robustness atlas") && text.contains("worst points") && text.contains("stability map"),
        "{text}"
    );
    assert!(r.has_blueprint());
}

/// The case numbers the atlas maps print are those of scenarios/scenario3-robustness.toml.
#[test]
fn paper_case_table_matches_scenario3_file() {
    let sc = scenario("scenario3-robustness.toml");
    assert_eq!(sc.cases.len(), atlas::PAPER_CASES.len());
    for (k, c) in sc.cases.iter().enumerate() {
        let (t, j) = (c.tau_st.unwrap_or(1.0), c.j2.unwrap_or(1.0));
        let entry = atlas::PAPER_CASES
            .iter()
            .find(|e| e.0 == t && e.1 == j)
            .unwrap_or_else(|| panic!("case {} ({t}, {j}) not in the table", k + 1));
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

    let dir = TempDir::new("bad");
    let good = dir.join("good.jsonl");
    Pfclab::line(SMALL_ATLAS).words("--t-end 2 --out").arg(&good).ok();
    let text = std::fs::read_to_string(&good).unwrap();
    // a point moved outside the 2 × 1 grid, and a trailing blank line (which is fine)
    let bad = dir.join("bad.jsonl");
    assert!(text.contains("\"index\":1,\"grid\":[1,0]"), "{text}");
    std::fs::write(&bad, text.replacen("\"index\":1,\"grid\":[1,0]", "\"index\":7,\"grid\":[7,0]", 1) + "\n").unwrap();
    let merged = dir.join("m.jsonl");
    let merge = || Pfclab::new(["atlas", "merge"]).arg(&bad).arg("--out").arg(&merged);
    merge().fails(&["does not fit"]);
    // a `stable` column that contradicts the point's verdict
    let flipped = if text.contains("\"stable\":false") {
        text.replacen("\"stable\":false", "\"stable\":true", 1)
    } else {
        text.replacen("\"stable\":true", "\"stable\":false", 1)
    };
    assert_ne!(flipped, text, "{text}");
    std::fs::write(&bad, flipped).unwrap();
    merge().fails(&["contradicts verdict"]);
    std::fs::write(&bad, text.clone() + "\n\n").unwrap();
    merge().ok();
    assert_eq!(std::fs::read_to_string(&merged).unwrap(), text);
}

const GRID3: &str = "atlas scenarios/scenario1-tracking.toml --grid tau_st=0.5:1.5:3 --grid J2=0.8:1.2:2 \
    --grid beta=0.5:1.5:2 --n 30 --t-end 4 --rtol 1e-3 --atol 1e-4";

/// A 3-D grid in four shards (two of them from `--shard auto` with a Slurm array 0-3, whose
/// task IDs start at 0) merges to the unsharded output byte for byte; a merge without shard 2
/// names it and says how to re-run it.
#[test]
fn grid_3d_sharded_merged_equals_unsharded_and_merge_names_missing_shards() {
    let dir = TempDir::new("3d");
    let f = |n: &str| dir.file(n);
    let full = f("full.jsonl");
    let summary = Pfclab::line(GRID3).args(["--out", &full, "--quiet"]).ok();
    assert!(summary.contains("full grid over 3 axes, 12 points"), "{summary}");
    let pattern = f("part-{K}-of-{N}.jsonl");
    Pfclab::line(GRID3).args(["--shard", "1/4", "--out", &pattern]).ok();
    Pfclab::line(GRID3).args(["--shard", "3/4", "--out", &pattern]).ok();
    // SLURM_ARRAY_TASK_ID 1 of an array 0-3 is shard 2, ID 3 is shard 4
    for id in ["1", "3"] {
        Pfclab::line(GRID3)
            .args(["--shard", "auto", "--out", &pattern])
            .env("SLURM_ARRAY_TASK_ID", id)
            .env("SLURM_ARRAY_TASK_MIN", "0")
            .env("SLURM_ARRAY_TASK_MAX", "3")
            .env("SLURM_ARRAY_TASK_COUNT", "4")
            .ok();
    }
    let parts: Vec<String> = (1..=4).map(|k| f(&format!("part-{k}-of-4.jsonl"))).collect();
    for (k, p) in parts.iter().enumerate() {
        let a = atlas::read(Path::new(p)).unwrap();
        assert_eq!(a.shard, Some(Shard { k: k + 1, n: 4 }));
        let idx: Vec<usize> = a.designs[0].points.iter().map(|p| p.index).collect();
        assert_eq!(idx, (0..12).filter(|i| i % 4 == k).collect::<Vec<_>>(), "shard {}", k + 1);
    }
    let merged = f("merged.jsonl");
    Pfclab::new(["atlas", "merge", &parts[3], &parts[1], &parts[0], &parts[2], "--out", &merged]).ok();
    assert!(
        std::fs::read(&full).unwrap() == std::fs::read(&merged).unwrap(),
        "merged 3-D atlas differs from the unsharded one"
    );
    // the grid indices are row-major with the last axis fastest
    let a = atlas::read(Path::new(&full)).unwrap();
    let p7 = &a.designs[0].points[7];
    assert_eq!((p7.index, p7.grid.clone(), p7.factors.clone()), (7, vec![1, 1, 1], vec![1.0, 1.2, 1.5]));
    assert_eq!(p7.values, vec![515.0, 1500.0 * 1.2, 3000.0]);
    // without shard 2
    Pfclab::new(["atlas", "merge", &parts[0], &parts[2], &parts[3], "--out", &f("broken.jsonl")]).fails(&[
        "1 of 4 shards missing or incomplete: 2 (3 of 12 points missing (first: 1, 5, 9))",
        "--shard 2/4",
        "sbatch --array=2 --export=ALL,PFCLAB_SHARDS=4",
    ]);
    assert!(!Path::new(&f("broken.jsonl")).exists());
    // without shards 1 and 2
    Pfclab::new(["atlas", "merge", &parts[2], &parts[3], "--out", &f("broken.jsonl")])
        .fails(&["2 of 4 shards missing or incomplete: 1-2 "]);
}

/// `--shard auto` takes K = ID − MIN + 1 and N = COUNT from the Slurm array; outside Slurm,
/// or in an array whose IDs do not number the shards, it is an error that says so.
#[test]
fn shard_auto_from_slurm_environment() {
    let env = |v: &[(&str, &str)]| {
        let v: Vec<(String, String)> = v.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
        move |name: &str| v.iter().find(|(a, _)| a == name).map(|(_, b)| b.clone())
    };
    let id_count = |id: &str, min: Option<&str>, count: &str| {
        let mut v = vec![("SLURM_ARRAY_TASK_ID", id), ("SLURM_ARRAY_TASK_COUNT", count)];
        if let Some(m) = min {
            v.push(("SLURM_ARRAY_TASK_MIN", m));
        }
        Shard::from_slurm(env(&v))
    };
    assert_eq!(id_count("1", Some("1"), "16").unwrap(), Shard { k: 1, n: 16 });
    assert_eq!(id_count("16", Some("1"), "16").unwrap(), Shard { k: 16, n: 16 });
    assert_eq!(id_count("0", Some("0"), "16").unwrap(), Shard { k: 1, n: 16 });
    assert_eq!(id_count("20", Some("5"), "16").unwrap(), Shard { k: 16, n: 16 });
    assert_eq!(id_count("3", None, "8").unwrap(), Shard { k: 3, n: 8 });
    assert!(id_count("17", Some("1"), "16").unwrap_err().to_string().contains("outside the array"));
    assert!(id_count("x", Some("1"), "16").unwrap_err().to_string().contains("SLURM_ARRAY_TASK_ID=x"));
    // --array=3,7: two tasks, MIN 3, MAX 7
    let e = Shard::from_slurm(env(&[
        ("SLURM_ARRAY_TASK_ID", "7"),
        ("SLURM_ARRAY_TASK_MIN", "3"),
        ("SLURM_ARRAY_TASK_MAX", "7"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
    ]))
    .unwrap_err()
    .to_string();
    assert!(e.contains("not a contiguous array") && e.contains("--shard K/N"), "{e}");
    let e = Shard::from_slurm(env(&[])).unwrap_err().to_string();
    assert!(e.contains("not a task of a Slurm job array") && e.contains("--shard K/N"), "{e}");
    // the CLI outside Slurm
    Pfclab::line(GRID3)
        .args(["--shard", "auto", "--out", "/nonexistent/part.jsonl"])
        .fails(&["SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT are not set"]);
}

/// Sobol and Latin-hypercube designs: the same seed gives the same points, another seed
/// others; every factor lies in its range; and each parameter's N values fall one into each
/// of N equal strata (Latin hypercube by construction; the first 2^m points of a digitally
/// shifted Sobol sequence as a (0, m, 1)-net in every coordinate).
#[test]
fn sampled_designs_are_reproducible_stratified_and_in_range() {
    let sc = Scenario::paper();
    let axes: Vec<Axis> =
        ["tau_st=0.5:1.5", "J2=0.8:1.2", "beta=0.25:4", "J1=0.9:1.1", "tau_co=0.5:2", "gamma=0.5:1.5", "G=0.9:1.1"]
            .iter()
            .map(|s| Axis::parse_range(s, &sc).unwrap())
            .collect();
    for (method, n) in [("sobol", 64usize), ("lhs", 50)] {
        let s1 = Sampling::parse(&format!("{method}:{n}"), 7).unwrap();
        let s2 = Sampling::parse(&format!("{method}:{n}"), 8).unwrap();
        let a = atlas::design_points(&s1, &axes, |_| true).unwrap();
        let b = atlas::design_points(&s1, &axes, |_| true).unwrap();
        let c = atlas::design_points(&s2, &axes, |_| true).unwrap();
        assert_eq!(a, b, "{method}: same seed, other points");
        assert_eq!(a.len(), n);
        assert!(
            a.iter().zip(&c).filter(|(x, y)| x.factors != y.factors).count() > n / 2,
            "{method}: the seed does not change the design"
        );
        for (k, ax) in axes.iter().enumerate() {
            let mut strata: Vec<usize> = a
                .iter()
                .map(|p| {
                    let f = p.factors[k];
                    assert!(
                        f >= ax.from && f < ax.to,
                        "{method}: {} factor {f} outside {} … {}",
                        ax.name,
                        ax.from,
                        ax.to
                    );
                    ((f - ax.from) / (ax.to - ax.from) * n as f64).floor() as usize
                })
                .collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "{method}: {} is not one point per stratum", ax.name);
        }
        // a shard's points are the design's points with its indices
        let sh = Shard { k: 2, n: 3 };
        let part = atlas::design_points(&s1, &axes, |i| sh.owns(i)).unwrap();
        assert_eq!(part, a.iter().filter(|p| p.index % 3 == 1).cloned().collect::<Vec<_>>());
    }
}

/// A sampled atlas through the CLI: the header says the design, shards merge to the
/// unsharded bytes, the same seed reproduces the file.
#[test]
fn sampled_atlas_cli_shards_and_reproduces() {
    let dir = TempDir::new("lhs");
    let f = |n: &str| dir.file(n);
    let base = "atlas scenarios/scenario1-tracking.toml --sample lhs:5 --seed 11 --param tau_st=0.5:1.5 \
        --param J2=0.8:1.2 --param beta=0.5:1.5 --n 30 --t-end 4 --rtol 1e-3 --atol 1e-4 --quiet";
    let run = |extra: &[&str]| Pfclab::line(base).args(extra).ok();
    let summary = run(&["--out", &f("a.jsonl"), "--view", "J2,beta"]);
    assert!(summary.contains("Latin hypercube of 5 points (seed 11) over 3 parameters"), "{summary}");
    assert!(
        summary.contains("rows J2") && summary.contains("marginal over tau_st; sampled parameters in 10 bins"),
        "{summary}"
    );
    run(&["--out", &f("b.jsonl")]);
    run(&["--shard", "1/2", "--out", &f("p1.jsonl")]);
    run(&["--shard", "2/2", "--out", &f("p2.jsonl")]);
    let merge = || Pfclab::new(["atlas", "merge", &f("p2.jsonl"), &f("p1.jsonl"), "--out", &f("m.jsonl")]);
    merge().words("--view beta --bins 2").ok();
    let text = std::fs::read_to_string(f("a.jsonl")).unwrap();
    assert!(text.lines().next().unwrap().contains(r#""sampling":{"method":"lhs","points":5,"seed":11}"#));
    assert_eq!(text, std::fs::read_to_string(f("b.jsonl")).unwrap());
    assert_eq!(text, std::fs::read_to_string(f("m.jsonl")).unwrap());
    // a slice of a sampled design is an error that says what to use
    merge().words("--view-as slice").fails(&["use marginal"]);
}

fn synthetic_point(index: usize, grid: Vec<usize>, factors: Vec<f64>, verdict: Option<&str>) -> atlas::Point {
    atlas::Point {
        index,
        grid,
        values: factors.clone(),
        factors,
        linear: atlas::LinearVerdict {
            pi_stable: vec![],
            pi_stable_at_kp: true,
            k_star_full: None,
            rhp_zeros: Some(0),
            design_error: None,
            error: None,
        },
        sim: verdict.map(|v| atlas::SimVerdict {
            verdict: Verdict::from_word(v).expect("a verdict word"),
            margin: None,
            bounded: v != "diverged",
            stable: v == "stable",
            note: None,
            omega0_t_rise: None,
            omega0_t_settle: None,
            omega0_overshoot_pct: 0.0,
            omegal_t_rise: None,
            omegal_t_settle: None,
            omegal_overshoot_pct: 0.0,
            t_adapted: None,
            k_final: 1.0,
            steps: 1,
        }),
        sim_error: verdict.is_none().then(|| "failed".to_string()),
    }
}

/// The marginal tables and the views of a tiny 5 × 2 grid hold the shares counted by hand,
/// with the verdicts that occur in the data as columns, most frequent first.
#[test]
fn marginal_tables_and_views_count_the_points() {
    let sc = Scenario::paper();
    let axes = vec![Axis::parse("tau_st=0.5:1.5:5", &sc).unwrap(), Axis::parse("J2=1:2:2", &sc).unwrap()];
    // (i, j) → verdict: row i of tau_st, column j of J2
    let v = |i: usize, j: usize| match (i, j) {
        (0, 0) => Some("limit-cycle"),
        (0, 1) | (1, 1) => Some("diverged"),
        (4, 0) => None,
        _ => Some("stable"),
    };
    let f0 = axes[0].factors();
    let points: Vec<atlas::Point> = (0..10)
        .map(|n| synthetic_point(n, vec![n / 2, n % 2], vec![f0[n / 2], 1.0 + (n % 2) as f64], v(n / 2, n % 2)))
        .collect();
    let a = atlas::Atlas {
        scenario: "tiny".into(),
        sampling: Sampling::Grid,
        axes,
        total_points: 10,
        shard: None,
        scenario_toml: String::new(),
        designs: vec![atlas::DesignAtlas { name: "scenario".into(), ld_factors: vec![], points }],
    };
    let words = atlas::verdict_words(&a.designs[0].points);
    assert_eq!(
        words.iter().map(|w| w.word()).collect::<Vec<_>>(),
        ["stable", "diverged", "limit-cycle", "not-simulated"]
    );
    let d = &a.designs[0];
    // along tau_st with 2 bins: grid values {0,1,2} (×0.5 … ×1) and {3,4} (×1.25 … ×1.5)
    let m = atlas::marginal(&a, d, 0, 2, &words);
    assert_eq!(m.bins.len(), 2);
    assert_eq!((m.bins[0].lo, m.bins[0].hi, m.bins[0].points), (0.5, 1.0, 6));
    assert_eq!(m.bins[0].counts, vec![3, 2, 1, 0]);
    assert_eq!((m.bins[1].lo, m.bins[1].hi, m.bins[1].points), (1.25, 1.5, 4));
    assert_eq!(m.bins[1].counts, vec![3, 0, 0, 1]);
    assert_eq!(m.bins[0].share_pct(0), 50.0);
    assert_eq!(m.bins[1].share_pct(3), 25.0);
    // along J2, one bin per grid value: column 0 has 3 of 5 stable, column 1 has 3 of 5
    let m = atlas::marginal(&a, d, 1, 10, &words);
    assert_eq!(m.bins.iter().map(|b| b.counts.clone()).collect::<Vec<_>>(), vec![vec![3, 0, 1, 1], vec![3, 2, 0, 0]]);
    let text = atlas::summary_with_view(&a, &atlas::View::parse(&a, None, None, Some(2)).unwrap());
    assert!(text.contains("stable diverged limit-cycle not-simulated"), "{text}");
    assert!(text.contains("\nscenario                10    60.0     20.0        10.0          10.0"), "{text}");
    let row = format!("  {:<22} {:>7} {:>7} {:>8} {:>11} {:>13}\n", "×0.5–1", 6, "50.0", "33.3", "16.7", "0.0");
    assert!(text.contains(&row), "{row}\n{text}");
    // the slice map of (tau_st, J2): one character per point, the new word gets a letter
    assert!(text.contains("'L' limit-cycle"), "{text}");
    assert!(text.contains("     1.500 |!.|") && text.contains("     0.500 |LX|"), "{text}");
    // a 1-axis marginal view over J2: per tau_st value the tenths of its points stable
    let view = atlas::View::parse(&a, Some("tau_st"), Some("marginal"), None).unwrap();
    let g = atlas::view_grid(&a, d, &view);
    assert_eq!((g.nrows, g.ncols), (5, 1));
    assert_eq!(g.cell(0, 0), &[0, 1]);
    assert_eq!(g.what, "marginal over J2");
    let map = atlas::stability_map_view(&a, d, &view);
    assert!(
        map.contains("     0.500 |0|")
            && map.contains("     0.750 |5|")
            && map.contains("     1.000 |.|")
            && map.contains("     1.500 |5|"),
        "{map}"
    );
    let e = atlas::View::parse(&a, Some("tau_st,beta"), None, None).unwrap_err().to_string();
    assert!(e.contains("'beta' is not an axis of this atlas (tau_st, J2)"), "{e}");
}

/// A slice of a 3-D grid holds the third axis at its nominal grid value (factor 1), or at
/// its middle value when the grid does not hold 1.
#[test]
fn slice_holds_other_axes_at_nominal_or_middle() {
    let sc = Scenario::paper();
    let mk = |third: &str| {
        let axes = vec![
            Axis::parse("tau_st=0.5:1.5:2", &sc).unwrap(),
            Axis::parse("J2=0.5:1.5:2", &sc).unwrap(),
            Axis::parse(third, &sc).unwrap(),
        ];
        let counts: Vec<usize> = axes.iter().map(|a| a.count.unwrap()).collect();
        let total: usize = counts.iter().product();
        let points = (0..total)
            .map(|n| {
                let g = atlas::grid_indices(&counts, n);
                let f = g.iter().zip(&axes).map(|(&i, a)| a.factors()[i]).collect();
                synthetic_point(n, g, f, Some("stable"))
            })
            .collect();
        atlas::Atlas {
            scenario: "s".into(),
            sampling: Sampling::Grid,
            axes,
            total_points: total,
            shard: None,
            scenario_toml: String::new(),
            designs: vec![atlas::DesignAtlas { name: "scenario".into(), ld_factors: vec![], points }],
        }
    };
    let a = mk("beta=0.5:1.5:5");
    let g = atlas::view_grid(&a, &a.designs[0], &atlas::View::default_for(&a));
    assert_eq!(g.what, "slice at beta ×1 (nominal)");
    // beta index 2 of 5: point (i, j, 2) has index i·10 + j·5 + 2
    assert_eq!((g.cell(0, 0), g.cell(1, 1)), (&[2usize][..], &[17usize][..]));
    let a = mk("beta=2:3:4");
    let g = atlas::view_grid(&a, &a.designs[0], &atlas::View::default_for(&a));
    assert_eq!(g.what, "slice at beta ×2.667 (middle)");
    assert_eq!(g.cell(1, 0), &[10usize][..]);
}

/// A damaged part can claim any shard count N and a header of up to 10⁷ points: the merge
/// reports what is missing as ranges of shards and the first missing points, and returns
/// (a report that listed every shard of N and scanned every index would never return for
/// `"n": 10¹⁵`, an input the `atlas_parts` fuzz target makes); the merged file is not written.
#[test]
fn merge_report_of_a_huge_shard_count_or_grid_gives_ranges() {
    let dir = TempDir::new("huge-n");
    let seed = std::fs::read_to_string(Path::new(common::ROOT).join("tests/fuzz/seeds/atlas_parts/one")).unwrap();
    let out = dir.join("out.jsonl");
    let merge_error = |name: &str, text: String| {
        let (part, out) = (dir.join(name), out.clone());
        std::fs::write(&part, text).unwrap();
        common::within(&format!("merging {name}"), Duration::from_secs(60), move || {
            atlas::merge_files(&[part], &out).unwrap_err().to_string()
        })
    };
    let err =
        merge_error("n.jsonl", seed.replace(r#"{"shard":{"k":1,"n":2}}"#, r#"{"shard":{"k":1,"n":1000000000000000}}"#));
    assert!(err.contains("999999999999999 of 1000000000000000 shards missing or incomplete: 2-1000000000000000 (2 of 4 points missing (first: 1, 3))"), "{err}");
    // a 1000 × 1000 grid (10⁶ points) of which the part holds two
    let big = seed
        .replace(r#""count":2,"nominal":1500.0"#, r#""count":1000,"nominal":1500.0"#)
        .replace(r#""count":2,"nominal":515.0"#, r#""count":1000,"nominal":515.0"#)
        .replace(r#""total_points":4"#, r#""total_points":1000000"#);
    let err = merge_error("big.jsonl", big.replace(r#""index":2,"grid":[1,0]"#, r#""index":1000,"grid":[1,0]"#));
    assert!(
        err.contains(
            "2 of 2 shards missing or incomplete: 1-2 (999998 of 1000000 points missing (first: 1, 2, 3, 4, 5))"
        ),
        "{err}"
    );
    assert_eq!(common::entries(&dir), ["big.jsonl", "n.jsonl"], "a failed merge writes nothing");
}

/// `--out F` journals the finished points: killed with SIGKILL at moments spread over the
/// run, `--resume` each time goes on, and the last run writes the file of an uninterrupted
/// run byte for byte, and removes the journal.
#[test]
fn a_killed_atlas_resumes_to_the_uninterrupted_file() {
    const STUDY: &str = "atlas scenarios/paper.toml --grid J2=0.5:1.5:8 --grid tau_st=0.5:1.5:5 \
                         --t-end 30 --rtol 1e-4 --atol 1e-5 --jobs 2 --quiet";
    let d = TempDir::new("atlas-resume");
    let full = d.join("full.jsonl");
    Pfclab::line(STUDY).arg("--out").arg(&full).ok();
    let out = d.join("r.jsonl");
    let journal = d.join("r.jsonl.journal");
    let mut kills = 0;
    for ms in [40, 300, 90, 600, 200, 900, 450] {
        let mut child = Pfclab::line(STUDY).arg("--out").arg(&out).arg("--resume").spawn();
        std::thread::sleep(std::time::Duration::from_millis(ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
        if out.exists() && !journal.exists() {
            break;
        }
    }
    assert!(kills >= 2, "the study finished before it could be killed twice: make it longer");
    // a journal is left, and without --resume it is not overwritten
    if journal.exists() {
        Pfclab::line(STUDY).arg("--out").arg(&out).fails(&["r.jsonl.journal", "add --resume"]);
    }
    Pfclab::line(STUDY).arg("--out").arg(&out).arg("--resume").ok();
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&full).unwrap());
    assert!(!journal.exists());
    assert_eq!(entries(&d), vec!["full.jsonl", "r.jsonl"]);
}
