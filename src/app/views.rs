//! The central views (egui_plot) and the status bar. Drawing only: every number comes from
//! the worker's results.

use super::compute::{AnalysisView, SimView, SlowView};
use super::plotcache::{decimate, Series, TraceCache};
use super::worker::Worker;
use super::App;
use crate::linear::poly::fmt_g;
use crate::linear::tridiag::C64;
use crate::paper;
use crate::scenario::{ControllerKind, Linearize, PaperRun};
use egui::{Color32, RichText, Ui};
use egui_plot::{
    AxisHints, Corner, Legend, Line, MarkerShape, Plot, PlotImage, PlotPoint, PlotPoints, Points, Span, Text, VLine,
};

const RHP: Color32 = Color32::from_rgba_premultiplied(60, 10, 10, 40);
const C_FULL: Color32 = Color32::from_rgb(120, 160, 255);
const C_RED: Color32 = Color32::from_rgb(255, 170, 60);
const C_F: Color32 = Color32::from_rgb(230, 90, 200);
const C_PT: Color32 = Color32::from_rgb(90, 220, 120);
const C_NOW: Color32 = Color32::from_rgb(255, 70, 70);

fn pts(v: &[C64]) -> PlotPoints<'static> {
    v.iter().map(|z| [z.re, z.im]).collect()
}

/// Poles or zeros as markers of `shape` (zeros: `.filled(false)` on the result).
fn marker(name: impl Into<String>, v: &[C64], shape: MarkerShape, radius: f32, color: Color32) -> Points<'static> {
    Points::new(name, pts(v)).shape(shape).radius(radius).color(color)
}

fn lin(x: &[f64], y: &[f64]) -> PlotPoints<'static> {
    x.iter().zip(y).map(|(&a, &b)| [a, b]).collect()
}

fn log10_axis(m: egui_plot::GridMark, _r: &std::ops::RangeInclusive<f64>) -> String {
    let v = m.value;
    if (v - v.round()).abs() < 1e-9 {
        format!("1e{}", v.round() as i64)
    } else {
        String::new()
    }
}

/// An x axis whose tick labels stay readable in a small plot.
fn x_axis(label: &str) -> Vec<AxisHints<'static>> {
    vec![AxisHints::new_x().label(label).label_spacing(34.0..=48.0)]
}

/// An x axis over log10 of the value, labelled in powers of ten.
fn x_log_axis(label: &str) -> Vec<AxisHints<'static>> {
    vec![AxisHints::new_x().label(label).label_spacing(30.0..=44.0).formatter(log10_axis)]
}

fn opt(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.2}"))
}

fn interval(iv: &[(f64, f64)]) -> String {
    if iv.is_empty() {
        return "none".into();
    }
    iv.iter().map(|(a, b)| format!("{} … {}", fmt_g(*a, 4), fmt_g(*b, 4))).collect::<Vec<_>>().join(", ")
}

fn crossing(x: Option<Option<f64>>) -> String {
    match x {
        None => "…".into(),
        Some(None) => "not in range".into(),
        Some(Some(v)) => fmt_g(v, 4),
    }
}

/// A spinner that turns only when the app repaints anyway (every 100 ms while the workers
/// run, and on every result): egui's `Spinner` asks for a repaint every frame, so while the
/// workers are busy (the root loci take seconds) a software-rendered window would paint
/// without pause, on the cores the workers need.
fn busy_mark(ui: &mut Ui) {
    let size = ui.style().spacing.interact_size.y;
    let (rect, response) = ui.allocate_exact_size(egui::vec2(size, size), egui::Sense::hover());
    response.widget_info(|| egui::WidgetInfo::new(egui::accesskit::Role::ProgressIndicator));
    if ui.is_rect_visible(rect) {
        let radius = 0.5 * rect.height().min(rect.width()) - 2.0;
        let start = ui.input(|i| i.time) * std::f64::consts::TAU;
        let points: Vec<egui::Pos2> = (0..16)
            .map(|i| {
                let (sin, cos) = (start + 4.2 * i as f64 / 16.0).sin_cos();
                rect.center() + radius * egui::vec2(cos as f32, sin as f32)
            })
            .collect();
        ui.painter().add(egui::Shape::line(points, egui::Stroke::new(3.0, ui.visuals().strong_text_color())));
    }
}

