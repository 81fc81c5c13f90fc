//! Replays the committed fuzz corpus (`tests/fuzz/corpus/<target>/`) through the same
//! functions the cargo-fuzz targets call (`tests/fuzz/src/lib.rs`), on the stable toolchain:
//! every input must return (an error is fine; a panic fails the test).

mod common;

#[path = "fuzz/src/lib.rs"]
#[allow(dead_code)]
mod targets;

use std::path::Path;

fn replay(target: &str, f: fn(&[u8])) {
    let dir = Path::new(common::ROOT).join("tests/fuzz/corpus").join(target);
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

/// One test per fuzz target: `test name: target`, replaying `tests/fuzz/corpus/<target>/`.
macro_rules! corpus_tests {
    ($($test:ident: $target:ident),* $(,)?) => {
        $(
            #[test]
            fn $test() {
                replay(stringify!($target), targets::$target);
            }
        )*
    };
}

corpus_tests! {
    scenario_corpus: scenario,
    atlas_spec_corpus: atlas_spec,
    atlas_parts_corpus: atlas_parts,
    analyze_corpus: analyze,
}
