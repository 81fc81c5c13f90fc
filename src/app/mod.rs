//! The interactive workbench (egui/eframe): one [`App`] with the edited parameters and the
//! latest results. `App::ui` only draws and sends requests; two worker threads
//! ([`worker`]) recompute and send results back; a newer request supersedes an older one.
//!
//! Layout: controls on the left (scenario, plant, design, controller, signals), the views in
//! the centre (pole–zero map, root locus, Bode, time responses, gain, field heat map,
//! friction curve, measures with the paper's values), a status bar at the bottom.

pub mod bench;
pub mod compute;
mod controls;
pub mod lessons;
pub mod plotcache;
pub mod present;
#[cfg(feature = "web")]
pub mod serving;
pub mod session;
mod views;
pub mod worker;

use crate::error::{Error, Result};
use crate::scenario::bundled::{self, Entry, Origin};
use crate::scenario::Scenario;
use crate::sim::verdict::Verdict;
use compute::{AnalysisView, CaseView, SimView, SlowView, Tol};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use worker::{Msg, Request, Wake, Worker, Workers, LIVE_ATOL, LIVE_RTOL};

/// Which tolerances the simulations use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TolMode {
    /// The scenario's own tolerances (`sim.rtol`, `sim.atol`) for every run, the runs while
    /// a slider is dragged included (the default).
    #[default]
    Accurate,
    /// A fast preview with the live tolerances while a slider is dragged, the accurate run
    /// when it is released.
    FastPreview,
    /// Always the live tolerances.
    Live,
}

impl TolMode {
    /// The tolerances of a run; `dragging` when a slider is held.
    pub fn tol(self, dragging: bool) -> Tol {
        match self {
            TolMode::Live => Tol::Live,
            TolMode::FastPreview if dragging => Tol::Live,
            _ => Tol::Accurate,
        }
    }
}

/// Time from a parameter change to the frame that showed its results.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Latency {
    /// Request id.
    pub id: u64,
    /// Change → analysis views drawn \[ms\].
    pub analysis_ms: Option<f64>,
    /// Change → time responses drawn \[ms\].
    pub sim_ms: Option<f64>,
    /// Change → their verdicts drawn \[ms\].
    pub verdict_ms: Option<f64>,
}

/// The parameters being edited and where they came from.
pub struct Params {
    /// The parameters as edited.
    pub sc: Scenario,
    /// The scenario as loaded (the reset target).
    pub baseline: Scenario,
    /// Where it came from (bundled name or file), if anywhere.
    pub source: Option<Origin>,
    /// The scenarios offered by the picker: the bundled ones, the files of the local
    /// scenario folder (overriding bundled ones of the same name) and the source.
    pub scenario_choices: Vec<Entry>,
    /// Simulation tolerances.
    pub tol_mode: TolMode,
    /// The live tolerances (rtol, atol \[rad/s\]); default [`LIVE_RTOL`], [`LIVE_ATOL`].
    pub live_tol: (f64, f64),
}

/// One kind of result as shown: the value of the newest request that gave one and the
/// error of a newer request, each with its request id.
#[derive(Debug)]
pub(crate) struct Shown<T> {
    value: Option<(u64, T)>,
    error: Option<(u64, String)>,
}

impl<T> Default for Shown<T> {
    fn default() -> Self {
        Self { value: None, error: None }
    }
}

impl<T> Shown<T> {
    /// The newest request whose value or error was taken (0 before any).
    pub(crate) fn newest(&self) -> u64 {
        self.value.as_ref().map_or(0, |v| v.0).max(self.error.as_ref().map_or(0, |e| e.0))
    }

    /// Takes the result of request `id` unless a newer one was taken (true when taken); a
    /// value clears the error.
    pub fn accept(&mut self, id: u64, result: std::result::Result<T, String>) -> bool {
        if id < self.newest() {
            return false;
        }
        match result {
            Ok(v) => {
                self.value = Some((id, v));
                self.error = None;
            }
            Err(e) => self.error = Some((id, e)),
        }
        true
    }

    /// The value shown and its request id.
    pub fn get(&self) -> Option<(u64, &T)> {
        self.value.as_ref().map(|(i, v)| (*i, v))
    }

