//! `pfclab run`: the nonlinear closed loop of one or more scenarios, with the measures and
//! verdicts as a report, JSON, CSV or recordings.

use super::common::{self, Overrides, RecordArgs, ReportArgs};
use super::serve::Served;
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
    #[command(flatten)]
    out: ReportArgs,
    /// Write the sampled signals to this CSV file.
    #[arg(long)]
    csv: Option<PathBuf>,
    #[command(flatten)]
    ov: Overrides,
    #[command(flatten)]
    rec: RecordArgs,
}

/// Simulates every scenario asked for, prints and records each as it is done.
pub fn run(a: Args) -> Result<()> {
    a.rec.check()?;
    let files = common::origins(&a.scenario, a.all)?;
    if files.is_empty() {
        return Err(Error::Usage("give a scenario (a name from `pfclab scenarios`, or a file) or --all".into()));
    }
    if let Some(p) = &a.rec.sink.save {
        pfclab::fsio::require_folder("recording", p, "")?;
    }
    let served = Served::start(&a.rec.serve)?;
    let mut runs = Vec::new();
    for f in &files {
        let mut sc = f.load()?;
        a.ov.apply(&mut sc);
        sc.validate()?;
        let cases = pfclab::sim::run_scenario(&sc)?;
        // with --all (and no --json) one summary table instead
        if a.out.json || !a.all {
            a.out.print(|| report::run_json(&sc, &cases), || report::run_text(&sc, &cases));
        }
        #[cfg(feature = "rerun")]
        if let Some(s) = a.rec.sink(&served)? {
            let s = s.for_scenario(&sc.name, files.len() > 1);
            // the design's pole-zero map and the report's design section (one core analysis)
            let core = pfclab::analysis::core(&sc);
            pfclab::record::record_run(&s, a.rec.view.playback(), &sc, &cases, &core)?;
            common::written(&s);
        }
        runs.push((sc, cases));
    }
    if let Some(path) = a.csv {
        report::write_csv(&path, &runs)?;
    }
    if a.all && !a.out.json {
        print!("{}", report::summary_text(&runs, !a.out.no_timing));
    }
    served.keep_serving()
}
