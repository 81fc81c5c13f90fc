//! Helpers of the command line (`src/main.rs` holds only its definition and dispatch): which
//! scenarios a command runs, whether a display is there, progress of long runs.

use crate::error::Result;
use crate::scenario::{bundled, Scenario};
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
