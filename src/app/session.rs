//! The app's Rerun session: each recompute (a finished simulation) is one step on the
//! `design_iteration` timeline, so a session can be replayed by scrubbing that timeline.
//!
//! Why not only [`crate::record::Recorder`]: the adapter logs one analysis or run as static
//! data plus `sim_time` columns, and keeps its stream private, so it cannot stamp a
//! `design_iteration` on what it logs. Here every item is logged at its iteration:
//! - `params/<name>`: Scalars of the edited parameters (k_fr, J2, tau_st, …, lambda, k0, kp);
//! - `measures/<name>`: Scalars of the first case's measures (t_rise, t_settle, overshoot,
//!   k_final, t_adapted);
//! - `analysis/pz/{plant,reduced,pfc,p_tilde}/{poles,zeros}`: Points2D (|s| < 30);
//! - `response/{r,omega0,omega_L}`: BarCharts over t of the first case;
//! - `scenario`: TextDocument with the scenario TOML of that step (what `pfclab run` needs).
//!
//! Entity names, the app id and the colours follow the adapter's (`analysis/pz/...`).

use super::compute::{AnalysisView, SimView};
use crate::error::{Error, Result};
use crate::linear::tridiag::C64;
use crate::record::APP_ID;
use rerun::{BarChart, Color, Points2D, Radius, RecordingStream, Scalars, TensorBuffer, TensorData, TextDocument};
use std::path::{Path, PathBuf};

/// The timeline of the session's steps.
pub const DESIGN_ITERATION: &str = "design_iteration";
/// At most this many steps are kept for "save session".
pub const MAX_HISTORY: usize = 500;

/// Where the live stream goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Start a `rerun` viewer (from PATH) and stream to it.
    Spawn,
    /// Stream to a running viewer at this URL (empty: Rerun's default).
    Connect(String),
}

/// One step of the session.
#[derive(Debug, Clone)]
pub struct Step {
    pub analysis: AnalysisView,
    pub sim: SimView,
}

/// The session: the steps so far and, when streaming, the live stream.
#[derive(Default)]
pub struct Session {
    pub steps: Vec<Step>,
    /// Index of the first kept step (older ones were dropped past [`MAX_HISTORY`]).
    pub first: usize,
    live: Option<RecordingStream>,
}

fn ui(r: f32) -> Radius {
    Radius::new_ui_points(r)
}

fn tensor1(v: &[f64]) -> TensorData {
    TensorData::new(vec![v.len() as u64], TensorBuffer::F64(v.to_vec().into()))
}

fn pts(v: &[C64]) -> Vec<(f32, f32)> {
    v.iter().filter(|z| z.norm() < 30.0 && z.re.is_finite() && z.im.is_finite()).map(|z| (z.re as f32, z.im as f32)).collect()
}

fn rerr(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Other(format!("Rerun: {what}: {e}"))
}

