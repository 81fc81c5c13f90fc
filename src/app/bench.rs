//! `pfclab bench --gui`: the time from a slider change to the frame that draws its results,
//! measured headless on the real [`App`] (its workers, its `ui_root`, egui layout and
//! tessellation; only the GPU upload/paint of a real window is left out).

use super::{App, TolMode};
use crate::error::Result;
use std::fmt::Write;
use std::path::Path;
use std::time::{Duration, Instant};

/// One frame of the app: egui layout and tessellation (no GPU). Returns its wall time [ms],
/// the repaint delay egui asks for afterwards and the triangles it tessellated (what a
/// software OpenGL rasterizes on the CPU).
fn frame(ctx: &egui::Context, app: &mut App) -> (f64, Duration, usize) {
    let t = Instant::now();
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1600.0, 1000.0))),
        ..Default::default()
    };
    let out = ctx.run_ui(input, |ui| app.ui_root(ui));
    let delay = out.viewport_output.get(&egui::ViewportId::ROOT).map_or(Duration::MAX, |v| v.repaint_delay);
    let prims = ctx.tessellate(out.shapes, out.pixels_per_point);
    (t.elapsed().as_secs_f64() * 1e3, delay, triangles(&prims))
}

/// The triangles of a tessellated frame (its meshes; paint callbacks count none).
pub fn triangles(prims: &[egui::ClippedPrimitive]) -> usize {
    prims
        .iter()
        .map(|p| match &p.primitive {
            egui::epaint::Primitive::Mesh(m) => m.indices.len() / 3,
            egui::epaint::Primitive::Callback(_) => 0,
        })
        .sum()
}

/// The event loop of a window, as eframe runs it: a frame when egui asks for one (a worker's
/// `request_repaint` from its thread, or the delay a frame asked for), sleeping in between
/// (a window does not redraw while nothing changed, so the UI thread leaves the cores to the
/// workers), and no frame sooner than 1 ms after the last one began (so that an animation,
/// which asks for a repaint every frame, cannot take a core from the workers; the display's
/// refresh is left out, to time the work and not the phase of a 60 Hz clock).
struct Pacer {
    due: std::sync::Arc<(std::sync::Mutex<Option<Instant>>, std::sync::Condvar)>,
    last: std::cell::Cell<Instant>,
}

/// A frame is due `delay` from now at the latest (an earlier deadline stands).
fn due_within(due: &std::sync::Mutex<Option<Instant>>, delay: Duration) {
    let at = Instant::now() + delay.min(Duration::from_secs(3600));
    if let Ok(mut g) = due.lock() {
        *g = Some(g.map_or(at, |x| x.min(at)));
    }
}

/// The shortest interval between frames.
const REFRESH: Duration = Duration::from_millis(1);

impl Pacer {
    fn new(ctx: &egui::Context) -> Self {
        let due = std::sync::Arc::new((std::sync::Mutex::new(None::<Instant>), std::sync::Condvar::new()));
        let d = due.clone();
        ctx.set_request_repaint_callback(move |info| {
            due_within(&d.0, info.delay);
            d.1.notify_all();
        });
        Pacer { due, last: std::cell::Cell::new(Instant::now()) }
    }

    /// The next frame is due `delay` after this one at the latest.
    fn after(&self, delay: Duration) {
        due_within(&self.due.0, delay);
    }

    /// Sleeps until a frame is due, [`REFRESH`] after the last frame began at the earliest
    /// (at most until `limit`).
    fn wait(&self, limit: Instant) {
        let (m, cv) = &*self.due;
        let Ok(mut g) = m.lock() else { return };
        let earliest = self.last.get() + REFRESH;
        loop {
            let now = Instant::now();
            let until = g.map_or(limit, |x| x.max(earliest).min(limit));
            if until <= now {
                *g = None;
                return;
            }
            match cv.wait_timeout(g, until - now) {
                Ok((x, _)) => g = x,
                Err(_) => return,
            }
        }
    }

    /// One frame, then the delay it asks for noted: its wall time [ms] and triangles.
    fn frame(&self, ctx: &egui::Context, app: &mut App) -> (f64, usize) {
        self.last.set(Instant::now());
        let (ms, delay, tris) = frame(ctx, app);
        self.after(delay);
        (ms, tris)
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NAN, f64::max)
}

/// Moves the k_fr slider `steps` times for each n and each setting of "while dragging"
/// (fast preview with the live tolerances, then accurate with the scenario's own) and reports
/// the change → drawn latencies of the analysis views, of the time responses and of their
/// verdicts (which follow them), and the
/// frame times with a new result and without one (the decimated traces cached).
/// `rtol`, `atol` set the live tolerances (default [`super::worker::LIVE_RTOL`], `LIVE_ATOL`);
/// `antialias`: egui's anti-aliasing on or off ([`super::present::Paint`]).
pub fn gui_latency(
    path: &Path,
    ns: &[usize],
    steps: usize,
    rtol: Option<f64>,
    atol: Option<f64>,
    antialias: bool,
) -> Result<String> {
    gui_latency_with(path, ns, steps, rtol, atol, antialias, &|_| Ok(()))
}

