//! The left panel: grouped controls. Each control edits `App::params`; a change sends a
//! request (while a slider is dragged with the tolerances of [`super::TolMode`]).

use super::{App, TolMode};
use crate::scenario::{ControllerKind, Disturbance, Linearize, ModeSelection, MotorDamping, Scenario};
use egui::{RichText, Slider, Ui};

/// What the controls did this frame.
#[derive(Default)]
pub(super) struct Touch {
    changed: bool,
    dragging: bool,
    released: bool,
}

impl Touch {
    fn note(&mut self, r: &egui::Response) {
        self.changed |= r.changed();
        self.dragging |= r.dragged();
        self.released |= r.drag_stopped();
    }
}

/// A slider for an f64 with a label and a unit; `log` for ranges over decades.
#[allow(clippy::too_many_arguments)]
fn slider(ui: &mut Ui, t: &mut Touch, v: &mut f64, lo: f64, hi: f64, label: &str, unit: &str, log: bool) {
    let mut s = Slider::new(v, lo..=hi).text(label).logarithmic(log).clamping(egui::SliderClamping::Never);
    if !unit.is_empty() {
        s = s.suffix(format!(" {unit}"));
    }
    if log {
        s = s.smallest_positive(lo.max(1e-12));
    }
    let r = ui.add(s);
    t.note(&r);
}

fn slider_usize(ui: &mut Ui, t: &mut Touch, v: &mut usize, lo: usize, hi: usize, label: &str) {
    let r = ui.add(Slider::new(v, lo..=hi).text(label));
    t.note(&r);
}

fn drag(ui: &mut Ui, t: &mut Touch, v: &mut f64, speed: f64, unit: &str) {
    let r = ui.add(egui::DragValue::new(v).speed(speed).suffix(format!(" {unit}")));
    t.note(&r);
}

fn group(ui: &mut Ui, title: &str, add: impl FnOnce(&mut Ui)) {
    egui::CollapsingHeader::new(RichText::new(title).strong()).default_open(true).show(ui, add);
}

/// One row of radio buttons choosing `v`, after `label` if it is not empty.
fn radios<T: PartialEq + Copy>(ui: &mut Ui, t: &mut Touch, label: &str, v: &mut T, options: &[(T, &str)]) {
    let before = *v;
    ui.horizontal(|ui| {
        if !label.is_empty() {
            ui.label(label);
        }
        for &(o, text) in options {
            ui.radio_value(v, o, text);
        }
    });
    t.changed |= before != *v;
}

/// A labelled one-line text field (a path to write to).
fn path_field(ui: &mut Ui, label: &str, text: &mut String, width: Option<f32>) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        let mut edit = egui::TextEdit::singleline(text);
        if let Some(w) = width {
            edit = edit.desired_width(w);
        }
        ui.add(edit).labelled_by(l.id);
    });
}

/// The outcome of an export or save: a small note, or the error in red.
fn outcome(ui: &mut Ui, msg: &Option<std::result::Result<String, String>>) {
    match msg {
        Some(Ok(m)) => {
            ui.label(RichText::new(m).small());
        }
        Some(Err(m)) => {
            ui.colored_label(egui::Color32::LIGHT_RED, m);
        }
        None => {}
    }
}

impl App {
    /// Draws the controls; sends a request when something changed.
    pub(super) fn controls(&mut self, ui: &mut Ui) {
        let mut t = Touch::default();
        self.scenario_group(ui, &mut t);
        plant_group(ui, &mut t, &mut self.params.sc);
        design_group(ui, &mut t, &mut self.params.sc);
        controller_group(ui, &mut t, &mut self.params.sc);
        signals_group(ui, &mut t, &mut self.params.sc);
        group(ui, "Display", |ui| self.paint_controls(ui));
        // on release: the accurate run, unless the drag runs were accurate and it is the last of them
        if t.released && (t.changed || self.jobs.needs_final) {
            self.request(false);
        } else if t.changed {
            self.request(t.dragging);
        }
    }

