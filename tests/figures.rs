//! `pfclab figures`: the files are written, are real pictures, and the captions
//! carry pfclab's numbers beside the paper's.

mod common;

use common::TempDir;
use pfclab::figures;
use pfclab::scenario::bundled;
use std::path::Path;

#[test]
fn figures_are_written_with_the_library_numbers() {
    let paper = bundled::resolve(Path::new("paper")).unwrap().0;
    let pi = bundled::resolve(Path::new("pi-kp405")).unwrap().0;
    let dir = TempDir::new("write-all");
    let out = dir.join("figures");
    let files = figures::write_all(&[(paper, "paper".into()), (pi, "pi-kp405".into())], &out).unwrap();
    // the analysis figures (2, 4, 8, 9) of the first scenario, the PI run (Fig. 5) of the second
    for stem in ["fig02", "fig04", "fig08", "fig09", "fig05"] {
        for ext in ["svg", "png"] {
            assert!(
                files.iter().any(
                    |f| f.file_name().unwrap().to_string_lossy().starts_with(stem) && f.extension().unwrap() == ext
                ),
                "{stem}.{ext} missing: {files:?}"
            );
        }
    }
    for f in files.iter().filter(|f| f.extension().unwrap() == "png") {
        let img = image::open(f).unwrap_or_else(|e| panic!("{}: {e}", f.display())).to_rgb8();
        assert!(img.width() >= 600 && img.height() >= 400, "{}: {}×{}", f.display(), img.width(), img.height());
        // a picture, not a blank page: many distinct colours
        let mut colours: Vec<[u8; 3]> = img.pixels().step_by(7).map(|p| p.0).collect();
        colours.sort();
        colours.dedup();
        assert!(colours.len() > 20, "{}: only {} colours", f.display(), colours.len());
    }
    let svg = std::fs::read_to_string(
        files.iter().find(|f| f.to_string_lossy().contains("fig04") && f.extension().unwrap() == "svg").unwrap(),
    )
    .unwrap();
    assert!(svg.contains("Re s [1/s]") && svg.contains("Im s [1/s]"), "axis labels in the SVG");
    // the caption of Fig. 4 gives the PI interval of the README (115.7 … 1342 at 3 digits)
    // beside the paper's 90 … 1500
    let md = std::fs::read_to_string(out.join("figures.md")).unwrap();
    let fig4 = md.lines().find(|l| l.contains("Fig. 4 of the paper")).expect("Fig. 4 caption");
    assert!(fig4.contains("116 … 1.34e3") && fig4.contains("[paper: 90 … 1500]"), "{fig4}");
}

/// Figs. 15 and 16 count the stable cases from the verdicts themselves: the gain-floor remedy
/// (`robust-full-order`, fifteen cases, each `stable` by its own verdict) is drawn as
/// fifteen of fifteen stable, with one "stable" legend entry among the variations of Fig. 15,
/// and the paper's design (scenario 3) as none of nine, with a "not stable" entry.
#[test]
fn the_cases_figures_count_stable_verdicts() {
    for (name, want, legend, absent) in [
        ("robust-full-order", "15 of 15 cases stable", "stable", "not stable"),
        ("scenario3-robustness", "0 of 9 cases stable", "not stable", "stable"),
    ] {
        let sc = bundled::resolve(Path::new(name)).unwrap().0;
        let runs = pfclab::sim::run_scenario(&sc).unwrap();
        let stable = runs.iter().filter(|r| r.stability.verdict == pfclab::sim::verdict::Verdict::Stable).count();
        let figs = figures::run_figures(&sc, &runs).unwrap();
        let fig16 = figs.iter().find(|f| f.file.starts_with("fig16")).expect("Fig. 16");
        assert!(fig16.caption.contains(want), "{name}: {}", fig16.caption);
        assert!(want.starts_with(&format!("{stable} of")), "{name}: {stable} stable verdicts, caption says {want}");
        let fig15 = figs.iter().find(|f| f.file.starts_with("fig15")).expect("Fig. 15");
        let names: Vec<&str> = fig15.panels[0].series.iter().map(|s| s.name.as_str()).collect();
        // one legend entry per kind of case, however many cases share it
        assert_eq!(names.iter().filter(|&&n| n == legend).count(), 1, "{name}: Fig. 15 legend {names:?}");
        assert!(!names.contains(&absent), "{name}: Fig. 15 legend {names:?}");
        assert!(fig15.caption.contains(&format!("({stable} of {} stable)", runs.len())), "{}", fig15.caption);
    }
}