/// Logs step `i` (all items at `design_iteration = i`).
pub fn log_step(rec: &RecordingStream, i: usize, s: &Step) -> Result<()> {
    let r = |e: rerun::RecordingStreamError| rerr("logging", e);
    rec.set_time_sequence(DESIGN_ITERATION, i as i64);
    let sc = &s.sim.scenario;
    let params = [
        ("k_fr", s.analysis.kfr),
        ("J2", sc.plant.j2),
        ("J1", sc.plant.j1),
        ("tau_st", sc.friction.tau_st),
        ("tau_co", sc.friction.tau_co),
        ("beta", sc.plant.beta),
        ("n", sc.plant.n as f64),
        ("reduced_order", sc.design.reduced_order as f64),
        ("lambda", sc.controller.lambda),
        ("xi", sc.controller.xi),
        ("k0", sc.controller.k0),
        ("kp", sc.controller.kp),
        ("ti", sc.controller.ti),
        ("t_end", sc.sim.t_end),
        ("rtol", sc.sim.rtol),
    ];
    for (k, v) in params {
        rec.log(format!("params/{k}"), &Scalars::single(v)).map_err(r)?;
    }
    if let Some(c) = s.sim.cases.first() {
        let m = [
            ("omega0_t_rise", c.omega0.t_rise),
            ("omega0_t_settle", c.omega0.t_settle),
            ("omega0_overshoot_pct", Some(c.omega0.overshoot_pct)),
            ("omegaL_overshoot_pct", Some(c.omega_l.overshoot_pct)),
            ("k_final", Some(c.k_final)),
            ("t_adapted", c.t_adapted),
        ];
        for (k, v) in m {
            if let Some(v) = v.filter(|v| v.is_finite()) {
                rec.log(format!("measures/{k}"), &Scalars::single(v)).map_err(r)?;
            }
        }
        rec.log("measures/verdict", &TextDocument::new(c.verdict.clone())).map_err(r)?;
    }
    let a = &s.analysis;
    let mut sets: Vec<(&str, Vec<(f32, f32)>, [u8; 3], f32)> = vec![
        ("plant/poles", pts(&a.poles), [31, 119, 180], 5.0),
        ("plant/zeros", pts(&a.zeros), [44, 160, 44], 5.0),
        ("reduced/poles", pts(&a.reduced_poles), [23, 190, 207], 3.0),
        ("reduced/zeros", pts(&a.reduced_zeros), [188, 189, 34], 3.0),
    ];
    if let Ok(f) = &a.pfc {
        sets.push(("p_tilde/zeros", pts(&f.ptilde_zeros), [214, 39, 40], 4.0));
        sets.push(("pfc/poles", pts(&f.poles), [255, 127, 14], 5.0));
        sets.push(("pfc/zeros", pts(&f.zeros), [148, 103, 189], 5.0));
    }
    for (path, p, color, rad) in sets {
        rec.log(format!("analysis/pz/{path}"), &Points2D::new(p).with_colors([Color::from(color)]).with_radii([ui(rad)])).map_err(r)?;
    }
    // the responses, thinned to ≤ 600 bars
    let stride = s.sim.t.len().div_ceil(600).max(1);
    let t: Vec<f64> = s.sim.t.iter().step_by(stride).copied().collect();
    let w = t.get(1).map_or(0.01, |t1| t1 - t[0]) as f32;
    for (k, v, color) in [("r", &s.sim.r, [127, 127, 127]), ("omega0", &s.sim.omega0, [31, 119, 180]), ("omega_L", &s.sim.omega_l, [214, 39, 40])] {
        let y: Vec<f64> = v.iter().step_by(stride).copied().collect();
        rec.log(
            format!("response/{k}"),
            &BarChart::new(tensor1(&y)).with_abscissa(tensor1(&t)).with_color(Color::from(color)).with_widths(vec![w; t.len()]),
        )
        .map_err(r)?;
    }
    let toml = sc.to_toml().unwrap_or_default();
    rec.log("scenario", &TextDocument::from_markdown(format!("```toml\n{toml}\n```"))).map_err(r)?;
    Ok(())
}

impl Session {
    /// True while a live stream is open.
    pub fn streaming(&self) -> bool {
        self.live.is_some()
    }

    /// Opens the live stream and sends the steps so far.
    pub fn start(&mut self, target: &Target) -> Result<()> {
        let b = rerun::RecordingStreamBuilder::new(APP_ID).recording_name("pfclab gui session");
        let rec = match target {
            Target::Spawn => b.spawn().map_err(|e| {
                rerr(
                    "cannot start the `rerun` viewer",
                    format!("{e}; install it with `pip install rerun-sdk==0.36.3` or `cargo install rerun-cli --version 0.36.3 --locked`, or use \"save session\""),
                )
            })?,
            Target::Connect(url) => {
                let url = if url.trim().is_empty() { rerun::DEFAULT_CONNECT_URL.to_string() } else { url.trim().to_string() };
                b.connect_grpc_opts(url.clone()).map_err(|e| rerr(&format!("cannot connect to {url}"), e))?
            }
        };
        for (k, s) in self.steps.iter().enumerate() {
            log_step(&rec, self.first + k, s)?;
        }
        self.live = Some(rec);
        Ok(())
    }

    /// Closes the live stream (flushed in the background, so an unreachable viewer does not
    /// block the UI).
    pub fn stop(&mut self) {
        if let Some(rec) = self.live.take() {
            std::thread::spawn(move || {
                let _ = rec.flush_with_timeout(std::time::Duration::from_secs(2));
            });
        }
    }

    /// Adds a step; streams it when live. Returns its iteration number.
    pub fn push(&mut self, s: Step) -> Result<usize> {
        let i = self.first + self.steps.len();
        let res = match &self.live {
            Some(rec) => log_step(rec, i, &s),
            None => Ok(()),
        };
        self.steps.push(s);
        if self.steps.len() > MAX_HISTORY {
            self.steps.remove(0);
            self.first += 1;
        }
        res.map(|()| i)
    }

    /// Writes the kept steps to an .rrd file (in a background thread); the result comes
    /// back through the returned handle.
    pub fn save(&self, path: &Path) -> std::thread::JoinHandle<Result<PathBuf>> {
        let steps = self.steps.clone();
        let first = self.first;
        let path = path.to_path_buf();
        std::thread::spawn(move || {
            let io = |e: &dyn std::fmt::Display| Error::Io { path: path.display().to_string(), reason: e.to_string() };
            let rec = rerun::RecordingStreamBuilder::new(APP_ID).recording_name("pfclab gui session").save(&path).map_err(|e| io(&e))?;
            for (k, s) in steps.iter().enumerate() {
                log_step(&rec, first + k, s)?;
            }
            rec.flush_blocking().map_err(|e| io(&e))?;
            rec.finalize_deferred_sinks();
            Ok(path)
        })
    }
}
