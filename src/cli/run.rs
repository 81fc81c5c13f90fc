//! `pfclab run`: the nonlinear closed loop of one or more scenarios, with the measures and
//! verdicts as a report, JSON, CSV or recordings.

use super::common::{self, Overrides, SinkArgs};
use pfclab::{report, Error, Result};
use std::path::PathBuf;

/// The arguments of `pfclab run`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenarios: bundled names (`pfclab scenarios`) or TOML files.
    scenario: Vec<PathBuf>,
    /// Run every scenario (the bundled ones and the files of ./scenarios/) and print one
    /// summary table.
    #[arg(long)]
    all: bool,
    /// Print one JSON object per scenario.
    #[arg(long)]
    json: bool,
    /// Write the sampled signals to this CSV file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Leave the wall times out (JSON `wall_ms`, the text's `integration:` line), so that
    /// the same inputs give byte-identical output.
    #[arg(long)]
    no_timing: bool,
    #[command(flatten)]
    ov: Overrides,
    #[command(flatten)]
    rec: SinkArgs,
}

/// Simulates every scenario asked for, prints and records each as it is done.
pub fn run(a: Args) -> Result<()> {
    #[cfg(feature = "rerun")]
    let sink = a.rec.sink()?;
    #[cfg(not(feature = "rerun"))]
    a.rec.refuse()?;
    let files = common::origins(&a.scenario, a.all)?;
    if files.is_empty() {
        return Err(Error::Usage("give a scenario (a name from `pfclab scenarios`, or a file) or --all".into()));
    }
    let mut runs = Vec::new();
    for f in &files {
        let mut sc = f.load()?;
        a.ov.apply(&mut sc);
        sc.validate()?;
        let cases = pfclab::sim::run_scenario(&sc)?;
        if a.json {
            let mut v = report::run_json(&sc, &cases);
            if a.no_timing {
                report::strip_timing(&mut v);
            }
            println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        } else if !a.all {
            let text = report::run_text(&sc, &cases);
            print!("{}", if a.no_timing { report::drop_timing_lines(&text) } else { text });
        }
        #[cfg(feature = "rerun")]
        if let Some(s) = &sink {
            let s = s.for_scenario(&sc.name, files.len() > 1);
            // the design's pole-zero map and the report's design section (one core analysis)
            let core = pfclab::analysis::core(&sc);
            pfclab::record::record_run(&s, a.rec.playback(), &sc, &cases, &core)?;
            common::written(&s);
        }
        runs.push((sc, cases));
    }
    if let Some(path) = a.csv {
        report::write_csv(&path, &runs)?;
    }
    if a.all && !a.json {
        print!("{}", report::summary_text(&runs, !a.no_timing));
    }
    Ok(())
}