    fn scenario_group(&mut self, ui: &mut Ui, t: &mut Touch) {
        group(ui, "Scenario", |ui| {
            let label = |o: &crate::scenario::bundled::Origin| match o {
                crate::scenario::bundled::Origin::Bundled(n) => n.to_string(),
                crate::scenario::bundled::Origin::File(p) => p.display().to_string(),
            };
            let current = self.params.source.as_ref().map_or_else(|| self.params.sc.name.clone(), label);
            let mut pick = None;
            egui::ComboBox::from_label("scenario").selected_text(current).show_ui(ui, |ui| {
                for f in &self.params.scenario_choices {
                    let text = if f.overrides_bundled {
                        format!("{} (local file, overrides the bundled one)", label(&f.origin))
                    } else {
                        label(&f.origin)
                    };
                    if ui
                        .selectable_label(Some(&f.origin) == self.params.source.as_ref(), text)
                        .on_hover_text(&f.description)
                        .clicked()
                    {
                        pick = Some(f.origin.clone());
                    }
                }
            });
            if let Some(f) = pick {
                match f.load() {
                    Ok(s) => {
                        self.load_msg = None;
                        self.load(s, Some(f));
                    }
                    Err(e) => self.load_msg = Some(e.to_string()),
                }
            }
            if let Some(m) = &self.load_msg {
                ui.colored_label(egui::Color32::LIGHT_RED, m);
            }
            if !self.params.sc.description.is_empty() {
                ui.label(RichText::new(&self.params.sc.description).italics().small());
            }
            if ui.button("Reset to the scenario's values").clicked() {
                self.params.sc = self.params.baseline.clone();
                t.changed = true;
            }
            ui.separator();
            ui.label("simulation tolerances: while dragging a slider");
            let live = format!("live (rtol {:e}, atol {:e})", self.params.live_tol.0, self.params.live_tol.1);
            let before = self.params.tol_mode;
            ui.radio_value(&mut self.params.tol_mode, TolMode::Accurate, "accurate (the scenario's rtol, atol)");
            ui.radio_value(
                &mut self.params.tol_mode,
                TolMode::FastPreview,
                format!("fast preview, {live}; accurate on release"),
            );
            ui.radio_value(&mut self.params.tol_mode, TolMode::Live, format!("always {live}, released too"));
            t.changed |= before != self.params.tol_mode;
            slider(ui, t, &mut self.params.live_tol.0, 1e-6, 1e-2, "live rtol", "", true);
            slider(ui, t, &mut self.params.live_tol.1, 1e-7, 1e-2, "live atol", "rad/s", true);
            slider(ui, t, &mut self.params.sc.sim.rtol, 1e-9, 1e-2, "accurate rtol", "", true);
            slider(ui, t, &mut self.params.sc.sim.atol, 1e-10, 1e-2, "accurate atol", "rad/s", true);
            ui.separator();
            path_field(ui, "export to", &mut self.export_path, None);
            if ui.button("Export scenario TOML").on_hover_text("the parameters of the simulation shown, tolerances included: `pfclab run FILE` reproduces its measures").clicked() {
                let p = std::path::PathBuf::from(&self.export_path);
                self.export_msg = Some(match self.export(&p) {
                    Ok(()) => Ok(format!("wrote {} — `pfclab run {}` reproduces the shown measures", p.display(), p.display())),
                    Err(e) => Err(e.to_string()),
                });
            }
            outcome(ui, &self.export_msg);
        });
        self.rerun_group(ui);
    }

    /// Anti-aliasing, and what renders the window ([`super::present::Paint`]).
    fn paint_controls(&mut self, ui: &mut Ui) {
        let soft = self.paint.software();
        ui.checkbox(&mut self.paint.antialias, "anti-aliased lines and shapes").on_hover_text(
            "feathered edges: more than twice the triangles per frame. On a software OpenGL they are rasterized on the CPU, \
             beside the simulation, so there it is off unless `pfclab gui --antialias on`",
        );
        if let Some(r) = &self.paint.renderer {
            let note = if soft { " (software: drawn on the CPU)" } else { "" };
            ui.label(RichText::new(format!("OpenGL renderer: {r}{note}")).small());
        }
    }