    /// The value shown.
    pub fn value(&self) -> Option<&T> {
        self.value.as_ref().map(|v| &v.1)
    }

    /// The error of a newer request than the value, if any.
    pub fn error(&self) -> Option<(u64, &str)> {
        self.error.as_ref().map(|(i, e)| (*i, e.as_str()))
    }
}

/// The results shown and what is made of them for drawing.
#[derive(Default)]
struct Results {
    analysis: Shown<AnalysisView>,
    sim: Shown<SimView>,
    slow: Shown<SlowView>,
    /// The field image of the shown simulation as a texture (request id, handle).
    field_tex: Option<(u64, egui::TextureHandle)>,
    /// The time responses decimated to the plots' pixel columns.
    traces: plotcache::TraceCache,
}

/// The background jobs: the workers, the requests sent and answered, the session save.
struct Jobs {
    workers: Workers,
    wake: Arc<Mutex<Option<Wake>>>,
    wake_set: bool,
    /// Id of the latest request sent.
    last_submitted: u64,
    /// Latest request each worker finished ([`Worker::Fast`], [`Worker::Verdict`],
    /// [`Worker::Slow`]).
    done: [u64; 3],
    /// What each worker is running.
    busy: [Option<&'static str>; 3],
    /// A live request went out during a drag: send the accurate one on release.
    needs_final: bool,
    save: Option<std::thread::JoinHandle<Result<PathBuf>>>,
    /// Results applied this frame, to time when they are drawn: (id, submitted, which).
    fresh: Vec<(u64, Instant, Fresh)>,
}

/// Which result of a request was applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fresh {
    Analysis,
    Sim,
    Verdict,
}

fn slot(w: Worker) -> usize {
    match w {
        Worker::Fast => 0,
        Worker::Verdict => 1,
        Worker::Slow => 2,
    }
}

impl Jobs {
    fn done(&self, w: Worker) -> u64 {
        self.done[slot(w)]
    }

    fn idle(&self, w: Worker) -> bool {
        self.done(w) >= self.last_submitted
    }
}

/// The app: parameters being edited, the latest results, the background jobs.
pub struct App {
    /// The parameters being edited.
    pub params: Params,
    results: Results,
    jobs: Jobs,
    latency: Latency,
    /// Where "Export" writes.
    pub export_path: String,
    export_msg: Option<std::result::Result<String, String>>,
    load_msg: Option<String>,
    /// The Rerun session: every simulation shown is a step on `design_iteration` (once its
    /// verdicts are in).
    pub session: session::Session,
    /// Where the live stream goes.
    pub rerun_target: session::Target,
    /// "Serve to browsers": the server of the live stream and its URL.
    #[cfg(feature = "web")]
    pub serving: serving::Serving,
    /// Where "save session" writes.
    pub rrd_path: String,
    rerun_msg: Option<std::result::Result<String, String>>,
    /// The guided lessons ([`lessons`]).
    pub tour: lessons::Tour,
    /// Presenter mode is on ([`present`]).
    pub present: bool,
    want_present: Option<bool>,
    saved_visuals: Option<(f32, egui::Visuals)>,
    /// Where "save views as PNG" writes.
    pub shots: present::Shots,
    /// Anti-aliasing and the window's renderer.
    pub paint: present::Paint,
    /// `pfclab gui --screenshot`: the picture to take once everything is computed.
    exit_shot: Option<present::ExitShot>,
}

