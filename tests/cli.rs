//! The CLI as a user runs it.

mod common;

use common::{repo_scenarios, Pfclab, TempDir};
#[test]
fn analyze_json_has_every_key() {
    let v = Pfclab::new(["analyze", "scenarios/paper.toml", "--json"]).json();
    for k in ["n", "kfr", "relative_degree", "poles", "zeros", "zero_crossing_kfr", "real_pole_crossing_kfr"] {
        assert!(!v[k].is_null(), "missing {k}");
    }
    for k in ["num", "den", "poles", "zeros"] {
        assert!(v["reduced"][k].is_array(), "reduced.{k}");
    }
    for k in ["num", "den", "gain", "poles", "zeros"] {
        assert!(!v["pfc"][k].is_null(), "pfc.{k}");
    }
    for k in ["hf_gain", "zeros_reduced", "zeros_full", "aspr_reduced", "aspr_full"] {
        assert!(!v["augmented"][k].is_null(), "augmented.{k}");
    }
    assert_eq!(v["thresholds"]["pi_kp_stable"].as_array().unwrap().len(), 2);
    assert!(v["thresholds"]["k_star_reduced"].is_f64() && v["thresholds"]["k_star_full"].is_f64());
    assert_eq!(v["n"], 100);
    assert_eq!(v["relative_degree"], 1);
    assert_eq!(v["poles"].as_array().unwrap().len(), 201);
    assert_eq!(v["zeros"].as_array().unwrap().len(), 200);
    // Bode data of the full and the reduced model on one grid (Fig. 8); at low frequency
    // the reduced model follows the full one
    let b = &v["bode"];
    let nw = b["omega"].as_array().unwrap().len();
    assert!(nw > 100 && b["reduced_mag_db"].as_array().unwrap().len() == nw);
    let (f0, r0) = (b["full_mag_db"][0].as_f64().unwrap(), b["reduced_mag_db"][0].as_f64().unwrap());
    assert!((f0 - r0).abs() < 1.0, "{f0} vs {r0} dB at the lowest frequency");
    // polynomials highest power first: the PFC denominator is monic
    assert_eq!(v["pfc"]["den"][0], 1.0);
}

#[test]
fn analyze_text_shows_paper_table_and_overrides_work() {
    let s = Pfclab::new(["analyze", "scenarios/paper.toml", "--kfr", "-50", "--n", "40"]).ok();
    assert!(s.contains("paper vs pfclab"), "{s}");
    assert!(s.contains("k_fr = -50"), "{s}");
    assert!(s.contains("n = 40"), "{s}");
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let dir = TempDir::new("bad");
    let f = dir.join("bad.toml");
    for (text, says) in [("[plant]\nJ2 = 0\n", "plant.J2"), ("[design]\nbogus = 1\n", "bogus")] {
        std::fs::write(&f, text).unwrap();
        Pfclab::new(["analyze"]).arg(&f).fails(&[says]);
    }
    Pfclab::new(["analyze", "--n", "1"]).fails(&["plant.n"]);
    Pfclab::new(["analyze", "does-not-exist.toml"]).fails(&["does-not-exist.toml"]);
}

#[test]
fn run_json_and_csv() {
    let dir = TempDir::new("run");
    let csv = dir.join("s1.csv");
    let v =
        Pfclab::new(["run", "scenarios/scenario1-tracking.toml", "--json", "--t-end", "40", "--csv"]).arg(&csv).json();
    assert_eq!(v["scenario"], "scenario1-tracking");
    let c = &v["cases"][0];
    for k in ["name", "stable", "k_final", "t_adapted", "metrics", "final"] {
        assert!(!c[k].is_null(), "{k}");
    }
    assert!(c["metrics"]["omega0"]["t_rise"].is_f64() && c["metrics"]["omegaL"]["overshoot_pct"].is_f64());
    assert!(v["steps"].as_u64().unwrap() > 100 && v["rhs_evals"].as_u64().unwrap() > 100 && v["wall_ms"].is_f64());
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "case,t,r,yr,omega0,omegaL,ytilde,e,u,k");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4001); // 40 s at 10 ms, both ends
    assert!(rows.iter().all(|r| !r.contains("NaN") && r.split(',').count() == 10));
}

#[test]
fn run_all_prints_the_summary() {
    // the scenarios' own t_end: a shorter one would put scenario1-disturbance's pulses
    // (60 s, 90 s) after the end of the run, which is an error
    let s = Pfclab::new(["run", "--all"]).ok();
    // the paper's runs (the set of `pfclab figures`) and the last case of scenario 3
    for name in pfclab::figures::PAPER_SET.into_iter().chain(["case 9"]) {
        assert!(s.contains(name), "{name} missing:\n{s}");
    }
}

/// `pfclab ARGS` run from `dir`, a fresh folder outside the repository (no `scenarios/` there).
fn pfclab_in(dir: &TempDir, args: &[&str]) -> Pfclab {
    Pfclab::new(args).dir(dir)
}

fn description(text: &str) -> String {
    let t: toml::Table = toml::from_str(text).unwrap();
    t["description"].as_str().unwrap().to_string()
}