    fn rerun_group(&mut self, ui: &mut Ui) {
        use super::session::Target;
        // open from the start when the session is served (`pfclab gui --serve`): the URL and its QR code
        #[cfg(feature = "web")]
        let open = self.serving.server.is_some();
        #[cfg(not(feature = "web"))]
        let open = false;
        egui::CollapsingHeader::new(RichText::new("Rerun").strong()).default_open(open).show(ui, |ui| {
            ui.label(
                RichText::new(format!(
                    "each recompute is a step on `design_iteration` ({} so far)",
                    self.session.first + self.session.steps.len()
                ))
                .small(),
            );
            // 0: spawn a viewer, 1: connect to one, 2: serve to web browsers
            let mut kind = match &self.rerun_target {
                Target::Spawn => 0,
                Target::Connect(_) => 1,
                #[cfg(feature = "web")]
                Target::Serve(_) => 2,
            };
            #[cfg(feature = "web")]
            if self.serving.chosen {
                kind = 2;
            }
            ui.horizontal(|ui| {
                ui.radio_value(&mut kind, 0, "spawn viewer");
                let connect = ui.radio_value(&mut kind, 1, "connect to");
                if kind == 1 {
                    let mut url = match &self.rerun_target {
                        Target::Connect(u) => u.clone(),
                        _ => String::new(),
                    };
                    ui.add(
                        egui::TextEdit::singleline(&mut url).hint_text(rerun::DEFAULT_CONNECT_URL).desired_width(150.0),
                    )
                    .labelled_by(connect.id);
                    self.rerun_target = Target::Connect(url);
                }
            });
            #[cfg(feature = "web")]
            {
                ui.radio_value(&mut kind, 2, "serve to web browsers").on_hover_text(
                    "Rerun's web viewer in any browser with WebGL, nothing to install: the URL and its QR code \
                     show here once streaming is on",
                );
                self.serving.chosen = kind == 2;
                if kind == 2 && self.serving.ui(ui) {
                    // "stop serving": the stream to that server ends with it
                    if matches!(self.rerun_target, Target::Serve(_)) {
                        self.session.stop();
                        self.rerun_target = Target::Spawn;
                    }
                    self.rerun_msg = Some(Ok("stopped serving".into()));
                }
            }
            if kind == 0 {
                self.rerun_target = Target::Spawn;
            }
            let mut on = self.session.streaming();
            if ui.checkbox(&mut on, "stream each recompute to Rerun").changed() {
                if on {
                    self.rerun_msg =
                        Some(match self.stream_target().and_then(|t| self.session.start(&t).map(|()| t)) {
                            Ok(t) => Ok(streaming_to(&t)),
                            Err(e) => Err(e.to_string()),
                        });
                } else {
                    self.session.stop();
                    self.rerun_msg = Some(Ok("stopped streaming".into()));
                }
            }
            path_field(ui, "session file", &mut self.rrd_path, Some(170.0));
            if ui.button("Save session to .rrd").clicked() {
                let p = std::path::PathBuf::from(&self.rrd_path);
                self.save_session(&p);
            }
            outcome(ui, &self.rerun_msg);
        });
    }
}

impl App {
    /// Where a stream started now goes: for "serve to web browsers" the server, started
    /// first if it is not running (a port in use is the error).
    fn stream_target(&mut self) -> crate::Result<super::session::Target> {
        #[cfg(feature = "web")]
        if self.serving.chosen {
            let t = super::session::Target::Serve(self.serving.server()?);
            self.rerun_target = t.clone();
            return Ok(t);
        }
        Ok(self.rerun_target.clone())
    }
}

/// What the Rerun group says once the stream to `t` is open.
fn streaming_to(t: &super::session::Target) -> String {
    match t {
        #[cfg(feature = "web")]
        super::session::Target::Serve(_) => "streaming to web browsers".into(),
        _ => "streaming to Rerun".into(),
    }
}

