//! Bundles every `scenarios/*.toml` into the binary: writes `$OUT_DIR/bundled_scenarios.rs`
//! with one `(name, text)` pair per file (name = file stem), sorted by name, for
//! `src/scenario/bundled.rs`. A file added to `scenarios/` is picked up by the next build.

use std::fmt::Write;
use std::path::PathBuf;

fn main() {
    let dir =
        PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR")).join("scenarios");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "toml"))
            .collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    let mut s = String::from("/// The bundled scenario files: (name = file stem, TOML text), sorted by name.\npub static BUNDLED: &[(&str, &str)] = &[\n");
    for f in &files {
        let stem = f.file_stem().map(|x| x.to_string_lossy().into_owned()).unwrap_or_default();
        println!("cargo:rerun-if-changed={}", f.display());
        let _ = writeln!(s, "    ({stem:?}, include_str!({:?})),", f.display().to_string());
    }
    s.push_str("];\n");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join("bundled_scenarios.rs");
    std::fs::write(&out, s).expect("cannot write bundled_scenarios.rs");
}
