//! Rerun recordings of analyses and runs: the adapter between pfclab's plain results and
//! Rerun, the one module that logs a result. Nothing outside this module sees a Rerun
//! type; the numerics hand over `Analysis`, `CaseResult` and `Scenario` values.
//!
//! Entity paths. What belongs to one case of a run is under `cases/<case>/`, one shape
//! whatever the number of cases (like Rerun's `stocks/{ticker}/…`), where `<case>` is the
//! [`slug`] of the case's name, the name in the CSV's `case` column and the JSON's
//! `cases[].name` ([`case_slugs`]): the scenario's name for a scenario without `[[case]]`
//! (`cases/scenario1-tracking/…`), else the case's `name` (`cases/case_1_nominal/…`,
//! `cases/j2_x_0_3/…`; `case_<i>` for a case without one), with `_2`, `_3`, … appended to a
//! slug that an earlier case of the scenario already has:
//! - `cases/<case>/signals/<name>` for each [`Signal::name`](crate::signal::Signal::name) of
//!   [`Signal::TRACE`](crate::signal::Signal::TRACE) (`r`, `y_r`, `omega_0`, `omega_L`,
//!   `ytilde`, `e`, `u`, `k`): Scalars on the `sim_time` timeline, styled by a static
//!   SeriesLines (name with the [`Signal::unit`](crate::signal::Signal::unit), color, width);
//! - `cases/<case>/shaft/profile`: BarChart of φ̇(z_i) over z \[m\] per field frame
//!   (`sim.field_fps`) on `sim_time` (the nominal case only, [`Scenario::nominal_case`]);
//!   `cases/<case>/shaft/heatmap`: static Tensor [z, t] of φ̇(z, t) (Fig. 12);
//!   `cases/<case>/shaft/3d/…`: the shaft in 3D (the nominal case only, [`shaft3d`]);
//! - `cases/<case>/verdict/closed_loop/{stable,unstable,unstable_conj,axes}`: static Points2D
//!   of the full-order closed loop at the end state (the verdict's evidence);
//!
//! and what belongs to the scenario (its analysis and its report) at the top:
//! - `analysis/pz/{plant,reduced,p_tilde,pfc}/{poles,zeros}`: static Points2D in the complex
//!   plane (|s| below a cutoff), with `analysis/pz/axes` and a colored `analysis/pz/legend`;
//! - `analysis/sweep/map/{poles,zeros}`: Points2D on the `k_fr` timeline (RHP points red),
//!   `analysis/sweep/max_re/*` Scalars on `k_fr` and `analysis/sweep/crossings` (Fig. 2 right);
//! - `analysis/friction/{torque,negative_slope}`: BarCharts of (4) over φ̇_L (Fig. 2 left);
//! - `analysis/bode/{magnitude,phase}/{full,reduced}`: BarCharts over log10 ω (Fig. 8);
//! - `analysis/locus/{pi,p_tilde}`: static Points2D of the root loci (Figs. 4, 9);
//! - `report`: TextDocument (markdown) with the scenario, the design and the measures.
//!
//! Every recording is opened by [`open`] (sink, name, blueprint); the app's session
//! (`design_iteration` timeline) is in [`session`], the robustness atlas maps in [`atlas`],
//! colours, pole–zero styles and the small conversions in [`style`].
//!
//! Timelines: `sim_time` (duration, s) and `k_fr` (sequence, the slope in N m s, or in
//! 0.1, 0.01 … N m s when the sweep's grid is finer than 1 N m s; see [`kfr_scale`]).

pub mod atlas;
mod layout;
mod log;
pub mod read;
#[cfg(feature = "web")]
pub mod serve;
pub mod session;
pub mod shaft3d;
pub mod style;

use crate::analysis::Analysis;
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::sim::CaseResult;
use rerun::blueprint::Blueprint;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

pub use layout::Playback;
pub use read::Rrd;
pub(crate) use style::rerr;