impl App {
    pub(super) fn status_bar(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            let busy = |w: Worker| {
                self.jobs.busy[super::slot(w)]
                    .filter(|_| !self.jobs.idle(w))
                    .map_or("idle".to_string(), |w| format!("running {w}…"))
            };
            let (fast, verdict, slow) = (busy(Worker::Fast), busy(Worker::Verdict), busy(Worker::Slow));
            if !self.is_idle() {
                busy_mark(ui);
            }
            ui.label(format!("worker: {fast} | verdicts: {verdict} | loci: {slow}"));
            ui.separator();
            let l = self.latency;
            let ms = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.0}"));
            ui.label(format!(
                "last change: analysis drawn in {} ms, simulation in {} ms, verdict in {} ms",
                ms(l.analysis_ms),
                ms(l.sim_ms),
                ms(l.verdict_ms)
            ));
            if let Some(a) = self.results.analysis.value() {
                ui.separator();
                ui.label(format!("core {:.1} ms (n = {})", a.core_ms, a.n));
            }
            if let Some(s) = self.results.sim.value() {
                ui.separator();
                let steps: usize = s.cases.iter().map(|c| c.steps).sum();
                ui.label(format!(
                    "sim {:.0} ms + verdict {} ms, {} steps, {} tolerances (rtol {:e}, atol {:e})",
                    s.stage_ms,
                    ms(s.verdict_ms),
                    steps,
                    s.tol.label(),
                    s.scenario.sim.rtol,
                    s.scenario.sim.atol
                ));
            }
            if let Some(s) = self.results.slow.value() {
                ui.separator();
                ui.label(format!("loci {:.0} ms", s.ms));
            }
        });
    }

    pub(super) fn views(&mut self, ui: &mut Ui) {
        for m in self.messages() {
            ui.colored_label(Color32::from_rgb(255, 110, 110), format!("! {m}"));
        }
        let Some(mut d) = self.drawn() else {
            ui.spinner();
            ui.label("computing…");
            return;
        };
        let avail = ui.available_size();
        let gap = ui.spacing().item_spacing;
        let w = ((avail.x - 2.0 * gap.x) / 3.0).max(150.0);
        let h = ((avail.y - 2.0 * gap.y) / 3.0 - 22.0).max(110.0);
        use super::lessons::View;
        ui.horizontal(|ui| {
            show(ui, &mut d, View::PoleZero, View::PoleZero.title(), w, h);
            show(ui, &mut d, View::RootLocus, "Root locus", w, h);
            show(ui, &mut d, View::Bode, "Bode: full vs reduced", w, h);
        });
        ui.horizontal(|ui| {
            show(ui, &mut d, View::Time, "Time responses", 2.0 * w + gap.x, h);
            show(ui, &mut d, View::Gain, "Gain k(t) (log)", w, h);
        });
        ui.horizontal(|ui| {
            show(ui, &mut d, View::Field, "Shaft speed dφ/dt (z, t)", w, h);
            show(ui, &mut d, View::Friction, "Friction (4) and operating point", w, h);
            show(ui, &mut d, View::Measures, "Measures: pfclab [paper]", w, h);
        });
    }

    /// Draws one view (title and plot) in a `w` × `h` cell: the lessons' and presenter
    /// mode's layouts use it.
    pub(super) fn view(&mut self, ui: &mut Ui, v: super::lessons::View, w: f32, h: f32) {
        if let Some(mut d) = self.drawn() {
            show(ui, &mut d, v, v.title(), w, h);
        }
    }

    /// What the views of one frame draw from; None before the first analysis.
    fn drawn(&mut self) -> Option<Drawn<'_>> {
        let r = &mut self.results;
        Some(Drawn {
            a: r.analysis.value()?,
            sim: r.sim.get(),
            slow: r.slow.value(),
            slow_stale: r.slow.get().is_some_and(|s| s.0 < self.jobs.last_submitted),
            tex: r.field_tex.as_ref().map(|t| t.1.id()),
            traces: &mut r.traces,
            kind: self.params.sc.controller.kind,
            kp: self.params.sc.controller.kp,
        })
    }
}