impl App {
    /// A new app on `sc` (from `source`), offering the bundled scenarios and those in
    /// `scenario_dir`; sends the first request.
    pub fn new(sc: Scenario, source: Option<Origin>, scenario_dir: &Path) -> Self {
        let (workers, wake) = Workers::start();
        let mut files = bundled::catalogue(scenario_dir).unwrap_or_default();
        if let Some(s) = &source {
            if !files.iter().any(|f| &f.origin == s) {
                let name = match s {
                    Origin::Bundled(n) => n.to_string(),
                    Origin::File(p) => p.display().to_string(),
                };
                files.insert(
                    0,
                    Entry { name, description: sc.description.clone(), origin: s.clone(), overrides_bundled: false },
                );
            }
        }
        let stem = sc.name.clone();
        let mut app = Self {
            params: Params {
                baseline: sc.clone(),
                sc,
                source,
                scenario_choices: files,
                tol_mode: TolMode::default(),
                live_tol: (LIVE_RTOL, LIVE_ATOL),
            },
            results: Results::default(),
            jobs: Jobs {
                workers,
                wake,
                wake_set: false,
                last_submitted: 0,
                done: [0; 3],
                busy: [None; 3],
                needs_final: false,
                save: None,
                fresh: Vec::new(),
            },
            latency: Latency::default(),
            export_path: format!("{}-snapshot.toml", if stem.is_empty() { "pfclab" } else { &stem }),
            export_msg: None,
            load_msg: None,
            session: session::Session::default(),
            rerun_target: session::Target::Spawn,
            #[cfg(feature = "web")]
            serving: serving::Serving::default(),
            rrd_path: "pfclab-session.rrd".into(),
            rerun_msg: None,
            tour: lessons::Tour::new(scenario_dir),
            present: false,
            want_present: None,
            saved_visuals: None,
            shots: present::Shots::default(),
            paint: present::Paint::new(),
            exit_shot: None,
        };
        app.request(false);
        app
    }

    /// Opens a scenario (a file or a bundled name, see [`bundled::resolve`]; default
    /// `scenario1-tracking`) in a new app.
    pub fn open(path: Option<&Path>) -> Result<Self> {
        let (sc, src) = bundled::resolve(path.unwrap_or(Path::new("scenario1-tracking")))?;
        Ok(Self::new(sc, Some(src), Path::new(bundled::LOCAL_DIR)))
    }

    /// The scenario a request for the current parameters carries, and which tolerances it
    /// has ([`TolMode::tol`]; `dragging` when a slider is held).
    pub(crate) fn request_scenario(&self, dragging: bool) -> (Scenario, Tol) {
        let mut s = self.params.sc.clone();
        let tol = self.params.tol_mode.tol(dragging);
        if tol == Tol::Live {
            (s.sim.rtol, s.sim.atol) = self.params.live_tol;
        }
        (s, tol)
    }

    /// Sends the current parameters to the workers; returns the request id. `dragging`: a
    /// slider is held (a fast preview then has the live tolerances).
    pub fn request(&mut self, dragging: bool) -> u64 {
        let id = self.jobs.last_submitted + 1;
        let (scenario, tol) = self.request_scenario(dragging);
        self.jobs.workers.submit(Request { id, scenario, tol, submitted: Instant::now() });
        self.jobs.last_submitted = id;
        // a preview during a drag is followed by the accurate run on release
        self.jobs.needs_final = dragging && tol == Tol::Live && self.params.tol_mode == TolMode::FastPreview;
        id
    }

    /// Replaces the parameters by a scenario (picker, reset) and recomputes.
    pub fn load(&mut self, sc: Scenario, source: Option<Origin>) {
        self.export_path = format!("{}-snapshot.toml", sc.name);
        self.params.baseline = sc.clone();
        self.params.sc = sc;
        self.params.source = source;
        self.request(false);
    }

    /// Takes the workers' messages (called at the start of each frame).
    pub(crate) fn poll(&mut self) {
        while let Ok(m) = self.jobs.workers.rx.try_recv() {
            self.apply(m);
        }
    }

