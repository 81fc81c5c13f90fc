//! `pfclab analyze`: the linear analysis of one scenario, as a report, as JSON, or as a
//! recording.

use super::common::{self, RecordArgs, ReportArgs};
use super::serve::Served;
use pfclab::scenario::Linearize;
use pfclab::{report, Error, Result};
use std::path::PathBuf;

/// The arguments of `pfclab analyze`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario: a bundled name (`pfclab scenarios`) or a TOML file; default: the
    /// built-in nominal design of the paper (the `paper` scenario).
    scenario: Option<PathBuf>,
    /// Override the linearization slope k_fr [N m s].
    #[arg(long, allow_hyphen_values = true, conflicts_with = "speed")]
    kfr: Option<f64>,
    /// Linearize at the slope of (4) at this load speed [rad/s] instead.
    #[arg(long)]
    speed: Option<f64>,
    /// Override the number of grid intervals n.
    #[arg(long)]
    n: Option<usize>,
    #[command(flatten)]
    out: ReportArgs,
    #[command(flatten)]
    rec: RecordArgs,
}

/// Analyzes, prints, records. A failed PFC design is reported with what did work, and is
/// still a failure.
pub fn run(a: Args) -> Result<()> {
    a.rec.check()?;
    let mut sc = common::load(&a.scenario)?;
    if let Some(k) = a.kfr {
        sc.design.design_slope = k;
        sc.design.linearize = Linearize::DesignSlope;
    }
    if let Some(w) = a.speed {
        sc.design.operating_speed = w;
        sc.design.linearize = Linearize::OperatingSpeed;
    }
    if let Some(n) = a.n {
        sc.plant.n = n;
    }
    sc.validate()?;
    let served = Served::start(&a.rec.serve)?;
    let an = pfclab::analysis::analyze(&sc)?;
    a.out.print(|| report::analysis_json(&sc, &an), || report::analysis_text(&sc, &an));
    #[cfg(feature = "rerun")]
    if let Some(s) = a.rec.sink(&served)? {
        pfclab::record::record_analysis(&s, a.rec.view.playback(), &sc, &an)?;
        common::written(&s);
    }
    // what did work is served all the same
    let served = served.keep_serving();
    if let Err(e) = &an.core.design {
        return Err(Error::NeedsDesign { what: "the PFC design failed".into(), source: Box::new(e.clone()) });
    }
    served
}
