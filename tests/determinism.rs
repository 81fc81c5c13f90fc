//! Deterministic output: the same inputs give byte-identical JSON (with
//! `--no-timing`, which leaves the wall times out) and CSV, and .rrd files with the same
//! decoded content apart from ids and wall-clock times.

use std::path::PathBuf;
use std::process::{Command, Output};

fn pfclab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfclab")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pfclab-det-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn ok(o: &Output) -> &[u8] {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    &o.stdout
}

#[test]
fn run_json_and_csv_are_byte_identical() {
    // scenario 2: noise (seeded) and the full controller, both cases of nondeterminism if any
    let (c1, c2) = (tmp("a.csv"), tmp("b.csv"));
    let args = |c: &PathBuf| {
        vec![
            "run".to_string(),
            "scenarios/scenario2-noise.toml".into(),
            "--json".into(),
            "--no-timing".into(),
            "--t-end".into(),
            "8".into(),
            "--n".into(),
            "30".into(),
            "--csv".into(),
            c.display().to_string(),
        ]
    };
    let a1: Vec<String> = args(&c1);
    let a2: Vec<String> = args(&c2);
    let o1 = pfclab(&a1.iter().map(String::as_str).collect::<Vec<_>>());
    let o2 = pfclab(&a2.iter().map(String::as_str).collect::<Vec<_>>());
    let (j1, j2) = (ok(&o1), ok(&o2));
    assert_eq!(j1, j2, "JSON differs between two runs");
    let text = String::from_utf8_lossy(j1);
    assert!(!text.contains("wall_ms"), "--no-timing leaves wall times out");
    let v: serde_json::Value = serde_json::from_slice(j1).unwrap();
    assert!(v["cases"][0]["k_final"].as_f64().unwrap() > 1.0, "{v}");
    let (b1, b2) = (std::fs::read(&c1).unwrap(), std::fs::read(&c2).unwrap());
    assert!(b1.len() > 10_000);
    assert_eq!(b1, b2, "CSV differs between two runs");
}

#[test]
fn analyze_json_is_byte_identical() {
    let args = ["analyze", "scenarios/paper.toml", "--json", "--no-timing", "--n", "20"];
    let (o1, o2) = (pfclab(&args), pfclab(&args));
    assert_eq!(ok(&o1), ok(&o2), "analyze JSON differs between two runs");
    let v: serde_json::Value = serde_json::from_slice(&o1.stdout).unwrap();
    assert!(v.get("timing_ms").is_none());
    // without --no-timing the timings are there
    let o3 = pfclab(&["analyze", "scenarios/paper.toml", "--json", "--n", "20"]);
    let v3: serde_json::Value = serde_json::from_slice(ok(&o3)).unwrap();
    assert!(v3["timing_ms"]["core"].is_f64());
}

#[cfg(feature = "rerun")]
#[test]
fn recordings_have_the_same_content() {
    let (r1, r2) = (tmp("a.rrd"), tmp("b.rrd"));
    for r in [&r1, &r2] {
        let o = pfclab(&[
            "run",
            "scenarios/scenario2-noise.toml",
            "--t-end",
            "3",
            "--n",
            "12",
            "--save",
            r.to_str().unwrap(),
        ]);
        ok(&o);
    }
    let (a, b) = (pfclab::record::Rrd::open(&r1).unwrap(), pfclab::record::Rrd::open(&r2).unwrap());
    let (ca, cb) = (a.content(), b.content());
    assert!(
        ca.keys().any(|k| k.starts_with("cases/scenario2-noise/signals/omega_0 ")),
        "{:?}",
        ca.keys().collect::<Vec<_>>()
    );
    assert!(ca.values().map(Vec::len).sum::<usize>() > 1000);
    assert_eq!(ca.keys().collect::<Vec<_>>(), cb.keys().collect::<Vec<_>>());
    // the report's `integration:` line holds the wall time of the run: compared without it
    let no_wall = |v: &Vec<String>| -> Vec<String> {
        v.iter()
            .map(|r| r.split("\\n").filter(|l| !l.starts_with("integration:")).collect::<Vec<_>>().join("\\n"))
            .collect()
    };
    for (k, v) in &ca {
        if k.starts_with("report ") {
            assert_eq!(no_wall(v), no_wall(&cb[k]), "{k} differs between two recordings");
        } else {
            assert_eq!(Some(v), cb.get(k), "{k} differs between two recordings");
        }
    }
}