    fn apply(&mut self, m: Msg) {
        let (r, j) = (&mut self.results, &mut self.jobs);
        match m {
            Msg::Busy { id, worker, what } => {
                if id >= j.done.iter().copied().max().unwrap_or(0) || id == j.last_submitted {
                    j.busy[slot(worker)] = Some(what);
                }
            }
            Msg::Idle { id, worker } => {
                let w = slot(worker);
                j.done[w] = j.done[w].max(id);
                if j.done[w] >= j.last_submitted {
                    j.busy[w] = None;
                }
            }
            Msg::Analysis { id, submitted, result } => {
                if !r.analysis.accept(id, result) {
                    return;
                }
                // a simulation error of older parameters no longer applies
                if r.sim.error.as_ref().is_some_and(|e| e.0 < id) {
                    r.sim.error = None;
                }
                j.fresh.push((id, submitted, Fresh::Analysis));
            }
            Msg::Sim { id, submitted, result } => {
                if r.sim.accept(id, result) {
                    j.fresh.push((id, submitted, Fresh::Sim));
                }
            }
            Msg::Verdict { id, submitted, result } => {
                // only the verdicts of the traces shown (older ones are dropped)
                let Some((sid, s)) = r.sim.value.as_mut().map(|(i, s)| (*i, s)) else { return };
                if sid != id {
                    return;
                }
                match result {
                    Ok(v) => s.fill_verdicts(v),
                    Err(e) => s.verdict_error = Some(e),
                }
                j.fresh.push((id, submitted, Fresh::Verdict));
                // one step of the session: the analysis of the same request and the run
                // with its verdicts (the analysis was sent before the verdicts)
                if let Some((_, a)) = r.analysis.get().filter(|a| a.0 == id) {
                    let step = session::Step { analysis: a.clone(), sim: SimView { field: None, ..s.clone() } };
                    // the history keeps the signals, not the field image
                    if let Err(e) = self.session.push(step) {
                        self.rerun_msg = Some(Err(e.to_string()));
                    }
                }
            }
            Msg::Slow { id, view } => {
                r.slow.accept(id, Ok(view));
            }
            Msg::SlowError { id, error } => {
                r.slow.accept(id, Err(error));
            }
        }
    }

    /// True when all workers have finished the latest request.
    pub fn is_idle(&self) -> bool {
        self.fast_idle() && self.jobs.idle(Worker::Slow)
    }

    /// True when the analysis, the simulation and its verdicts of the latest request are in.
    pub fn fast_idle(&self) -> bool {
        self.jobs.idle(Worker::Fast) && self.jobs.idle(Worker::Verdict)
    }

    /// Id of the latest request.
    pub fn last_request(&self) -> u64 {
        self.jobs.last_submitted
    }

    /// The analysis shown (request id and view).
    pub fn shown_analysis(&self) -> Option<(u64, &AnalysisView)> {
        self.results.analysis.get()
    }

    /// The simulation shown (request id and view).
    pub fn shown_sim(&self) -> Option<(u64, &SimView)> {
        self.results.sim.get()
    }

    /// The measures shown in the table.
    pub fn shown_measures(&self) -> Option<&[CaseView]> {
        self.results.sim.value().map(|s| s.cases.as_slice())
    }

    /// The error messages the UI shows, newest state (empty when all is well).
    pub fn messages(&self) -> Vec<String> {
        let r = &self.results;
        let mut m = Vec::new();
        if let Some((_, e)) = r.analysis.error() {
            m.push(format!("parameters: {e}"));
        }
        if let Some(a) = r.analysis.value() {
            if r.analysis.error().is_none() {
                match &a.pfc {
                    Err(e) => m.push(e.clone()),
                    Ok(p) if !p.aspr => m.push(format!(
                        "the design is not ASPR: P_r + F has {}relative degree {} and high-frequency gain {:.4} — λ-tracking is not guaranteed to stabilize",
                        if p.minimum_phase { "" } else { "zeros in the closed RHP, " },
                        p.relative_degree,
                        p.hf_gain
                    )),
                    _ => {}
                }
            }
        }
        if let Some((_, e)) = r.sim.error() {
            m.push(format!("simulation: {e}"));
        }
        if let Some(s) = r.sim.value() {
            for c in &s.cases {
                if let Some(v) = c.verdict.as_ref().filter(|v| v.verdict == Verdict::Diverged) {
                    m.push(format!("simulation of {}: {}", c.name, v.text));
                }
            }
            if let Some(e) = &s.verdict_error {
                m.push(format!("verdict: {e}"));
            }
        }
        if let Some((_, e)) = r.slow.error() {
            m.push(format!("root loci / sweep: {e}"));
        }
        m
    }

    /// The TOML of the parameters of the simulation shown (tolerances included), so that
    /// `pfclab run` on it reproduces the shown measures; None before the first result.
    pub(crate) fn snapshot_toml(&self) -> Option<Result<String>> {
        let s = self.results.sim.value()?;
        Some(s.scenario.to_toml().map(|t| {
            format!(
                "# pfclab gui snapshot of '{}' ({} tolerances: rtol = {:e}, atol = {:e}).\n# `pfclab run` on this file reproduces the measures the app showed.\n{t}",
                s.scenario.name,
                s.tol.label(),
                s.scenario.sim.rtol,
                s.scenario.sim.atol
            )
        }))
    }

