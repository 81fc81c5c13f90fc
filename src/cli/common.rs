//! What several subcommands share: which scenarios a command runs, the overrides of a
//! scenario's numerics, where a recording goes, whether a display is there, progress of long
//! runs.

use pfclab::error::{Error, Result};
use pfclab::scenario::{bundled, Scenario};
use std::path::{Path, PathBuf};

/// The scenarios a command runs: each argument resolved (path, else name), and with `all`
/// every scenario of the catalogue (bundled plus ./scenarios/).
pub fn origins(args: &[PathBuf], all: bool) -> Result<Vec<bundled::Origin>> {
    let mut v = Vec::new();
    for a in args {
        v.push(bundled::resolve_origin(a, Path::new(bundled::LOCAL_DIR))?);
    }
    if all {
        v.extend(bundled::catalogue(Path::new(bundled::LOCAL_DIR))?.into_iter().map(|e| e.origin));
    }
    Ok(v)
}

/// The scenario of a command: the one named or given as a file, else the paper's.
pub fn load(path: &Option<PathBuf>) -> Result<Scenario> {
    match path {
        Some(p) => Ok(bundled::resolve(p)?.0),
        None => Ok(Scenario::paper()),
    }
}

/// Overrides of the scenario's numerics (`run`, `record`, `atlas`, `bench --sim`).
#[derive(clap::Args, Debug, Default, Clone, Copy)]
pub struct Overrides {
    /// Relative tolerance of the simulation (default: the scenario's).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the simulation [rad/s] (default: the scenario's).
    #[arg(long)]
    pub atol: Option<f64>,
    /// Number of grid intervals n of the shaft (default: the scenario's).
    #[arg(long)]
    pub n: Option<usize>,
    /// End time [s] (default: the scenario's).
    #[arg(long = "t-end")]
    pub t_end: Option<f64>,
}

impl Overrides {
    /// Only the tolerances (`converge`, `bench --sim`).
    pub fn tolerances(rtol: Option<f64>, atol: Option<f64>) -> Overrides {
        Overrides { rtol, atol, n: None, t_end: None }
    }

    /// Applies the overrides to `sc` (validate it afterwards).
    pub fn apply(&self, sc: &mut Scenario) {
        if let Some(v) = self.rtol {
            sc.sim.rtol = v;
        }
        if let Some(v) = self.atol {
            sc.sim.atol = v;
        }
        if let Some(v) = self.n {
            sc.plant.n = v;
        }
        if let Some(v) = self.t_end {
            sc.sim.t_end = v;
        }
    }
}

/// Where a Rerun recording goes (needs the `rerun` feature).
#[derive(clap::Args, Debug, Default, Clone)]
pub struct SinkArgs {
    /// Write a Rerun recording to this .rrd file (headless, no viewer needed); with several
    /// scenarios FILE-<scenario>.rrd each.
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
    /// Start a Rerun viewer (`rerun` from PATH) and stream the recording to it.
    #[arg(long)]
    pub spawn: bool,
    /// Stream the recording to a running Rerun viewer: `--connect` (rerun+http://127.0.0.1:9876/proxy)
    /// or `--connect=URL`.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "", require_equals = true)]
    pub connect: Option<String>,
}

/// A recording of `analyze` or `run`: where it goes, and how the viewer opens it.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct RecordArgs {
    #[command(flatten)]
    pub sink: SinkArgs,
    #[command(flatten)]
    pub view: PlaybackArgs,
}

impl RecordArgs {
    /// Fails, before any work, if the recording asked for cannot be had.
    pub fn check(&self) -> Result<()> {
        self.sink.check()?;
        self.view.check(&self.sink)
    }
}

/// How the viewer opens a recording of `analyze` or `run`.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct PlaybackArgs {
    /// The viewer opens the recording at its last time, following the data, instead of
    /// playing it from the start (for a picture of the end state; with --save, --spawn or
    /// --connect).
    #[arg(long)]
    pub open_at_end: bool,
}

impl PlaybackArgs {
    /// `--open-at-end` without a recording is an error, before any work.
    pub fn check(&self, rec: &SinkArgs) -> Result<()> {
        if self.open_at_end && rec.given() == 0 {
            return Err(Error::Usage(
                "--open-at-end: give --save, --spawn or --connect (it sets how the viewer opens the recording)".into(),
            ));
        }
        Ok(())
    }

    /// The playback the recording's blueprint asks for.
    #[cfg(feature = "rerun")]
    pub fn playback(&self) -> pfclab::record::Playback {
        if self.open_at_end {
            pfclab::record::Playback::AtEnd
        } else {
            pfclab::record::Playback::FromStart
        }
    }
}

impl SinkArgs {
    fn given(&self) -> usize {
        self.save.is_some() as usize + self.spawn as usize + self.connect.is_some() as usize
    }