/// The application id of every pfclab recording.
pub const APP_ID: &str = "pfclab";
/// The simulation-time timeline (duration).
pub const SIM_TIME: &str = "sim_time";
/// The friction-slope timeline of the k_fr sweep (sequence; units per N m s: [`kfr_scale`]).
pub(crate) const KFR: &str = "k_fr";

/// Units of the `k_fr` timeline per N m s for a sweep grid: 1 when the grid steps are at
/// least 1 N m s (the default grid, −100 … 20 in steps of 1), else the power of ten that
/// keeps the steps apart. (Rerun's time-series view shows small sequence numbers best.)
pub fn kfr_scale(kfr: &[f64]) -> f64 {
    let d = kfr.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|d| *d > 0.0).fold(f64::INFINITY, f64::min);
    if !d.is_finite() || d >= 1.0 - 1e-9 {
        1.0
    } else {
        10f64.powf((-d.log10()).ceil()).min(1e6)
    }
}

/// The `k_fr` timeline value of a slope.
pub fn kfr_tick(kfr: f64, scale: f64) -> i64 {
    (kfr * scale).round() as i64
}

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// Write an .rrd file (headless, no viewer needed).
    Save(PathBuf),
    /// Start a `rerun` viewer from PATH and stream to it.
    Spawn,
    /// Stream to a running viewer (default URL: rerun+http://127.0.0.1:9876/proxy).
    Connect(Option<String>),
    /// Stream to the browsers of a web viewer server ([`serve::Server`], shared by every
    /// recording of a command), and with `save` write the .rrd file too (the same messages).
    #[cfg(feature = "web")]
    Serve { server: Arc<serve::Server>, save: Option<PathBuf> },
}

impl Sink {
    /// The sink for one of several scenarios: `FILE.rrd` becomes `FILE-<scenario>.rrd`.
    pub fn for_scenario(&self, scenario: &str, several: bool) -> Sink {
        match self {
            Sink::Save(p) if several => Sink::Save(per_scenario(p, scenario)),
            #[cfg(feature = "web")]
            Sink::Serve { server, save: Some(p) } if several => {
                Sink::Serve { server: server.clone(), save: Some(per_scenario(p, scenario)) }
            }
            s => s.clone(),
        }
    }

    /// The file this sink writes, if any.
    pub fn file(&self) -> Option<&std::path::Path> {
        match self {
            Sink::Save(p) => Some(p),
            #[cfg(feature = "web")]
            Sink::Serve { save: Some(p), .. } => Some(p),
            _ => None,
        }
    }
}

/// `FILE.rrd` of one of several scenarios: `FILE-<scenario>.rrd`.
fn per_scenario(p: &std::path::Path, scenario: &str) -> PathBuf {
    let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "pfclab".into());
    p.with_file_name(format!("{stem}-{}.rrd", slug(scenario)))
}

/// What a recording holds, which picks its default layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `pfclab analyze`: pole–zero map, k_fr sweep, friction, Bode, root loci, report.
    Analysis,
    /// `pfclab run`: signals, field, pole–zero map of the design, report.
    Run,
    /// `pfclab record`: both, in two tabs.
    Full,
}

/// An open recording. Dropping it without [`Recorder::finish`] still flushes, but
/// `finish` reports errors.
pub struct Recorder {
    rec: rerun::RecordingStream,
    sink: Sink,
    /// For [`Sink::Save`]: the temporary file being written; renamed onto the target by
    /// [`Recorder::finish`], removed if the recorder is dropped before (a failed run leaves
    /// no file that looks like a recording).
    tmp: Option<PathBuf>,
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Some(t) = self.tmp.take() {
            let _ = std::fs::remove_file(t);
        }
    }
}