/// The shown results of one frame, borrowed from the [`App`].
struct Drawn<'a> {
    a: &'a AnalysisView,
    /// The simulation and its request id.
    sim: Option<(u64, &'a SimView)>,
    slow: Option<&'a SlowView>,
    /// The slow results are of older parameters than the latest request.
    slow_stale: bool,
    tex: Option<egui::TextureId>,
    traces: &'a mut TraceCache,
    kind: ControllerKind,
    kp: f64,
}

/// Draws view `v` with `title` in a `w` × `h` cell.
fn show(ui: &mut Ui, d: &mut Drawn<'_>, v: super::lessons::View, title: &str, w: f32, h: f32) {
    use super::lessons::View;
    let (a, slow) = (d.a, d.slow);
    let sim = d.sim.map(|s| s.1);
    match v {
        View::PoleZero => cell(ui, w, h, title, |ui, h| pole_zero(ui, a, sim, w, h)),
        View::RootLocus => cell(ui, w, h, title, |ui, h| root_locus(ui, a, sim, slow, &d.kind, d.kp, w, h)),
        View::Bode => cell(ui, w, h, title, |ui, h| bode(ui, a, w, h)),
        View::Time => cell(ui, w, h, title, |ui, h| time_plot(ui, d.sim, d.traces, w, h)),
        View::Gain => cell(ui, w, h, title, |ui, h| gain_plot(ui, d.sim, d.traces, w, h)),
        View::Field => cell(ui, w, h, title, |ui, h| field_plot(ui, sim, d.tex, w, h)),
        View::Friction => cell(ui, w, h, title, |ui, h| friction_plot(ui, a, w, h)),
        View::Measures => cell(ui, w, h, title, |ui, h| measures(ui, a, sim, slow, d.slow_stale, w, h)),
    }
}

fn cell(ui: &mut Ui, w: f32, h: f32, title: &str, add: impl FnOnce(&mut Ui, f32)) {
    ui.vertical(|ui| {
        ui.set_width(w);
        ui.label(RichText::new(title).strong());
        add(ui, h);
    });
}

fn pole_zero(ui: &mut Ui, a: &AnalysisView, sim: Option<&SimView>, w: f32, h: f32) {
    Plot::new("pz")
        .width(w)
        .height(h)
        .legend(legend(ui, Corner::LeftBottom).background_alpha(0.6))
        .custom_x_axes(x_axis("Re s [1/s]"))
        .show(ui, |p| {
            p.span(Span::new("RHP", 0.0..=1e6).fill(RHP));
            p.points(marker("P poles", &a.poles, MarkerShape::Cross, 4.0, C_FULL));
            p.points(marker("P zeros", &a.zeros, MarkerShape::Circle, 4.0, C_FULL).filled(false));
            p.points(marker("P_r poles", &a.reduced_poles, MarkerShape::Cross, 6.0, C_RED));
            p.points(marker("P_r zeros", &a.reduced_zeros, MarkerShape::Circle, 6.0, C_RED).filled(false));
            if let Ok(f) = &a.pfc {
                p.points(marker("F poles", &f.poles, MarkerShape::Diamond, 5.0, C_F));
                p.points(marker("F zeros", &f.zeros, MarkerShape::Square, 5.0, C_F).filled(false));
                p.points(marker("P_r+F zeros", &f.ptilde_zeros, MarkerShape::Circle, 3.5, C_PT));
            }
            if let Some(v) = sim.and_then(|s| s.cases.first()).and_then(|c| c.verdict.as_ref()) {
                let (st, un): (Vec<C64>, Vec<C64>) = v.cl_poles.iter().partition(|z| z.re < 0.0);
                p.points(marker("closed loop at k_final (full order)", &st, MarkerShape::Plus, 3.0, Color32::GRAY));
                if !un.is_empty() {
                    let name = format!("  unstable: {} mode(s)", v.unstable_modes);
                    p.points(marker(name, &un, MarkerShape::Plus, 5.0, Color32::from_rgb(255, 60, 60)));
                }
            }
        });
}

