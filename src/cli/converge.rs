//! `pfclab converge`: the mesh study of one scenario.

use super::common::{self, Overrides};
use pfclab::Result;
use std::path::PathBuf;

/// The arguments of `pfclab converge`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario: a bundled name or a TOML file; default: the built-in `paper` scenario.
    scenario: Option<PathBuf>,
    /// Grid sizes.
    #[arg(long, value_delimiter = ',', default_value = "25,50,100,200,400")]
    n: Vec<usize>,
    /// Relative tolerance of the simulations (default: the scenario's).
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance [rad/s] (default: the scenario's).
    #[arg(long)]
    atol: Option<f64>,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    json: bool,
}

/// Runs the study at every n and prints it.
pub fn run(a: Args) -> Result<()> {
    let mut sc = common::load(&a.scenario)?;
    Overrides::tolerances(a.rtol, a.atol).apply(&mut sc);
    let rows = pfclab::converge::study(&sc, &a.n)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&pfclab::converge::to_json(&sc, &rows)).unwrap_or_default());
    } else {
        print!("{}", pfclab::converge::text(&sc, &rows));
    }
    Ok(())
}
