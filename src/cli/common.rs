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
    pub serve: ServeArgs,
    #[command(flatten)]
    pub view: PlaybackArgs,
}

impl RecordArgs {
    /// Fails, before any work, if the recording asked for cannot be had.
    pub fn check(&self) -> Result<()> {
        self.serve.check()?;
        if self.serve.serve && (self.sink.spawn || self.sink.connect.is_some()) {
            return Err(Error::Usage(
                "--serve goes with --save, not with --spawn or --connect: a desktop viewer opens the served \
                 stream itself (`rerun rerun+http://127.0.0.1:9877/proxy`)"
                    .into(),
            ));
        }
        self.sink.check()?;
        self.view.check(self.sink.given() + self.serve.serve as usize)
    }

    /// The sink of the recording: `--serve` (with `--save`, both) on the server of `served`,
    /// else the one of `--save`, `--spawn`, `--connect`, if any.
    #[cfg(feature = "rerun")]
    pub fn sink(&self, served: &super::serve::Served) -> Result<Option<pfclab::record::Sink>> {
        #[cfg(feature = "web")]
        if let Some(server) = served.server() {
            return Ok(Some(pfclab::record::Sink::Serve { server: server.clone(), save: self.sink.save.clone() }));
        }
        let _ = served;
        self.sink.sink()
    }
}

/// `--serve`: the recordings go to web browsers too (needs the `web` feature).
#[derive(clap::Args, Debug, Default, Clone)]
pub struct ServeArgs {
    /// Serve the recording to web browsers as it is made (Rerun's web viewer: nothing to
    /// install, the URL is printed). After the work pfclab keeps serving until Ctrl+C. With
    /// --save the file is written too.
    #[arg(long)]
    pub serve: bool,
    #[command(flatten)]
    pub server: ServerArgs,
}

impl ServeArgs {
    /// Server options without `--serve`, or `--serve` in a build without the `web`
    /// feature, is an error before any work.
    pub fn check(&self) -> Result<()> {
        if !self.serve {
            if let Some(flag) = self.server.given() {
                return Err(Error::Usage(format!("{flag}: give --serve (it sets the server of the web browsers)")));
            }
            return Ok(());
        }
        unavailable_without_web("--serve")
    }
}

/// The server of the web browsers (`pfclab serve`, `--serve`): where it listens, and what it
/// keeps.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct ServerArgs {
    /// The address to listen at: 127.0.0.1, this machine only (default); 0.0.0.0 for every
    /// network of this machine (a lecture hall's), or one of the machine's addresses.
    #[arg(long, value_name = "ADDR")]
    pub bind: Option<std::net::IpAddr>,
    /// The port of the web page (default 9090; 0: any free port).
    #[arg(long, value_name = "PORT")]
    pub web_port: Option<u16>,
    /// The port of the recordings' stream that the page reads (default 9877; 0: any free port).
    #[arg(long, value_name = "PORT")]
    pub grpc_port: Option<u16>,
    /// What the server keeps for browsers that open the page later, e.g. 200MB or 2GiB
    /// (default 1GiB); beyond it the oldest time data is dropped.
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub memory_limit: Option<u64>,
}

impl ServerArgs {
    /// The first option given, if any.
    pub fn given(&self) -> Option<&'static str> {
        if self.bind.is_some() {
            Some("--bind")
        } else if self.web_port.is_some() {
            Some("--web-port")
        } else if self.grpc_port.is_some() {
            Some("--grpc-port")
        } else if self.memory_limit.is_some() {
            Some("--memory-limit")
        } else {
            None
        }
    }

    /// The server's options: those given, Rerun's defaults for the others.
    #[cfg(feature = "web")]
    pub fn options(&self) -> pfclab::record::serve::Options {
        let d = pfclab::record::serve::Options::default();
        pfclab::record::serve::Options {
            bind: self.bind.unwrap_or(d.bind),
            web_port: self.web_port.unwrap_or(d.web_port),
            grpc_port: self.grpc_port.unwrap_or(d.grpc_port),
            memory_limit: self.memory_limit.unwrap_or(d.memory_limit),
        }
    }
}