#[allow(clippy::too_many_arguments)]
fn root_locus(
    ui: &mut Ui,
    a: &AnalysisView,
    sim: Option<&SimView>,
    slow: Option<&SlowView>,
    kind: &ControllerKind,
    kp: f64,
    w: f32,
    h: f32,
) {
    let pi = *kind == ControllerKind::Pi;
    let caption = if pi {
        format!(
            "PI loop (16), full model, over k_P; now k_P = {}: {}",
            fmt_g(kp, 4),
            if a.pi_stable_now { "stable" } else { "UNSTABLE" }
        )
    } else {
        let k = sim
            .filter(|s| s.scenario.controller.kind == ControllerKind::Pfc)
            .and_then(|s| s.cases.first())
            .map(|c| c.measures.k_final);
        format!(
            "reduced P_r+F under u = −k e, k = 1 … 1e8; red: at k(t_end) = {}",
            k.map_or("—".into(), |k| fmt_g(k, 4))
        )
    };
    ui.label(RichText::new(caption).small());
    Plot::new("locus")
        .width(w)
        .height(h - 16.0)
        .legend(legend(ui, Corner::LeftBottom).background_alpha(0.6))
        .custom_x_axes(x_axis("Re s [1/s]"))
        .show(ui, |p| {
            p.span(Span::new("RHP", 0.0..=1e6).fill(RHP));
            if pi {
                if let Some(l) = slow.and_then(|s| s.locus_pi.as_ref()) {
                    let all: Vec<[f64; 2]> = l.iter().flat_map(|(_, v)| v.iter().map(|z| [z.re, z.im])).collect();
                    p.points(Points::new("closed-loop poles over k_P", all).radius(1.5).color(Color32::GRAY));
                }
                p.points(Points::new("at the current k_P", pts(&a.pi_poles_now)).radius(4.0).color(C_NOW));
            } else {
                let all: Vec<[f64; 2]> = a
                    .locus_reduced
                    .iter()
                    .flat_map(|(_, v)| v.iter().filter(|z| z.norm() < 40.0).map(|z| [z.re, z.im]))
                    .collect();
                p.points(Points::new("closed-loop poles over k", all).radius(1.5).color(Color32::GRAY));
                if let Ok(f) = &a.pfc {
                    let open = [a.reduced_poles.clone(), f.poles.clone()].concat();
                    p.points(marker("open-loop poles (k = 0)", &open, MarkerShape::Cross, 5.0, C_RED));
                    p.points(
                        marker("P_r+F zeros (k large)", &f.ptilde_zeros, MarkerShape::Circle, 5.0, C_PT).filled(false),
                    );
                }
                if let Some(s) = sim {
                    let near: Vec<C64> = s.poles_at_k.iter().copied().filter(|z| z.norm() < 40.0).collect();
                    p.points(Points::new("at k(t_end)", pts(&near)).radius(4.0).color(C_NOW));
                }
            }
        });
}

fn bode(ui: &mut Ui, a: &AnalysisView, w: f32, h: f32) {
    let x: Vec<f64> = a.bode_full.omega.iter().map(|w| w.log10()).collect();
    let link = egui::Id::unique("bode-x");
    let hm = h * 0.55;
    // magnitude over phase, on one ω axis
    let plot = |id: &str, height: f32, x_label: &str, y_label: &str| {
        Plot::new(id)
            .width(w)
            .height(height)
            .link_axis(link, [true, false])
            .x_grid_spacer(egui_plot::log_grid_spacer(10))
            .custom_x_axes(x_log_axis(x_label))
            .y_axis_label(y_label)
    };
    plot("bode-mag", hm, "", "|P| [dB]").legend(legend(ui, Corner::RightTop)).show(ui, |p| {
        p.line(trace("full (n)", lin(&x, &a.bode_full.mag_db)).color(C_FULL));
        p.line(trace(format!("reduced (n_r = {})", a.reduced_order), lin(&x, &a.bode_reduced.mag_db)).color(C_RED));
    });
    plot("bode-phase", h - hm - 4.0, "ω [rad/s]", "phase [deg]").show(ui, |p| {
        p.line(trace("full", lin(&x, &a.bode_full.phase_deg)).color(C_FULL));
        p.line(trace("reduced", lin(&x, &a.bode_reduced.phase_deg)).color(C_RED));
    });
}