#[test]
fn scenarios_lists_and_shows_the_bundled_files_from_anywhere() {
    let d = TempDir::new("list");
    let s = pfclab_in(&d, &["scenarios"]).ok();
    let files = repo_scenarios();
    assert!(files.len() >= 8);
    // one line per file of the folder: its name and its description, nothing marked local
    let listed: Vec<&str> = s.lines().take_while(|l| !l.is_empty()).collect();
    assert_eq!(listed.len(), files.len(), "{s}");
    for ((name, text), line) in files.iter().zip(&listed) {
        assert!(
            line.starts_with(name.as_str()) && line.contains(&description(text)) && !line.contains("local"),
            "{line}"
        );
    }
    // show prints the file byte for byte, with or without .toml
    for (name, text) in &files {
        assert_eq!(pfclab_in(&d, &["scenarios", "show", name]).ok(), *text, "{name}");
    }
    let shown = pfclab_in(&d, &["scenarios", "show", "pi-kp405.toml"]).ok();
    assert_eq!(shown, files.iter().find(|f| f.0 == "pi-kp405").unwrap().1);
}

#[test]
fn a_bundled_name_runs_like_the_file() {
    let d = TempDir::new("run-outside");
    let opts = ["--json", "--t-end", "35", "--n", "20", "--rtol", "1e-4", "--atol", "1e-5"];
    let a = pfclab_in(&d, &["run", "scenario1-tracking"]).args(opts).json();
    let b = Pfclab::new(["run"]).arg(common::scenario_path("scenario1-tracking.toml")).args(opts).dir(&d).json();
    assert_eq!(a["scenario"], "scenario1-tracking");
    // the same scenario, so the same deterministic run: the adapted gain agrees to the bit
    let k = a["cases"][0]["k_final"].as_f64().unwrap();
    assert!(k > 1e3, "k_final = {k}");
    assert_eq!(k, b["cases"][0]["k_final"].as_f64().unwrap());
    assert_eq!(a["steps"], b["steps"]);
}

#[test]
fn an_unknown_scenario_name_lists_the_bundled_ones() {
    let d = TempDir::new("unknown");
    let names: Vec<String> = repo_scenarios().into_iter().map(|f| f.0).collect();
    let says: Vec<&str> = std::iter::once("scenario9-nonsense").chain(names.iter().map(String::as_str)).collect();
    for cmd in [
        &["run", "scenario9-nonsense"][..],
        &["analyze", "scenario9-nonsense"],
        &["scenarios", "show", "scenario9-nonsense"],
    ] {
        pfclab_in(&d, cmd).fails(&says);
    }
}

#[test]
fn a_local_scenarios_folder_joins_and_overrides_the_bundled_set() {
    let d = TempDir::new("local");
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    std::fs::write(
        d.join("scenarios/pi-kp405.toml"),
        "description = \"my PI copy\"\n[controller]\ntype = \"pi\"\nkp = 300.0\n[reference]\nsteps = [[0.0, 2.0]]\n",
    )
    .unwrap();
    std::fs::write(d.join("scenarios/zz-mine.toml"), "description = \"my own\"\n[controller]\ntype = \"none\"\n")
        .unwrap();
    let s = pfclab_in(&d, &["scenarios"]).ok();
    let line = |n: &str| s.lines().find(|l| l.starts_with(n)).unwrap_or_else(|| panic!("{n} missing: {s}")).to_string();
    assert!(line("pi-kp405").contains("my PI copy") && line("pi-kp405").contains("overrides the bundled one"), "{s}");
    assert!(line("zz-mine").contains("my own") && line("zz-mine").contains("local file"), "{s}");
    assert!(!line("pi-kp2e5").contains("local"), "{s}");
    assert_eq!(s.lines().take_while(|l| !l.is_empty()).count(), repo_scenarios().len() + 1);
    // in this folder the name means the local file: k_P = 300
    let v = pfclab_in(&d, &["run", "pi-kp405", "--json", "--t-end", "2", "--n", "10"]).json();
    assert_eq!(v["cases"][0]["k_final"].as_f64(), Some(300.0));
    // --all: every bundled scenario once (the local copy in place of the bundled one) plus the new one
    // (t_end past every scenario's last disturbance and measurement start: shorter is an error)
    let out =
        pfclab_in(&d, &["run", "--all", "--json", "--t-end", "100", "--n", "10", "--rtol", "1e-3", "--atol", "1e-4"])
            .ok();
    let names: Vec<String> = serde_json::Deserializer::from_str(&out)
        .into_iter::<serde_json::Value>()
        .map(|v| v.unwrap()["scenario"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(names.len(), repo_scenarios().len() + 1, "{names:?}");
    assert!(names.contains(&"zz-mine".to_string()) && names.iter().filter(|n| *n == "pi-kp405").count() == 1);
}

#[test]
fn table2_brackets_only_for_scenario3() {
    let d = TempDir::new("table2");
    let run = |name: &str| {
        pfclab_in(&d, &["run", name, "--t-end", "35", "--n", "20", "--rtol", "1e-4", "--atol", "1e-5"]).ok()
    };
    let s3 = run("scenario3-robustness");
    let case =
        |s: &str, n: &str| s.lines().find(|l| l.starts_with(n)).unwrap_or_else(|| panic!("{n}: {s}")).to_string();
    // Table 2 of the paper by case number: case 1 rise 9.27 s, case 9 overshoot 18.52 %
    assert!(case(&s3, "case 1 ").contains("[9.27]") && case(&s3, "case 9 ").contains("[18.52]"), "{s3}");
    assert!(s3.contains("paper Table 2") && s3.contains("paper §5.1"), "{s3}");
    // scenario 1: the §5.1 line, no Table 2; the derived-damping variant: neither
    let s1 = run("scenario1-tracking");
    assert!(
        !case(&s1, "scenario1-tracking").contains('[') && !s1.contains("Table 2") && s1.contains("paper §5.1"),
        "{s1}"
    );
    let sd = run("derived-damping");
    assert!(
        !case(&sd, "derived-damping").contains('[') && !sd.contains("paper §5.1") && !sd.contains("Table 2"),
        "{sd}"
    );
}
