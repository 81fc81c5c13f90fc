//! `pfclab figures`: the paper's figures from pfclab's numbers.

use pfclab::scenario::bundled;
use pfclab::Result;
use std::path::PathBuf;

/// The arguments of `pfclab figures`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenarios (bundled names or files): the analysis figures come from the first, the
    /// run figures from each; default: paper, pi-kp405, pi-kp2e5, scenario1-tracking,
    /// scenario1-disturbance, scenario2-noise, scenario3-robustness.
    scenario: Vec<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long, default_value = "figures")]
    out: PathBuf,
}

/// Draws every figure and prints the files written.
pub fn run(a: Args) -> Result<()> {
    let files: Vec<PathBuf> =
        if a.scenario.is_empty() { pfclab::figures::PAPER_SET.iter().map(PathBuf::from).collect() } else { a.scenario };
    let mut scs = Vec::new();
    for f in &files {
        scs.push((bundled::resolve(f)?.0, f.display().to_string()));
    }
    for p in pfclab::figures::write_all(&scs, &a.out)? {
        println!("{}", p.display());
    }
    Ok(())
}
