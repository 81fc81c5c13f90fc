//! `pfclab record`: one .rrd per scenario (analysis and run), each read back and checked; or,
//! with `--verify`, only the check.

#[cfg(feature = "rerun")]
use super::common;
use super::common::{Overrides, ServeArgs};
#[cfg(feature = "rerun")]
use pfclab::Error;
use pfclab::Result;
use std::path::PathBuf;

/// The arguments of `pfclab record`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenarios: bundled names or TOML files (with --verify: .rrd files).
    files: Vec<PathBuf>,
    /// Record every scenario (the bundled ones and the files of ./scenarios/).
    #[arg(long)]
    all: bool,
    /// Output folder (created if missing).
    #[arg(long, default_value = "recordings")]
    out: PathBuf,
    /// Read the given .rrd files back and check them instead of recording.
    #[arg(long)]
    verify: bool,
    /// Leave out the analysis (k_fr sweep, root loci, Bode): signals, field, pole-zero map, report.
    #[arg(long)]
    no_analysis: bool,
    /// The viewer opens each recording at its last time instead of playing it from the start.
    #[arg(long)]
    open_at_end: bool,
    #[command(flatten)]
    ov: Overrides,
    #[command(flatten)]
    serve: ServeArgs,
}

/// Records (or verifies) every file asked for.
#[cfg(feature = "rerun")]
pub fn run(a: Args) -> Result<()> {
    use pfclab::record::{self, Playback};
    if a.verify {
        if a.serve.serve {
            return Err(Error::Usage("record --verify --serve: serve the files with `pfclab serve FILE.rrd …`".into()));
        }
        if a.files.is_empty() {
            return Err(Error::Usage("record --verify: give the .rrd files to check".into()));
        }
        for f in &a.files {
            println!("{}", record::read::verify(f)?);
        }
        return Ok(());
    }
    let files = common::origins(&a.files, a.all)?;
    if files.is_empty() {
        return Err(Error::Usage("record: give scenarios (names or files) or --all".into()));
    }
    std::fs::create_dir_all(&a.out).map_err(|e| pfclab::fsio::create_folder_error("the output folder", &a.out, e))?;
    let served = super::serve::Served::start(&a.serve)?;
    let playback = if a.open_at_end { Playback::AtEnd } else { Playback::FromStart };
    for f in &files {
        let mut sc = f.load()?;
        a.ov.apply(&mut sc);
        sc.validate()?;
        let path = a.out.join(format!("{}.rrd", record::slug(&sc.name)));
        #[cfg(feature = "web")]
        let sink = match served.server() {
            Some(server) => record::Sink::Serve { server: server.clone(), save: Some(path.clone()) },
            None => record::Sink::Save(path.clone()),
        };
        #[cfg(not(feature = "web"))]
        let sink = record::Sink::Save(path.clone());
        let cases = pfclab::sim::run_scenario(&sc)?;
        if a.no_analysis {
            record::record_run(&sink, playback, &sc, &cases, &pfclab::analysis::core(&sc))?;
        } else {
            let an = pfclab::analysis::analyze(&sc)?;
            record::record_full(&sink, playback, &sc, &an, &cases)?;
        }
        println!("{}", record::read::verify(&path)?);
    }
    served.keep_serving()
}

/// A build without Rerun cannot record.
#[cfg(not(feature = "rerun"))]
pub fn run(a: Args) -> Result<()> {
    a.serve.check()?;
    Err(pfclab::Error::Unavailable(
        "record: this pfclab was built without the rerun feature (rebuild with the default features)".into(),
    ))
}