/// Opens a recording named `name` on `sink`, with `blueprint` as its layout (sent first and
/// made active, like Rerun's `RerunArgs::init_with_blueprint`). The one opener of every
/// recording: the CLI's analyses, runs and atlases, and the app's session
/// ([`session::Live`], [`session::save`]). An unwritable path, a missing `rerun` executable
/// or a malformed URL is an error that names it; so is a URL nobody listens at (the gRPC
/// sink would drop the data silently).
pub fn open(sink: &Sink, name: &str, blueprint: Option<Blueprint>) -> Result<Recorder> {
    let mut b = rerun::RecordingStreamBuilder::new(APP_ID).recording_name(name).send_properties(true);
    if let Some(bp) = blueprint {
        b = b.with_blueprint(bp);
    }
    let rec = match sink {
        Sink::Save(path) => {
            crate::fsio::require_folder("recording", path, "")?;
            let tmp = crate::fsio::temp_path(path);
            let rec = b.save(&tmp).map_err(|e| Error::RecordingCreate { path: path.clone(), source: Arc::new(e) })?;
            return Ok(Recorder { rec, sink: sink.clone(), tmp: Some(tmp) });
        }
        Sink::Spawn => b.spawn().map_err(|e| match e {
            rerun::RecordingStreamError::SpawnViewer(rerun::SpawnError::ExecutableNotFoundInPath { .. }) => {
                Error::NoViewer
            }
            rerun::RecordingStreamError::SpawnViewer(e) => Error::ViewerSpawn { source: Arc::new(e) },
            e => rerr("--spawn", e),
        })?,
        Sink::Connect(url) => {
            let url = url.clone().unwrap_or_else(|| rerun::DEFAULT_CONNECT_URL.to_string());
            if let Some(addr) = host_port(&url) {
                // the gRPC sink would drop the data silently when nobody listens
                if !listening(&addr) {
                    return Err(Error::NoViewerAt { url });
                }
            }
            b.connect_grpc_opts(url.clone()).map_err(|e| Error::ViewerUrl { url, source: Arc::new(e) })?
        }
        #[cfg(feature = "web")]
        Sink::Serve { server, save } => {
            // one stream, two sinks: the file gets exactly what the browsers get
            let mut sinks: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
            let mut tmp = None;
            if let Some(path) = save {
                crate::fsio::require_folder("recording", path, "")?;
                let t = crate::fsio::temp_path(path);
                let file = rerun::sink::FileSink::new(&t).map_err(|e| Error::RecordingCreate {
                    path: path.clone(),
                    source: Arc::new(rerun::RecordingStreamError::from(e)),
                })?;
                sinks.push(Box::new(file));
                tmp = Some(t);
            }
            sinks.push(server.sink());
            let rec = b.set_sinks(sinks).map_err(|e| rerr("--serve", e))?;
            return Ok(Recorder { rec, sink: sink.clone(), tmp });
        }
    };
    Ok(Recorder { rec, sink: sink.clone(), tmp: None })
}

impl Recorder {
    /// The stream, for the loggers of this adapter.
    pub(crate) fn stream(&self) -> &rerun::RecordingStream {
        &self.rec
    }

    /// Logs an analysis (`Kind::Analysis` layout unless more follows).
    pub fn analysis(&self, a: &Analysis) -> Result<()> {
        log::analysis(&self.rec, a)
    }

    /// Logs the pole–zero map of the design alone (cheap; for run recordings).
    pub fn design(&self, core: &crate::analysis::Core) -> Result<()> {
        log::pole_zero_map(&self.rec, core, None).map_err(|e| rerr("logging the pole-zero map", e))
    }

    /// Logs the cases of one run.
    pub fn run(&self, sc: &Scenario, cases: &[CaseResult]) -> Result<()> {
        log::run(&self.rec, sc, cases).map_err(|e| rerr("logging the run", e))
    }

    /// Logs the report (markdown).
    pub fn report(&self, markdown: &str) -> Result<()> {
        log::report(&self.rec, markdown).map_err(|e| rerr("logging the report", e))
    }