/// A plot's legend in `corner`. When the UI is zoomed as much as presenter mode zooms it
/// ([`super::present::PRESENT_ZOOM`], or more with ctrl +) it takes the small text style:
/// at the body size, five entries would cover most of the time responses in presenter mode. (A
/// smaller zoom keeps the body size: the small style at 1.1 would read smaller than at 1.)
fn legend(ui: &Ui, corner: Corner) -> Legend {
    let l = Legend::default().position(corner);
    if ui.ctx().zoom_factor() >= super::present::PRESENT_ZOOM - 1e-3 {
        l.text_style(egui::TextStyle::Small)
    } else {
        l
    }
}

/// A line of the plots, stroked as a path through its points. egui_plot would draw a line
/// with two consecutive points within 1 px in x as a band (each 1-px bucket's y range,
/// linear between the buckets' centres), which loses what happens between two buckets: the
/// reference's steps and steep parts of the time responses would have gaps (whole pixel rows
/// without anti-aliasing, faint ones with it), the Bode plot's resonance spikes would be cut
/// short and its phase jumps drawn as dots. The time responses are decimated to the plot's
/// pixel columns already ([`decimate`]: about two points per column), the Bode plot has 400
/// frequencies and the friction curve 601 speeds, so the paths stay short.
fn trace<'a>(name: impl Into<String>, points: impl Into<PlotPoints<'a>>) -> Line<'a> {
    Line::new(name, points).allow_band(false)
}

/// The x span of a trace (for the first frame's decimation).
fn span(t: &[f64]) -> f64 {
    t.last().zip(t.first()).map_or(1.0, |(b, a)| b - a)
}

fn time_plot(ui: &mut Ui, sim: Option<(u64, &SimView)>, traces: &mut TraceCache, w: f32, h: f32) {
    let Some((id, s)) = sim else {
        ui.label("simulating…");
        return;
    };
    let name = s.cases.first().map_or("", |c| c.name.as_str());
    let pfc = s.scenario.controller.kind == ControllerKind::Pfc;
    let columns = w * ui.ctx().pixels_per_point();
    let series = traces.get(Series::Time, id, columns, span(&s.t), |dx| {
        let mut v: Vec<Vec<PlotPoint>> = s.omega0_cases.iter().map(|(_, y)| decimate(&s.t, y, dx)).collect();
        v.extend([&s.r, &s.omega0, &s.omega_l].map(|y| decimate(&s.t, y, dx)));
        if pfc {
            v.push(decimate(&s.t, &s.ytilde, dx));
        }
        v
    });
    let m = s.omega0_cases.len();
    let resp = Plot::new("time")
        .width(w)
        .height(h)
        .legend(legend(ui, Corner::RightBottom))
        .custom_x_axes(x_axis(&format!("t [s]  ({name}, {} tolerances)", s.tol.label())))
        .y_axis_label("[rad/s]")
        .show(ui, |p| {
            let line = move |i: usize| PlotPoints::Borrowed(series.get(i).map_or(&[][..], |v| v.as_slice()));
            // further [[case]]s (Fig. 16): thin lines, one legend entry
            for i in 0..m {
                let c = Color32::from_rgb(90 + (i as u8 % 5) * 30, 110, 160 - (i as u8 % 5) * 20).gamma_multiply(0.8);
                p.line(trace(format!("ω₀ of cases 2…{}", s.cases.len()), line(i)).color(c).width(0.8));
            }
            p.line(trace("r", line(m)).color(Color32::GRAY));
            p.line(trace("ω₀ = dφ₀/dt (motor)", line(m + 1)).color(C_FULL));
            p.line(trace("ω_L = dφ_L/dt (load)", line(m + 2)).color(C_RED));
            if pfc {
                p.line(trace("y + y_F (augmented output)", line(m + 3)).color(C_PT));
            }
            p.vline(VLine::new("measured step", s.scenario.measure_from()).color(Color32::DARK_GRAY));
        });
    traces.shown(Series::Time, resp.transform.bounds().width());
}