    /// Writes `App::snapshot_toml` to `path`.
    pub fn export(&self, path: &Path) -> Result<()> {
        let text = self.snapshot_toml().ok_or_else(|| Error::Usage("nothing simulated yet".into()))??;
        crate::fsio::write_atomic(path, text.as_bytes(), "the scenario export")
    }

    /// Starts writing the session to `path` (background thread); see [`App::save_finished`].
    pub(crate) fn save_session(&mut self, path: &Path) {
        self.rerun_msg = Some(Ok(format!("saving {} steps to {} …", self.session.steps.len(), path.display())));
        self.jobs.save = Some(self.session.save(path));
    }

    /// Picks up a finished save; true when no save is running.
    pub fn save_finished(&mut self) -> bool {
        if self.jobs.save.as_ref().is_some_and(|j| j.is_finished()) {
            if let Some(j) = self.jobs.save.take() {
                self.rerun_msg = Some(match j.join() {
                    Ok(Ok(p)) => Ok(format!(
                        "saved the session ({} steps on `design_iteration`) to {}",
                        self.session.steps.len(),
                        p.display()
                    )),
                    Ok(Err(e)) => Err(e.to_string()),
                    Err(_) => Err("saving the session failed".into()),
                });
            }
        }
        self.jobs.save.is_none()
    }

    /// The Rerun status line shown under the session controls.
    pub fn rerun_message(&self) -> Option<&std::result::Result<String, String>> {
        self.rerun_msg.as_ref()
    }

    /// Latency of the last change whose results were drawn.
    pub fn latency(&self) -> Latency {
        self.latency
    }

    /// The bookkeeping of a frame before anything is drawn: the repaint hook for the
    /// workers, their messages, a finished session save, the field texture, presenter mode
    /// and the lesson keys.
    fn logic(&mut self, ctx: &egui::Context) {
        if !self.jobs.wake_set {
            let c = ctx.clone();
            // one frame per message: egui answers `request_repaint()` with two frames ("to give
            // some things time to settle") and a request with any delay with one; the second
            // frame of a worker's message would find nothing new and run beside the simulation
            // (`pfclab bench --gui` counts the frames)
            if let Ok(mut w) = self.jobs.wake.lock() {
                *w = Some(Arc::new(move || c.request_repaint_after(std::time::Duration::from_nanos(1))));
            }
            self.jobs.wake_set = true;
        }
        self.poll();
        if !self.save_finished() {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
        self.update_texture(ctx);
        self.paint.apply(ctx);
        if let Some(p) = self.want_present.take() {
            self.set_present(ctx, p);
        }
        self.lesson_keys(ctx);
    }

    /// The results applied this frame are now laid out: that is the latency a user sees.
    fn note_drawn(&mut self, ctx: &egui::Context) {
        let now = Instant::now();
        for (id, t, which) in std::mem::take(&mut self.jobs.fresh) {
            let ms = (now - t).as_secs_f64() * 1e3;
            if id != self.latency.id {
                self.latency = Latency { id, ..Latency::default() };
            }
            let (field, what) = match which {
                Fresh::Analysis => (&mut self.latency.analysis_ms, "analysis"),
                Fresh::Sim => (&mut self.latency.sim_ms, "simulation"),
                Fresh::Verdict => (&mut self.latency.verdict_ms, "verdict"),
            };
            *field = Some(ms);
            tracing::info!(target: "pfclab::latency", request = id, view = what, ms, "change drawn");
        }
        if !self.is_idle() {
            // keep the status line moving while the workers run
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
    }

    /// Draws the whole app into `ui` (the eframe window or a test harness).
    pub fn ui_root(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.logic(&ctx);
        // the panels are not filled: the window is cleared to their colour
        // (`eframe::App::clear_color`), and on software OpenGL every pixel painted twice costs
        // the workers time
        let style = ctx.global_style();
        let side = egui::Frame::side_top_panel(&style).fill(egui::Color32::TRANSPARENT);
        let central = egui::Frame::central_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::Panel::bottom("status").frame(side).show(ui, |ui| self.status_bar(ui));
        egui::Panel::top("lessons").frame(side).show(ui, |ui| self.lesson_panel(ui));
        egui::Panel::left("controls").frame(side).resizable(true).default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
        });
        match self.lesson_view_list() {
            Some(v) => egui::CentralPanel::default().frame(central).show(ui, |ui| self.lesson_views(ui, v)),
            None => egui::CentralPanel::default().frame(central).show(ui, |ui| self.views(ui)),
        };
        self.note_drawn(&ctx);
        self.exit_shot_step(&ctx);
    }