    /// Sends the default layout for what was logged (with the 3D view's camera, `layout::send`);
    /// `cases`: the run's cases, whose paths the run views show (none for an analysis).
    pub fn blueprint(&self, kind: Kind, sc: &Scenario, cases: &[CaseResult], playback: Playback) -> Result<()> {
        layout::send(&self.rec, kind, sc, &case_prefixes(cases), playback).map_err(|e| rerr("sending the blueprint", e))
    }

    /// Flushes everything to the sink; for a file, writes its footer.
    pub fn finish(mut self) -> Result<()> {
        match self.sink.file().map(|p| p.to_path_buf()) {
            Some(path) => {
                // on an error the temporary file is removed by Drop
                self.rec
                    .flush_blocking()
                    .map_err(|e| Error::RecordingFlush { path: path.clone(), source: Arc::new(e) })?;
                self.rec.finalize_deferred_sinks();
                let tmp = self.tmp.take().ok_or_else(|| {
                    crate::fsio::write_error("recording", &path, std::io::Error::other("finished twice"))
                })?;
                // the writer thread holds the file until the stream is gone
                let rec = std::mem::replace(&mut self.rec, rerun::RecordingStream::disabled());
                drop(rec);
                crate::fsio::commit(&tmp, &path, "recording")
            }
            None => self
                .rec
                .flush_with_timeout(Duration::from_secs(20))
                .map_err(|e| Error::ViewerGone { source: Arc::new(e) }),
        }
    }

    /// Closes a stream to a viewer without waiting: flushed in the background (at most
    /// `timeout`), so that an unreachable viewer does not block the caller (the app's UI).
    pub(crate) fn close_in_background(self, timeout: Duration) {
        std::thread::spawn(move || {
            let _ = self.rec.flush_with_timeout(timeout);
        });
    }
}

/// Records an analysis: pole–zero map, sweep, friction, Bode, root loci, report, layout.
pub fn record_analysis(sink: &Sink, playback: Playback, sc: &Scenario, a: &Analysis) -> Result<()> {
    let r = open(sink, &format!("{} (analysis)", sc.name), None)?;
    r.blueprint(Kind::Analysis, sc, &[], playback)?;
    r.analysis(a)?;
    r.report(&log::analysis_markdown(sc, a))?;
    r.finish()
}

/// Records a run: signals and field of every case, the design's pole–zero map (from `core`,
/// the scenario's [`crate::analysis::core`]; its error goes into the report), report, layout.
pub fn record_run(
    sink: &Sink,
    playback: Playback,
    sc: &Scenario,
    cases: &[CaseResult],
    core: &Result<crate::analysis::Core>,
) -> Result<()> {
    let r = open(sink, &format!("{} (run)", sc.name), None)?;
    r.blueprint(Kind::Run, sc, cases, playback)?;
    if let Ok(c) = core {
        r.design(c)?;
    }
    r.run(sc, cases)?;
    r.report(&log::run_markdown(sc, cases, core, None))?;
    r.finish()
}

/// Records analysis and run of one scenario into one recording (the CI snapshot).
pub fn record_full(sink: &Sink, playback: Playback, sc: &Scenario, a: &Analysis, cases: &[CaseResult]) -> Result<()> {
    let r = open(sink, &sc.name, None)?;
    r.blueprint(Kind::Full, sc, cases, playback)?;
    r.analysis(a)?;
    r.run(sc, cases)?;
    r.report(&log::run_markdown(sc, cases, &Ok(a.core.clone()), Some(a)))?;
    r.finish()
}

/// A file-name-safe, path-safe form of a name: lowercase ASCII letters, digits, `-`, `_`.
pub fn slug(name: &str) -> String {
    let mut s = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '-' {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('_') {
            s.push('_');
        }
    }
    let s = s.trim_matches('_').to_string();
    if s.is_empty() {
        "unnamed".into()
    } else {
        s
    }
}