fn gain_plot(ui: &mut Ui, sim: Option<(u64, &SimView)>, traces: &mut TraceCache, w: f32, h: f32) {
    let Some((id, s)) = sim else { return };
    let label = if s.scenario.controller.kind == ControllerKind::Pi { "k_P" } else { "k(t)" };
    let columns = w * ui.ctx().pixels_per_point();
    let series = traces.get(Series::Gain, id, columns, span(&s.t), |dx| {
        let lk: Vec<f64> = s.k.iter().map(|k| k.max(1e-12).log10()).collect();
        vec![decimate(&s.t, &lk, dx)]
    });
    let lk = series.first().map_or(&[][..], |v| v.as_slice());
    // the decimation keeps each column's extremes: the range of the kept points is the trace's
    let lo = lk.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let hi = lk.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max).max(paper::K_ADAPTED.log10());
    let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo.floor() - 0.2, hi.ceil() + 0.2) } else { (0.0, 5.0) };
    let resp = Plot::new("gain")
        .width(w)
        .height(h)
        .include_y(lo)
        .include_y(hi)
        .y_grid_spacer(egui_plot::log_grid_spacer(10))
        .y_axis_formatter(log10_axis)
        .custom_x_axes(x_axis("t [s]"))
        .legend(legend(ui, Corner::RightBottom))
        .show(ui, |p| {
            p.line(trace(label, PlotPoints::Borrowed(lk)).color(C_NOW));
            if s.scenario.controller.kind == ControllerKind::Pfc {
                p.line(
                    trace(
                        "paper: k = 2.25e4",
                        lin(&[s.t[0], *s.t.last().unwrap_or(&1.0)], &[paper::K_ADAPTED.log10(); 2]),
                    )
                    .color(Color32::DARK_GRAY),
                );
            }
        });
    traces.shown(Series::Gain, resp.transform.bounds().width());
}

fn field_plot(ui: &mut Ui, sim: Option<&SimView>, tex: Option<egui::TextureId>, w: f32, h: f32) {
    let (Some(s), Some(tex)) = (sim, tex) else {
        ui.label("simulating…");
        return;
    };
    let Some(f) = &s.field else { return };
    ui.label(
        RichText::new(format!(
            "colour: dφ/dt from {:.2} (dark) to {:.2} rad/s (yellow); z = 0 motor, z = L load",
            f.v_range[0], f.v_range[1]
        ))
        .small(),
    );
    let [t0, t1] = f.t_range;
    Plot::new("field").width(w).height(h - 16.0).custom_x_axes(x_axis("t [s]")).y_axis_label("z [m]").show(ui, |p| {
        p.image(PlotImage::new(
            "dφ/dt (z,t)",
            tex,
            PlotPoint::new(0.5 * (t0 + t1), 0.5 * f.length),
            [(t1 - t0) as f32, f.length as f32],
        ));
    });
}

fn friction_plot(ui: &mut Ui, a: &AnalysisView, w: f32, h: f32) {
    let f = &a.friction;
    let [w0, tau0, s0] = f.op;
    ui.label(
        RichText::new(format!(
            "slope of (4) at {:.2} rad/s: {:.2} N m s; linearized with k_fr = {:.2} N m s{}",
            w0,
            s0,
            a.kfr,
            if a.linearize == Linearize::DesignSlope { " (design slope)" } else { "" }
        ))
        .small(),
    );
    Plot::new("friction")
        .width(w)
        .height(h - 16.0)
        .custom_x_axes(x_axis("ω_L [rad/s]"))
        .y_axis_label("τ_fr [N m]")
        .legend(legend(ui, Corner::RightBottom))
        .show(ui, |p| {
            for (lo, hi) in &f.negative {
                p.span(Span::new("negative slope", *lo..=*hi).fill(RHP));
            }
            p.line(trace("τ_fr (4)", PlotPoints::new(f.curve.clone())).color(C_FULL));
            let d = 0.6;
            p.line(
                trace("tangent at the operating point", vec![[w0 - d, tau0 - s0 * d], [w0 + d, tau0 + s0 * d]])
                    .color(Color32::GRAY),
            );
            p.points(Points::new("operating point", vec![[w0, tau0]]).radius(5.0).color(C_NOW));
            if a.linearize == Linearize::DesignSlope {
                if let Some([wd, td]) = f.design_point {
                    let k = a.kfr;
                    p.line(trace("slope k_fr", vec![[wd - 0.3, td - k * 0.3], [wd + 0.3, td + k * 0.3]]).color(C_RED));
                    p.points(Points::new("slope = k_fr here", vec![[wd, td]]).radius(4.0).color(C_RED));
                } else {
                    p.text(Text::new("nodp", PlotPoint::new(w0, tau0), "(4) never has slope k_fr").color(C_RED));
                }
            }
        });
}