    fn update_texture(&mut self, ctx: &egui::Context) {
        let r = &mut self.results;
        let Some((id, s)) = r.sim.get() else { return };
        if r.field_tex.as_ref().is_some_and(|t| t.0 == id) {
            return;
        }
        if let Some(f) = &s.field {
            let img = egui::ColorImage::from_rgba_unmultiplied([f.width, f.height], &f.rgba);
            r.field_tex = Some((id, ctx.load_texture("field", img, egui::TextureOptions::LINEAR)));
        }
    }
}

impl eframe::App for App {
    /// The panels' colour: they are not filled themselves ([`App::ui_root`]).
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.ui_root(ui);
    }
}

/// How to run without a display.
pub const HEADLESS_HINT: &str = "no display found (DISPLAY and WAYLAND_DISPLAY are unset). Without a display use the \
headless commands (`pfclab analyze SCENARIO`, `pfclab run SCENARIO`), or run the app on a virtual display: \
`xvfb-run -a -s \"-screen 0 1600x1000x24\" pfclab gui SCENARIO` (the window is 1600 × 1000)";

/// How the window opens ([`run`]).
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Open lesson N (1-based, see [`lessons::LESSONS`]); it replaces the scenario.
    pub lesson: Option<usize>,
    /// Presenter mode: larger text, fewer and larger views, high contrast.
    pub present: bool,
    /// Anti-aliased lines and shapes on or off; `None`: on unless the window's OpenGL is a
    /// software renderer ([`present::Paint`]).
    pub antialias: Option<bool>,
    /// Once every view of the scenario is computed (the slow worker's thresholds included),
    /// save the window as this PNG and close it (`present::ExitShot`).
    pub screenshot: Option<PathBuf>,
    /// Stream the session to the web browsers of this server from the start.
    #[cfg(feature = "web")]
    pub serve: Option<std::sync::Arc<crate::record::serve::Server>>,
}

impl Options {
    /// A lesson number that names no lesson is an error.
    pub fn validate(&self) -> Result<()> {
        match self.lesson {
            Some(n) if n == 0 || n > lessons::LESSONS.len() => {
                Err(Error::Usage(format!("--lesson {n}: there are lessons 1 … {}", lessons::LESSONS.len())))
            }
            _ => Ok(()),
        }
    }
}