/// The `<case>` of the entity paths `cases/<case>/…` of a run's cases, given their names
/// in order (`CaseResult::name`: the CSV's `case` column, the JSON's `cases[].name`): the
/// [`slug`] of each name, with `_2`, `_3`, … appended to a slug that an earlier case already
/// has, so that two cases never share a path. The slug follows the case's name, not its
/// position: a path names the same case when cases are added or reordered, and the streams
/// panel reads like the report's table.
pub fn case_slugs<S: AsRef<str>>(names: &[S]) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    names
        .iter()
        .map(|n| {
            let s = slug(n.as_ref());
            let mut t = s.clone();
            let mut k = 2;
            while seen.contains(&t) {
                t = format!("{s}_{k}");
                k += 1;
            }
            seen.insert(t.clone());
            t
        })
        .collect()
}

/// The entity-path prefix `cases/<case>/` of the case with slug `case` ([`case_slugs`]).
pub(crate) fn case_prefix(case: &str) -> String {
    format!("cases/{case}/")
}

/// The prefixes `cases/<case>/` of the cases of a run, in their order.
pub fn case_prefixes(cases: &[CaseResult]) -> Vec<String> {
    case_slugs(&cases.iter().map(|c| c.name.as_str()).collect::<Vec<_>>()).iter().map(|c| case_prefix(c)).collect()
}

/// `host:port` of a `rerun+http://host:port/...` URL (port 443/80 when none is given).
fn host_port(url: &str) -> Option<String> {
    let (scheme, rest) = url.split_once("://")?;
    let authority = rest.split('/').next()?;
    if authority.is_empty() {
        return None;
    }
    if authority.rsplit_once(':').is_some_and(|(_, p)| p.parse::<u16>().is_ok()) {
        Some(authority.to_string())
    } else {
        Some(format!("{authority}:{}", if scheme.ends_with('s') { 443 } else { 80 }))
    }
}

fn listening(addr: &str) -> bool {
    use std::net::ToSocketAddrs;
    addr.to_socket_addrs()
        .map(|mut it| it.any(|a| std::net::TcpStream::connect_timeout(&a, Duration::from_secs(2)).is_ok()))
        .unwrap_or(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_addresses() {
        assert_eq!(slug("case 2 (0.5, 0.5)"), "case_2_0_5_0_5");
        assert_eq!(slug("scenario1-tracking"), "scenario1-tracking");
        assert_eq!(slug("  "), "unnamed");
        assert_eq!(case_prefix("scenario1-tracking"), "cases/scenario1-tracking/");
        assert_eq!(
            case_slugs(&["case 1 (nominal)", "J2 x 0.3", "tau_st x 3"]),
            ["case_1_nominal", "j2_x_0_3", "tau_st_x_3"]
        );
        // unique even when names give the same slug, or a suffix meets a later name
        assert_eq!(
            case_slugs(&["a b", "a-b", "a_b", "a b", "a_b_2", ""]),
            ["a_b", "a-b", "a_b_2", "a_b_3", "a_b_2_2", "unnamed"]
        );
        let s = Sink::Save(PathBuf::from("/tmp/runs.rrd"));
        assert_eq!(s.for_scenario("scenario 3", true), Sink::Save(PathBuf::from("/tmp/runs-scenario_3.rrd")));
        assert_eq!(s.for_scenario("scenario 3", false), s);
        assert_eq!(host_port("rerun+http://127.0.0.1:9876/proxy").as_deref(), Some("127.0.0.1:9876"));
        assert_eq!(host_port("rerun+https://example.org/proxy").as_deref(), Some("example.org:443"));
        assert_eq!(host_port("rerun+http://host/proxy").as_deref(), Some("host:80"));
        assert_eq!(host_port("no-scheme"), None);
        assert_eq!(kfr_tick(-75.0, kfr_scale(&[-76.0, -75.0, -74.0])), -75);
        assert_eq!(kfr_tick(-0.2526, 100.0), -25);
    }
}
