//! Replays the committed fuzz corpus (`tests/fuzz/corpus/<target>/`) through the same
//! functions the cargo-fuzz targets call (`tests/fuzz/src/lib.rs`), on the stable toolchain:
//! every input must return (an error is fine; a panic fails the test).

#[path = "fuzz/src/lib.rs"]
#[allow(dead_code)]
mod targets;

use std::path::Path;

fn replay(target: &str, f: fn(&[u8])) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "empty corpus {}", dir.display());
    for p in &files {
        let data = std::fs::read(p).unwrap();
        let r = std::panic::catch_unwind(|| f(&data));
        assert!(r.is_ok(), "{target}: {} panicked", p.display());
    }
    eprintln!("{target}: {} inputs replayed", files.len());
}

#[test]
fn scenario_corpus() {
    replay("scenario", targets::scenario);
}

#[test]
fn atlas_spec_corpus() {
    replay("atlas_spec", targets::atlas_spec);
}

#[test]
fn atlas_parts_corpus() {
    replay("atlas_parts", targets::atlas_parts);
}

#[test]
fn analyze_corpus() {
    replay("analyze", targets::analyze);
}
