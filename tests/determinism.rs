//! Deterministic output: the same inputs give byte-identical JSON (with
//! `--no-timing`, which leaves the wall times out) and CSV, and .rrd files with the same
//! decoded content apart from ids and wall-clock times.

mod common;

use common::{succeeded, Pfclab, TempDir};
/// The standard output, byte for byte, of `pfclab` run as `p` says (which must succeed).
fn stdout_bytes(p: Pfclab) -> Vec<u8> {
    let out = p.run();
    succeeded(&out);
    out.stdout
}

#[test]
fn run_json_and_csv_are_byte_identical() {
    // scenario 2: noise (seeded) and the full controller, both cases of nondeterminism if any
    let dir = TempDir::new("run");
    let (c1, c2) = (dir.join("a.csv"), dir.join("b.csv"));
    let run = |csv| {
        let args = ["run", "scenarios/scenario2-noise.toml", "--json", "--no-timing", "--t-end", "8", "--n", "30"];
        stdout_bytes(Pfclab::new(args).arg("--csv").arg(csv))
    };
    let (j1, j2) = (run(&c1), run(&c2));
    assert_eq!(j1, j2, "JSON differs between two runs");
    assert!(!String::from_utf8_lossy(&j1).contains("wall_ms"), "--no-timing leaves wall times out");
    let v: serde_json::Value = serde_json::from_slice(&j1).unwrap();
    assert!(v["cases"][0]["k_final"].as_f64().unwrap() > 1.0, "{v}");
    let (b1, b2) = (std::fs::read(&c1).unwrap(), std::fs::read(&c2).unwrap());
    assert!(b1.len() > 10_000);
    assert_eq!(b1, b2, "CSV differs between two runs");
}

#[test]
fn analyze_json_is_byte_identical() {
    let args = ["analyze", "scenarios/paper.toml", "--json", "--no-timing", "--n", "20"];
    let (o1, o2) = (stdout_bytes(Pfclab::new(args)), stdout_bytes(Pfclab::new(args)));
    assert_eq!(o1, o2, "analyze JSON differs between two runs");
    let v: serde_json::Value = serde_json::from_slice(&o1).unwrap();
    assert!(v.get("timing_ms").is_none());
    // without --no-timing the timings are there
    let v3 = Pfclab::new(["analyze", "scenarios/paper.toml", "--json", "--n", "20"]).json();
    assert!(v3["timing_ms"]["core"].is_f64());
}

#[cfg(feature = "rerun")]
#[test]
fn recordings_have_the_same_content() {
    let dir = TempDir::new("rrd");
    let (r1, r2) = (dir.join("a.rrd"), dir.join("b.rrd"));
    for r in [&r1, &r2] {
        Pfclab::new(["run", "scenarios/scenario2-noise.toml", "--t-end", "3", "--n", "12", "--save"]).arg(r).ok();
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