/// [`gui_latency`], with `prepare` called on each app before it is timed (to stream its
/// session, say: `pfclab bench --gui --serve`).
pub fn gui_latency_with(
    path: &Path,
    ns: &[usize],
    steps: usize,
    rtol: Option<f64>,
    atol: Option<f64>,
    antialias: bool,
    prepare: &dyn Fn(&mut App) -> Result<()>,
) -> Result<String> {
    let mut s = String::new();
    let (base, origin) = crate::scenario::bundled::resolve(path)?;
    let live = (rtol.unwrap_or(super::worker::LIVE_RTOL), atol.unwrap_or(super::worker::LIVE_ATOL));
    let _ = writeln!(
        s,
        "slider change → updated plots, '{}' ({} s simulated), {steps} k_fr moves per n; while dragging: preview = live tolerances rtol {:e}, atol {:e}; accurate = the scenario's rtol {:e}, atol {:e}",
        base.name, base.sim.t_end, live.0, live.1, base.sim.rtol, base.sim.atol
    );
    let _ = writeln!(s, "(App worker threads + egui layout and tessellation of the frame that shows the result; no GPU; frames when egui asks for them, as in a window, 1 ms apart at least)");
    let _ = writeln!(s, "(analysis = pole-zero map, Bode, locus, friction drawn; plots = time responses and field drawn too; sim = the worker's simulation stage alone;");
    let _ = writeln!(s, " verdict = the end-state verdicts drawn, which follow the time responses; frame = the frame that draws a new result; idle = a frame without one;");
    let _ = writeln!(s, " tris = the triangles that frame tessellated, anti-aliasing {} (what a software OpenGL rasterizes on the CPU: `pfclab gui --antialias`);", if antialias { "on" } else { "off" });
    let _ = writeln!(s, " each move waits for its verdicts before the next)");
    let _ = writeln!(
        s,
        "{:>9} {:>6} {:>14} {:>14} {:>14} {:>14} {:>10} {:>12} {:>10} {:>10} {:>7}",
        "drag",
        "n",
        "analysis_med",
        "analysis_max",
        "plots_med",
        "plots_max",
        "sim_med",
        "verdict_med",
        "frame_med",
        "idle_med",
        "tris"
    );
    for (mode, word) in [(TolMode::FastPreview, "preview"), (TolMode::Accurate, "accurate")] {
        for &n in ns {
            let mut sc = base.clone();
            sc.plant.n = n;
            sc.validate()?;
            let ctx = egui::Context::default();
            let pacer = Pacer::new(&ctx);
            let mut app = App::new(sc, Some(origin.clone()), Path::new(crate::scenario::bundled::LOCAL_DIR));
            app.params.tol_mode = mode;
            app.params.live_tol = live;
            app.paint.antialias = antialias;
            prepare(&mut app)?;
            // let the first (accurate) run and the slow stage finish
            let t = Instant::now();
            while !app.is_idle() && t.elapsed() < Duration::from_secs(120) {
                pacer.frame(&ctx, &mut app);
                pacer.wait(Instant::now() + Duration::from_millis(100));
            }
            let (mut an, mut pl, mut fr, mut sm, mut idle, mut vd) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let mut tris = Vec::new();
            for i in 0..steps {
                app.params.sc.design.design_slope = -75.0 + 0.5 * (i as f64 + 1.0);
                let id = app.request(true);
                let t = Instant::now();
                let mut drawn = false;
                loop {
                    let (ms, nt) = pacer.frame(&ctx, &mut app);
                    let l = app.latency();
                    if l.id == id && l.sim_ms.is_some() && !drawn {
                        drawn = true;
                        fr.push(ms);
                        tris.push(nt as f64);
                        an.push(l.analysis_ms.unwrap_or(f64::NAN));
                        pl.push(l.sim_ms.unwrap_or(f64::NAN));
                        sm.push(app.shown_sim().map_or(f64::NAN, |x| x.1.stage_ms));
                        idle.push(frame(&ctx, &mut app).0);
                    }
                    let l = app.latency();
                    if l.id == id && l.verdict_ms.is_some() {
                        vd.push(l.verdict_ms.unwrap_or(f64::NAN));
                        break;
                    }
                    if t.elapsed() > Duration::from_secs(60) {
                        let _ = writeln!(s, "n = {n}: no result within 60 s: {:?}", app.messages());
                        break;
                    }
                    pacer.wait(t + Duration::from_secs(61));
                }
            }
            let _ = writeln!(
                s,
                "{:>9} {:>6} {:>11.1} ms {:>11.1} ms {:>11.1} ms {:>11.1} ms {:>7.1} ms {:>9.1} ms {:>7.1} ms {:>7.1} ms {:>7.0}",
                word,
                n,
                median(an.clone()),
                max(&an),
                median(pl.clone()),
                max(&pl),
                median(sm),
                median(vd),
                median(fr),
                median(idle),
                median(tris)
            );
        }
    }
    Ok(s)
}