fn plant_group(ui: &mut Ui, t: &mut Touch, sc: &mut Scenario) {
    group(ui, "Plant", |ui| {
        let options = [(Linearize::DesignSlope, "design slope"), (Linearize::OperatingSpeed, "operating speed")];
        radios(ui, t, "linearize at", &mut sc.design.linearize, &options);
        ui.add_enabled_ui(sc.design.linearize == Linearize::DesignSlope, |ui| {
            slider(ui, t, &mut sc.design.design_slope, -150.0, 30.0, "k_fr", "N m s", false);
        });
        slider(ui, t, &mut sc.design.operating_speed, 0.02, 6.0, "operating speed ω_L", "rad/s", true);
        slider(ui, t, &mut sc.plant.j2, 150.0, 15000.0, "J₂ (load)", "kg m²", true);
        slider(ui, t, &mut sc.plant.j1, 15.0, 1500.0, "J₁ (motor)", "kg m²", true);
        slider(ui, t, &mut sc.friction.tau_st, 0.0, 2000.0, "τ_st", "N m", false);
        slider(ui, t, &mut sc.friction.tau_co, 0.0, 1000.0, "τ_co", "N m", false);
        slider(ui, t, &mut sc.plant.beta, 0.0, 2e4, "β", "N m s", true);
        slider_usize(ui, t, &mut sc.plant.n, 10, 400, "n (grid intervals)");
        let options = [(MotorDamping::Paper, "paper's form"), (MotorDamping::Derived, "derived form")];
        radios(ui, t, "d1", &mut sc.plant.motor_damping, &options);
    });
}

fn design_group(ui: &mut Ui, t: &mut Touch, sc: &mut Scenario) {
    group(ui, "Design (PFC)", |ui| {
        slider_usize(ui, t, &mut sc.design.reduced_order, 1, 12, "reduced order n_r");
        let options = [(ModeSelection::Lowest, "lowest"), (ModeSelection::Dominance, "dominant")];
        radios(ui, t, "keep modes", &mut sc.design.mode_selection, &options);
        let deg: usize = sc.design.ld_factors.iter().map(|f| f.len().saturating_sub(1)).sum();
        ui.label(format!("roots of L_d (degree {deg}; (21) needs 2 n_r − 1 = {})", 2 * sc.design.reduced_order - 1));
        for (i, f) in sc.design.ld_factors.iter_mut().enumerate() {
            match f.len() {
                2 if f[0] != 0.0 => {
                    let mut root = -f[1] / f[0];
                    let r = ui.add(
                        Slider::new(&mut root, -20.0..=2.0).text(format!("L_d real root {}", i + 1)).suffix(" 1/s"),
                    );
                    t.note(&r);
                    if r.changed() {
                        *f = vec![1.0, -root];
                    }
                }
                3 if f[0] != 0.0 && f[2] / f[0] > 0.0 => {
                    let w0 = (f[2] / f[0]).sqrt();
                    let (mut w, mut z) = (w0, f[1] / f[0] / (2.0 * w0));
                    ui.horizontal(|ui| {
                        let r1 = ui.add(Slider::new(&mut z, -0.5..=2.0).text(format!("ζ{}", i + 1)));
                        let r2 = ui.add(
                            Slider::new(&mut w, 0.05..=50.0)
                                .logarithmic(true)
                                .text(format!("ω{}", i + 1))
                                .suffix(" rad/s"),
                        );
                        t.note(&r1);
                        t.note(&r2);
                        if r1.changed() || r2.changed() {
                            *f = vec![1.0, 2.0 * z * w, w * w];
                        }
                    });
                }
                _ => {
                    ui.label(format!("factor {}: {}", i + 1, crate::linear::poly::format(f)));
                }
            }
        }
    });
}