/// A build without the `web` feature refuses `what`.
pub fn unavailable_without_web(what: &str) -> Result<()> {
    needs_feature(what, "web", cfg!(feature = "web"))
}

/// `what` needs the Cargo feature `feature`: an error unless the build has it (`built`).
fn needs_feature(what: &str, feature: &str, built: bool) -> Result<()> {
    if built {
        Ok(())
    } else {
        Err(Error::Unavailable(format!(
            "{what}: this pfclab was built without the {feature} feature (rebuild with the default features)"
        )))
    }
}

/// A size in bytes: a number with an optional unit, B, kB, MB, GB, TB (powers of 1000) or
/// KiB, MiB, GiB, TiB (powers of 1024); `--memory-limit 0` keeps nothing for later browsers.
pub fn parse_size(s: &str) -> std::result::Result<u64, String> {
    let t = s.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let unit = unit.trim();
    let factor: f64 = match unit.to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "kb" | "k" => 1e3,
        "mb" | "m" => 1e6,
        "gb" | "g" => 1e9,
        "tb" | "t" => 1e12,
        "kib" => 1024.0,
        "mib" => 1024.0 * 1024.0,
        "gib" => 1024.0 * 1024.0 * 1024.0,
        "tib" => 1024f64.powi(4),
        _ => return Err(format!("unknown unit {unit:?} (expected e.g. 500MB, 2GB or 1GiB)")),
    };
    let v: f64 = num.parse().map_err(|_| format!("expected a size such as 500MB, 2GB or 1GiB, got {s:?}"))?;
    let bytes = v * factor;
    if !bytes.is_finite() || bytes >= 2f64.powi(63) {
        return Err(format!("{s} is too large"));
    }
    Ok(bytes.round() as u64)
}

/// How the viewer opens a recording of `analyze` or `run`.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct PlaybackArgs {
    /// The viewer opens the recording at its last time, following the data, instead of
    /// playing it from the start (for a picture of the end state; with --save, --spawn,
    /// --connect or --serve).
    #[arg(long)]
    pub open_at_end: bool,
}

impl PlaybackArgs {
    /// `--open-at-end` without a recording (`sinks`: how many were given) is an error,
    /// before any work.
    pub fn check(&self, sinks: usize) -> Result<()> {
        if self.open_at_end && sinks == 0 {
            return Err(Error::Usage(
                "--open-at-end: give --save, --spawn, --connect or --serve (it sets how the viewer opens the recording)"
                    .into(),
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
    /// How many of --save, --spawn, --connect were given.
    pub fn given(&self) -> usize {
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
    if let Some(p) = s.file() {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_the_refusal_of_a_missing_feature() {
        assert_eq!(parse_size("1GiB"), Ok(1 << 30));
        assert_eq!(parse_size("200MB"), Ok(200_000_000));
        assert_eq!(parse_size("1.5 kB"), Ok(1500));
        assert_eq!(parse_size("0"), Ok(0));
        assert!(parse_size("lots").unwrap_err().contains("500MB"));
        assert!(parse_size("5 parsecs").unwrap_err().contains("unknown unit"));
        assert!(parse_size("99999999999TB").unwrap_err().contains("too large"));
        assert!(needs_feature("--serve", "web", true).is_ok());
        let e = needs_feature("--serve", "web", false).unwrap_err();
        assert!(matches!(e, Error::Unavailable(_)));
        assert_eq!(
            e.to_string(),
            "--serve: this pfclab was built without the web feature (rebuild with the default features)"
        );
        // server options without --serve are refused by name, in every build
        let a = ServeArgs { serve: false, server: ServerArgs { grpc_port: Some(1), ..Default::default() } };
        assert_eq!(
            a.check().unwrap_err().to_string(),
            "--grpc-port: give --serve (it sets the server of the web browsers)"
        );
    }
}
