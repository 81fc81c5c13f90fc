//! The fuzzed functions, one per target; `tests/fuzz_corpus.rs` of pfclab replays the
//! committed corpus through the same functions (`#[path]`-included, stable toolchain).
//! Each target is thin: one library call per input, so it follows the library's API.

use pfclab::scenario::Scenario;
use std::path::PathBuf;

/// Scenario parser + validator; an accepted scenario must round-trip through `to_toml`
/// and must have a finite analysis cost estimate.
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(sc) = Scenario::from_toml_str(text, "fuzz.toml") {
        assert!(sc.analysis_cost().total_s().is_finite(), "cost of an accepted scenario");
        let _ = sc.check_analysis_budget();
        let back = sc.to_toml().and_then(|t| Scenario::from_toml_str(&t, "fuzz.toml"));
        assert_eq!(back.as_ref().ok(), Some(&sc), "to_toml round trip: {back:?}");
    }
}

/// Atlas grid spec (first line, against the paper's scenario) and shard spec (the rest).
pub fn atlas_spec(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let (grid, shard) = text.split_once('\n').unwrap_or((text, ""));
    let _ = pfclab::atlas::Axis::parse(grid, &Scenario::paper());
    let _ = pfclab::atlas::Shard::parse(shard);
}

/// A per-process scratch file, on tmpfs (/dev/shm) when there is one: on an ext4 disk,
/// rewriting the parts (ext4 flushes a truncated and rewritten file on close) and a
/// successful merge's `fsync` (`fsio::write_atomic`) cost a fraction of a millisecond each,
/// which would bound this target's executions per second; on tmpfs both cost microseconds.
fn scratch(name: &str) -> PathBuf {
    let shm = std::path::Path::new("/dev/shm");
    let base = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    let d = base.join(format!("pfclab-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    d.join(name)
}

/// Atlas part reader and merge: the input is one or two parts separated by a NUL byte.
pub fn atlas_parts(data: &[u8]) {
    let mut parts = data.splitn(2, |&b| b == 0);
    let mut paths = Vec::new();
    for (i, p) in parts.by_ref().enumerate() {
        let path = scratch(&format!("part{i}.jsonl"));
        if std::fs::write(&path, p).is_err() {
            return;
        }
        paths.push(path);
    }
    let _ = pfclab::atlas::read(&paths[0]);
    let _ = pfclab::atlas::merge_files(&paths, &scratch("merged.jsonl"));
}

/// The whole `pfclab analyze` pipeline (analysis, JSON and text report) on small problems:
/// the scenario is shrunk to n ≤ 8, ≤ 5 sweep points and ≤ 2 locus points per decade over at
/// most 6 decades, so one input costs milliseconds.
pub fn analyze(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(mut sc) = Scenario::from_toml_str(text, "fuzz.toml") else { return };
    sc.plant.n = sc.plant.n.clamp(2, 8);
    sc.analysis.sweep_points = sc.analysis.sweep_points.clamp(2, 5);
    sc.analysis.locus_points_per_decade = sc.analysis.locus_points_per_decade.clamp(1, 2);
    for r in [&mut sc.analysis.kp_range, &mut sc.analysis.k_range] {
        r[1] = r[1].min(r[0] * 1e6);
    }
    sc.design.reduced_order = sc.design.reduced_order.min(2 * sc.plant.n);
    if let Ok(a) = pfclab::analysis::analyze(&sc) {
        let _ = pfclab::report::analysis_json(&sc, &a).to_string();
        let _ = pfclab::report::analysis_text(&sc, &a);
    }
}