/// Opens the window on the scenario at `path` (a bundled name or a file; default
/// scenario1-tracking), with the glow renderer so that it also runs on software OpenGL. The
/// caller checks that a display is there ([`HEADLESS_HINT`] says what to do otherwise).
pub fn run(path: Option<&Path>, opts: Options) -> Result<()> {
    opts.validate()?;
    #[cfg(feature = "web")]
    let Options { lesson, present, antialias, screenshot, serve } = opts;
    #[cfg(not(feature = "web"))]
    let Options { lesson, present, antialias, screenshot } = opts;
    let mut app = App::open(path)?;
    #[cfg(feature = "web")]
    if let Some(server) = serve {
        app.serving.adopt(server.clone());
        let target = session::Target::Serve(server);
        app.session.start(&target)?;
        app.rerun_target = target;
        app.rerun_msg = Some(Ok("streaming to web browsers".into()));
    }
    if let Some(n) = lesson {
        app.open_lesson(n)?;
    }
    app.request_present(present);
    let shot_result = screenshot.map(|p| {
        let shot = present::ExitShot::new(p.to_path_buf());
        let result = shot.result.clone();
        app.exit_shot = Some(shot);
        result
    });
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1600.0, 1000.0]).with_title("pfclab workbench"),
        renderer: eframe::Renderer::Glow,
        ..Default::default()
    };
    eframe::run_native(
        "pfclab",
        options,
        Box::new(move |cc| {
            use eframe::glow::HasContext;
            // SAFETY: a plain glGetString on the context eframe made current for this call
            let renderer = cc.gl.as_ref().map(|gl| unsafe { gl.get_parameter_string(eframe::glow::RENDERER) });
            app.paint = present::Paint::for_renderer(renderer, antialias);
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| Error::Window(e.to_string()))?;
    match shot_result {
        None => Ok(()),
        Some(r) => match r.lock().ok().and_then(|mut g| g.take()) {
            Some(Ok(_)) => Ok(()),
            Some(Err(e)) => Err(Error::Screenshot(e)),
            None => Err(Error::Screenshot("the window was closed before the picture was taken".into())),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::{compute, App, Msg, Shown, Tol};
    use std::path::Path;
    use std::time::Instant;

    #[test]
    fn the_verdicts_fill_in_the_traces_they_belong_to() {
        let mut sc =
            crate::scenario::Scenario::from_file(Path::new("scenarios/scenario1-tracking.toml")).expect("scenario 1");
        (sc.plant.n, sc.sim.t_end) = (20, 2.0);
        // the app's own workers answer request 1; their messages are never polled here
        let mut app = App::new(sc.clone(), None, Path::new("scenarios"));
        let core = crate::analysis::core(&sc).expect("core");
        let (view, runs) =
            compute::sim_runs(&sc, &compute::sim_plan(&sc, &core), Tol::Accurate, &|| false).expect("sim");
        let verdicts = compute::verdicts(runs, &|| false).expect("verdicts");
        let (name, text) = (view.cases[0].name.clone(), verdicts.cases[0].text.clone());
        let t = Instant::now();
        app.apply(Msg::Sim { id: 10, submitted: t, result: Ok(view.clone()) });
        assert!(app.shown_sim().is_some_and(|s| s.0 == 10 && s.1.verdict_pending()));
        assert_eq!(app.verdict_lines(), vec![format!("{name}: computing…")]);
        // the verdicts of other traces are not put beside these
        app.apply(Msg::Verdict { id: 9, submitted: t, result: Ok(verdicts.clone()) });
        assert_eq!(app.verdict_lines(), vec![format!("{name}: computing…")]);
        app.apply(Msg::Verdict { id: 10, submitted: t, result: Ok(verdicts.clone()) });
        assert_eq!(app.verdict_lines(), vec![format!("{name}: {text}")]);
        assert_eq!(app.shown_measures().and_then(|c| c[0].verdict.as_ref()), Some(&verdicts.cases[0]));
        assert!(app.latency().verdict_ms.is_none(), "drawn only by a frame");
        // newer traces: pending again; a failed verdict says so
        app.apply(Msg::Sim { id: 11, submitted: t, result: Ok(view) });
        assert_eq!(app.verdict_lines(), vec![format!("{name}: computing…")]);
        app.apply(Msg::Verdict { id: 11, submitted: t, result: Err("boom".into()) });
        assert!(app.messages().contains(&"verdict: boom".to_string()), "{:?}", app.messages());
        assert!(!app.shown_sim().is_some_and(|s| s.1.verdict_pending()));
    }

    #[test]
    fn a_result_is_shown_unless_a_newer_one_was() {
        let mut s = Shown::<u32>::default();
        assert!(s.accept(2, Ok(20)));
        assert!(!s.accept(1, Ok(10)), "an older value");
        assert_eq!(s.get(), Some((2, &20)));
        assert!(s.accept(3, Err("bad".into())));
        assert_eq!(
            (s.value(), s.error()),
            (Some(&20), Some((3, "bad"))),
            "the error of newer parameters beside the last value"
        );
        assert!(!s.accept(2, Ok(21)), "older than the error");
        assert!(s.accept(3, Ok(30)), "a piece of the same request");
        assert_eq!((s.get(), s.error()), (Some((3, &30)), None), "a value clears the error");
        assert_eq!(s.newest(), 3);
    }
}
