//! The app's Rerun session (`pfclab gui`): each recompute is one step on the
//! `design_iteration` timeline, so a session can be replayed by scrubbing that timeline.
//! The app hands over plain [`SessionStep`] values; only this module sees Rerun types.
//!
//! Every item is logged at its iteration:
//! - `params/<name>`: Scalars of the edited parameters (k_fr, J2, tau_st, …, lambda, k0, kp);
//! - `measures/<name>`: Scalars of the first case's measures (t_rise, t_settle, overshoot,
//!   k_final, t_adapted), `measures/verdict` (the sentence) and `measures/verdict_index`
//!   (0 stable · 1 not-adapted · 2 spillover · 3 unstable · 4 limit-cycle · 5 diverged);
//! - `analysis/pz/{plant,reduced,pfc,p_tilde}/{poles,zeros}`: Points2D (|s| < 30);
//! - `response/{r,omega_0,omega_L}`: BarCharts over t of the first case (the
//!   [`Signal::name`]s);
//! - `scenario`: TextDocument with the scenario TOML of that step (what `pfclab run` needs).
//!
//! The measures and responses are of "the shown case", the first case of whatever scenario
//! the app holds at that step, so they keep one path at the top instead of the runs'
//! `cases/<case>/…` ([`super`]): a path per case name would change when another scenario is
//! loaded, and a view of it would keep showing the old scenario's last step.
//!
//! Entity names, the app id, the colours and the opener ([`super::open`]) are the rest of the
//! adapter's ([`super::style`]).

use super::log::pz_points;
use super::style::{rerr, signal_color, tensor1};
use super::{open, Recorder, Sink};
use crate::error::Result;
use crate::linear::tridiag::C64;
use crate::signal::Signal;
use crate::sim::verdict::Verdict;
use rerun::{BarChart, Color, RecordingStream, Scalars, TextDocument};
use std::path::{Path, PathBuf};
use std::time::Duration;

pub use super::style::PzSet;

/// The name of the session's recordings.
const SESSION_NAME: &str = "pfclab gui session";
/// Pole–zero points farther out than this are left out of the session [rad/s].
const SESSION_PZ_CUTOFF: f64 = 30.0;

/// The timeline of the session's steps.
pub const DESIGN_ITERATION: &str = "design_iteration";

/// Where the live stream goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Start a `rerun` viewer (from PATH) and stream to it.
    Spawn,
    /// Stream to a running viewer at this URL (empty: Rerun's default).
    Connect(String),
    /// Stream to every web browser that opens the page of this server.
    #[cfg(feature = "web")]
    Serve(std::sync::Arc<super::serve::Server>),
}

impl Target {
    /// The sink of [`super::open`] this target streams to.
    pub fn sink(&self) -> Sink {
        match self {
            Target::Spawn => Sink::Spawn,
            Target::Connect(url) if url.trim().is_empty() => Sink::Connect(None),
            Target::Connect(url) => Sink::Connect(Some(url.trim().to_string())),
            #[cfg(feature = "web")]
            Target::Serve(server) => Sink::Serve { server: server.clone(), save: None },
        }
    }
}

/// What one step of a session shows, as plain data.
#[derive(Debug, Clone, Default)]
pub struct SessionStep {
    /// Edited parameters (name, value).
    pub params: Vec<(&'static str, f64)>,
    /// Measures of the first case (name, value if there is one).
    pub measures: Vec<(&'static str, Option<f64>)>,
    /// The first case's verdict and its sentence.
    pub verdict: Option<(Verdict, String)>,
    /// Pole/zero sets under `analysis/pz/` (styled by [`PzSet`]).
    pub pz: Vec<(PzSet, Vec<C64>)>,
    /// Responses of the first case on the output grid.
    pub t: Vec<f64>,
    pub r: Vec<f64>,
    pub omega0: Vec<f64>,
    pub omega_l: Vec<f64>,
    /// The scenario of the step as TOML.
    pub scenario_toml: String,
}

/// Logs step `i` (all items at `design_iteration = i`).
pub(crate) fn log_step(rec: &RecordingStream, i: usize, s: &SessionStep) -> Result<()> {
    let r = |e: rerun::RecordingStreamError| rerr("logging", e);
    rec.set_time_sequence(DESIGN_ITERATION, i as i64);
    for (k, v) in &s.params {
        if v.is_finite() {
            rec.log(format!("params/{k}"), &Scalars::single(*v)).map_err(r)?;
        }
    }
    for (k, v) in &s.measures {
        if let Some(v) = v.filter(|v| v.is_finite()) {
            rec.log(format!("measures/{k}"), &Scalars::single(v)).map_err(r)?;
        }
    }
    if let Some((v, text)) = &s.verdict {
        rec.log("measures/verdict", &TextDocument::new(text.clone())).map_err(r)?;
        rec.log("measures/verdict_index", &Scalars::single(v.index() as f64)).map_err(r)?;
    }
    for (set, p) in &s.pz {
        pz_points(rec, *set, p, SESSION_PZ_CUTOFF, false).map_err(r)?;
    }
    // the responses, thinned to ≤ 600 bars
    let stride = s.t.len().div_ceil(600).max(1);
    let t: Vec<f64> = s.t.iter().step_by(stride).copied().collect();
    if t.len() > 1 {
        let w = (t[1] - t[0]) as f32;
        for (sig, v) in [(Signal::R, &s.r), (Signal::Omega0, &s.omega0), (Signal::OmegaL, &s.omega_l)] {
            let y: Vec<f64> = v.iter().step_by(stride).copied().collect();
            rec.log(
                format!("response/{}", sig.name()),
                &BarChart::new(tensor1(&y))
                    .with_abscissa(tensor1(&t))
                    .with_color(Color::from(signal_color(sig)))
                    .with_widths(vec![w; t.len()]),
            )
            .map_err(r)?;
        }
    }
    rec.log("scenario", &TextDocument::from_markdown(format!("```toml\n{}\n```", s.scenario_toml))).map_err(r)?;
    Ok(())
}

/// A live stream to a viewer.
pub struct Live {
    rec: Recorder,
}

impl Live {
    /// Opens the stream (spawning a viewer or connecting to one) with [`super::open`].
    pub fn open(target: &Target) -> Result<Live> {
        Ok(Live { rec: open(&target.sink(), SESSION_NAME, Some(super::layout::session_blueprint()))? })
    }

    /// Logs step `i`.
    pub fn push(&self, i: usize, s: &SessionStep) -> Result<()> {
        log_step(self.rec.stream(), i, s)
    }

    /// Closes the stream, flushed in the background so that an unreachable viewer does not
    /// block the caller.
    pub fn close(self) {
        self.rec.close_in_background(Duration::from_secs(2));
    }
}

/// Writes steps (iteration, step) to an .rrd file (opened with [`super::open`]; the file
/// appears only when it is complete).
pub fn save(path: &Path, steps: &[(usize, SessionStep)]) -> Result<PathBuf> {
    let rec = open(&Sink::Save(path.to_path_buf()), SESSION_NAME, Some(super::layout::session_blueprint()))?;
    for (i, s) in steps {
        log_step(rec.stream(), *i, s)?;
    }
    rec.finish().map(|()| path.to_path_buf())
}