fn controller_group(ui: &mut Ui, t: &mut Touch, sc: &mut Scenario) {
    group(ui, "Controller", |ui| {
        let options =
            [(ControllerKind::Pfc, "PFC + λ-tracking"), (ControllerKind::Pi, "PI"), (ControllerKind::None, "none")];
        radios(ui, t, "", &mut sc.controller.kind, &options);
        match sc.controller.kind {
            ControllerKind::Pfc => {
                slider(ui, t, &mut sc.controller.lambda, 1e-3, 1.0, "λ", "rad/s", true);
                slider(ui, t, &mut sc.controller.xi, 1.0, 1e10, "ξ", "", true);
                slider(ui, t, &mut sc.controller.k0, 0.01, 1e5, "k0", "N m s/rad", true);
                // the spillover remedy: k never below m · k*_full (0 = off, the paper's design)
                slider(ui, t, &mut sc.controller.gain_floor, 0.0, 3.0, "gain floor m (× k*_full)", "", false);
                for p in sc.reference.tp.iter_mut() {
                    let label = format!("T_p from t = {} s", p[0]);
                    slider(ui, t, &mut p[1], 0.05, 20.0, &label, "s", true);
                }
            }
            ControllerKind::Pi => {
                slider(ui, t, &mut sc.controller.kp, 1.0, 1e6, "k_P", "N m s/rad", true);
                slider(ui, t, &mut sc.controller.ti, 0.01, 100.0, "T_I", "s", true);
            }
            ControllerKind::None => {
                ui.label("open loop: u = 0");
            }
        }
    });
}

fn signals_group(ui: &mut Ui, t: &mut Touch, sc: &mut Scenario) {
    group(ui, "Signals", |ui| {
        slider(ui, t, &mut sc.sim.t_end, 1.0, 200.0, "t_end", "s", true);
        ui.label("reference r(t): [from t, r]");
        let mut remove = None;
        egui::Grid::new("steps").num_columns(3).show(ui, |ui| {
            for (i, s) in sc.reference.steps.iter_mut().enumerate() {
                drag(ui, t, &mut s[0], 0.1, "s");
                drag(ui, t, &mut s[1], 0.01, "rad/s");
                if ui.small_button("x").clicked() {
                    remove = Some(i);
                }
                ui.end_row();
            }
        });
        if let Some(i) = remove {
            if sc.reference.steps.len() > 1 {
                sc.reference.steps.remove(i);
                t.changed = true;
            }
        }
        if ui.small_button("+ step").clicked() {
            let last = sc.reference.steps.last().copied().unwrap_or([0.0, 0.0]);
            sc.reference.steps.push([last[0] + 10.0, last[1]]);
            t.changed = true;
        }
        ui.separator();
        slider(ui, t, &mut sc.noise.variance, 0.0, 1e-3, "noise variance σ²", "(rad/s)²", true);
        slider(ui, t, &mut sc.noise.sample_time, 1e-3, 0.1, "noise sample time", "s", true);
        ui.horizontal(|ui| {
            let l = ui.label("noise seed");
            let r = ui.add(egui::DragValue::new(&mut sc.noise.seed)).labelled_by(l.id);
            t.note(&r);
        });
        ui.separator();
        ui.label("disturbance torques: mass, start, width, torque");
        let mut remove = None;
        egui::Grid::new("dist").num_columns(5).show(ui, |ui| {
            for (i, d) in sc.disturbances.iter_mut().enumerate() {
                let mut m = d.mass as f64;
                let r = ui.add(egui::DragValue::new(&mut m).range(1.0..=2.0).speed(0.05).prefix("mass "));
                t.note(&r);
                d.mass = if m >= 1.5 { 2 } else { 1 };
                drag(ui, t, &mut d.start, 0.1, "s");
                drag(ui, t, &mut d.width, 0.01, "s");
                drag(ui, t, &mut d.torque, 10.0, "N m");
                if ui.small_button("x").clicked() {
                    remove = Some(i);
                }
                ui.end_row();
            }
        });
        if let Some(i) = remove {
            sc.disturbances.remove(i);
            t.changed = true;
        }
        if ui.small_button("+ disturbance").clicked() {
            sc.disturbances.push(Disturbance { mass: 2, start: 0.75 * sc.sim.t_end, width: 0.5, torque: 1000.0 });
            t.changed = true;
        }
        if !sc.cases.is_empty() {
            ui.separator();
            ui.label(format!("{} plant variation cases ([[case]]), simulated in parallel", sc.cases.len()));
        }
    });
}