/// The crossing/threshold line for the current k_fr (the kittest tests read it).
pub(crate) fn crossing_status(a: &AnalysisView) -> String {
    let zeros = if a.rhp_zeros == 0 {
        format!("zeros: none in the RHP (max Re = {:.4} 1/s)", a.zero_abscissa)
    } else {
        format!("zeros: {} in the RHP (max Re = {:.4} 1/s)", a.rhp_zeros, a.zero_abscissa)
    };
    let poles = if a.rhp_poles == 0 {
        "poles: none in the RHP".to_string()
    } else {
        format!("poles: {} in the RHP", a.rhp_poles)
    };
    format!("at k_fr = {:.3} N m s: {zeros}; {poles}", a.kfr)
}

fn measures(
    ui: &mut Ui,
    a: &AnalysisView,
    sim: Option<&SimView>,
    slow: Option<&SlowView>,
    slow_stale: bool,
    w: f32,
    h: f32,
) {
    egui::ScrollArea::both().id_salt("measures").max_height(h).max_width(w).show(ui, |ui| {
        // the verdict first: word, margin, unstable modes, ripple (the sentence on hover)
        for c in sim.map_or(&[][..], |s| &s.cases[..]) {
            let Some(v) = &c.verdict else {
                // the time responses are in; their verdict follows (or failed)
                let (text, col) = match sim.and_then(|s| s.verdict_error.as_deref()) {
                    Some(e) => (format!("{}: verdict failed: {e}", c.name), Color32::from_rgb(255, 120, 120)),
                    None => (format!("{}: verdict: computing…", c.name), Color32::GRAY),
                };
                ui.label(RichText::new(text).small().strong().italics().color(col));
                continue;
            };
            let col =
                if v.verdict.is_stable() { Color32::from_rgb(120, 220, 120) } else { Color32::from_rgb(255, 120, 120) };
            let margin = match (v.margin, v.k_star_end) {
                (Some(m), Some(ks)) => format!(", k/k*_full = {m:.3} (k*_full = {})", fmt_g(ks, 3)),
                _ => String::new(),
            };
            let fastest = v.fastest.map_or(String::new(), |[sg, w]| {
                format!(", {} unstable, rightmost σ = {sg:+.4} 1/s at {w:.1} rad/s", v.unstable_modes)
            });
            let ripple = v.ripple.as_ref().map_or(String::new(), |(sig, w, a, g)| {
                format!(
                    ", ripple {sig} ±{} at {w:.1} rad/s, σ = {}",
                    fmt_g(*a, 2),
                    g.map_or("—".into(), |g| format!("{g:+.4}"))
                )
            });
            ui.label(
                RichText::new(format!("{}: {}{margin}{fastest}{ripple}", c.name, v.verdict.word().to_uppercase()))
                    .small()
                    .strong()
                    .color(col),
            )
            .on_hover_text(&v.text);
        }
        ui.label(RichText::new(crossing_status(a)).small());
        if slow_stale {
            ui.label(
                RichText::new("crossings, PI interval and k* below: previous parameters, updating…")
                    .small()
                    .italics()
                    .color(Color32::GRAY),
            );
        }
        egui::Grid::new("lin").striped(true).num_columns(3).show(ui, |ui| {
            let mut row = |q: &str, ours: String, theirs: String| {
                ui.label(RichText::new(q).small());
                ui.label(RichText::new(ours).small().strong());
                ui.label(RichText::new(theirs).small());
                ui.end_row();
            };
            row(
                "zero pair enters RHP for k_fr <",
                crossing(slow.and_then(|s| s.zero_crossing_kfr)),
                format!("[{}]", paper::ZERO_CROSSING_KFR),
            );
            row(
                "real pole enters RHP for k_fr <",
                crossing(slow.and_then(|s| s.real_pole_crossing_kfr)),
                format!("[{}]", paper::REAL_POLE_CROSSING_KFR),
            );
            row(
                "complex pole pair enters RHP for k_fr <",
                crossing(slow.and_then(|s| s.complex_pole_crossing_kfr)),
                "[—]".into(),
            );
            row(
                "PI stable k_P (T_I)",
                slow.and_then(|s| s.pi_kp_stable.as_ref()).map_or("…".into(), |iv| interval(iv)),
                format!("[{} … {}]", paper::PI_KP_STABLE[0], paper::PI_KP_STABLE[1]),
            );
            match &a.pfc {
                Ok(f) => {
                    row("F gain", fmt_g(f.gain, 4), format!("[{}]", paper::PFC_GAIN));
                    row(
                        "P_r + F ASPR",
                        format!(
                            "{} (ν = {}, hf {:.4})",
                            if f.aspr { "yes" } else { "NO" },
                            f.relative_degree,
                            f.hf_gain
                        ),
                        "[yes]".into(),
                    );
                }
                Err(_) => row("F", "no design".into(), String::new()),
            }
            let ks = |x: Option<Option<f64>>| match x {
                None => "…".to_string(),
                Some(None) => "none in range".to_string(),
                Some(Some(v)) => format!("k > {}", fmt_g(v, 4)),
            };
            row(
                "k*: P_r + F stable for",
                ks(slow.and_then(|s| s.k_star_reduced)),
                format!("[k > {}]", fmt_g(paper::K_STAR, 3)),
            );
            row("k*: full P + F stable for", ks(slow.and_then(|s| s.k_star_full)), "[—]".into());
            if let Some(Some(r)) = slow.map(|s| s.aspr_full.clone()) {
                row(
                    "full P + F ASPR",
                    r.map_or_else(
                        |e| e,
                        |(ok, re)| format!("{} (max Re z = {:.4})", if ok { "yes" } else { "NO" }, re),
                    ),
                    "[—]".into(),
                );
            }
        });
        ui.separator();
        let Some(s) = sim else { return };
        let table = s.scenario.paper_run == PaperRun::Scenario3;
        let adapt = s.scenario.paper_run != PaperRun::None;
        ui.label(
            RichText::new(format!(
                "after the step at t = {} s (ω₀: rise to 98 %, settle ±2 %, overshoot){}",
                s.scenario.measure_from(),
                if table { "; Table 2 in brackets" } else { "" }
            ))
            .small(),
        );
        egui::Grid::new("sim").striped(true).num_columns(6).show(ui, |ui| {
            for hd in ["case", "rise s", "settle s", "os %", "k_final", "t_adapt s"] {
                ui.label(RichText::new(hd).small().strong());
            }
            ui.end_row();
            for (i, c) in s.cases.iter().enumerate() {
                let p = |v: &[f64; 9]| if table && i < 9 { format!(" [{:.2}]", v[i]) } else { String::new() };
                ui.label(RichText::new(&c.name).small());
                ui.label(
                    RichText::new(format!("{}{}", opt(c.measures.omega0.t_rise), p(&paper::TABLE2_T_RISE))).small(),
                );
                ui.label(
                    RichText::new(format!("{}{}", opt(c.measures.omega0.t_settle), p(&paper::TABLE2_T_SETTLE))).small(),
                );
                ui.label(
                    RichText::new(format!("{:.2}{}", c.measures.omega0.overshoot_pct, p(&paper::TABLE2_OVERSHOOT)))
                        .small(),
                );
                let kp = if adapt && i == 0 { format!(" [{}]", fmt_g(paper::K_ADAPTED, 3)) } else { String::new() };
                ui.label(RichText::new(format!("{}{kp}", fmt_g(c.measures.k_final, 4))).small());
                let tp = if adapt && i == 0 { format!(" [{}]", paper::T_ADAPTED) } else { String::new() };
                ui.label(RichText::new(format!("{}{tp}", opt(c.measures.t_adapted))).small());
                ui.end_row();
            }
        });
    });
}