    /// The sink asked for, if any; two at once, or any in a build without Rerun, is an error.
    #[cfg(feature = "rerun")]
    pub fn sink(&self) -> Result<Option<pfclab::record::Sink>> {
        use pfclab::record::Sink;
        if self.given() > 1 {
            return Err(Error::Usage("give only one of --save, --spawn, --connect".into()));
        }
        Ok(if let Some(p) = &self.save {
            Some(Sink::Save(p.clone()))
        } else if self.spawn {
            Some(Sink::Spawn)
        } else {
            self.connect.as_ref().map(|u| Sink::Connect(if u.is_empty() { None } else { Some(u.clone()) }))
        })
    }

    /// Fails, before any work, if the sink asked for cannot be had: two at once, or any in a
    /// build without Rerun.
    #[cfg(feature = "rerun")]
    pub fn check(&self) -> Result<()> {
        self.sink().map(drop)
    }

    /// Fails, before any work, if the sink asked for cannot be had: a build without Rerun
    /// refuses every sink.
    #[cfg(not(feature = "rerun"))]
    pub fn check(&self) -> Result<()> {
        if self.given() > 0 {
            return Err(Error::Unavailable(
                "--save/--spawn/--connect: this pfclab was built without the rerun feature (rebuild with the default features)"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// How `analyze` and `run` print their report.
#[derive(clap::Args, Debug, Default, Clone, Copy)]
pub struct ReportArgs {
    /// Print JSON instead of the text report (one object per scenario).
    #[arg(long)]
    pub json: bool,
    /// Leave the wall times out (JSON `timing_ms` and `wall_ms`, the text's `timing:` and
    /// `integration:` lines), so that the same inputs give byte-identical output.
    #[arg(long)]
    pub no_timing: bool,
}

impl ReportArgs {
    /// Prints the report: with `--json` the JSON value, else the text; `--no-timing` leaves
    /// the wall times out of either.
    pub fn print(&self, json: impl FnOnce() -> serde_json::Value, text: impl FnOnce() -> String) {
        if self.json {
            let mut v = json();
            if self.no_timing {
                pfclab::report::strip_timing(&mut v);
            }
            println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        } else {
            let text = text();
            print!("{}", if self.no_timing { pfclab::report::drop_timing_lines(&text) } else { text });
        }
    }
}

/// Anti-aliased lines and shapes (`gui --antialias`, `bench --gui --antialias`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Antialias {
    Auto,
    On,
    Off,
}

impl Antialias {
    /// On or off, None for auto.
    #[cfg_attr(not(feature = "gui"), allow(dead_code))]
    pub fn forced(self) -> Option<bool> {
        match self {
            Antialias::Auto => None,
            Antialias::On => Some(true),
            Antialias::Off => Some(false),
        }
    }
}

/// Says where a recording file went (nothing for a viewer).
#[cfg(feature = "rerun")]
pub fn written(s: &pfclab::record::Sink) {
    if let pfclab::record::Sink::Save(p) = s {
        eprintln!("recording written to {}", p.display());
    }
}

/// True when a display server is reachable (X11 or Wayland): the app opens only then.
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"].iter().any(|v| std::env::var_os(v).is_some_and(|x| !x.is_empty()))
}

/// Progress of a long run on stderr: points done, rate, time left (at most twice a second).
pub struct Progress {
    total: usize,
    done: std::sync::atomic::AtomicUsize,
    start: std::time::Instant,
    last: std::sync::Mutex<Option<std::time::Instant>>,
}

impl Progress {
    /// Progress over `total` points.
    pub fn new(total: usize) -> Progress {
        Progress { total, done: 0.into(), start: std::time::Instant::now(), last: std::sync::Mutex::new(None) }
    }

    /// One point done.
    pub fn tick(&self) {
        use std::io::Write as _;
        let n = self.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        let Ok(mut last) = self.last.try_lock() else { return };
        if last.is_some_and(|t| t.elapsed().as_secs_f64() < 0.5) && n < self.total {
            return;
        }
        *last = Some(std::time::Instant::now());
        let t = self.start.elapsed().as_secs_f64();
        let rate = n as f64 / t.max(1e-9);
        let left = (self.total.saturating_sub(n)) as f64 / rate.max(1e-9);
        let hms = |s: f64| {
            let s = s.round() as u64;
            if s >= 3600 {
                format!("{} h {:02} min", s / 3600, s / 60 % 60)
            } else if s >= 60 {
                format!("{} min {:02} s", s / 60, s % 60)
            } else {
                format!("{s} s")
            }
        };
        let mut e = std::io::stderr().lock();
        let _ = write!(
            e,
            "\r\x1b[2Katlas: {n}/{} points ({:.1} %), {rate:.1} points/s, {} elapsed, {} left",
            self.total,
            100.0 * n as f64 / self.total.max(1) as f64,
            hms(t),
            hms(left)
        );
        let _ = e.flush();
    }
}
