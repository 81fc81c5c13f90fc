//! Guided lessons: seven steps along the paper's story (and one past it), each a plain
//! [`Lesson`] value: a title, three to six lines that cite the paper's equations and figures,
//! a "try this" prompt, the scenario(s) it loads and the views it shows. The [`Tour`] holds
//! which lesson is open; [`App::open_lesson`] loads it (`pfclab gui --lesson N`), the panel
//! drawn by `App::lesson_panel` has previous / next / reset buttons and the keys
//! PageUp/PageDown (or ←/→ when no widget has the keyboard) and R.

use super::App;
use crate::error::{Error, Result};
use crate::scenario::bundled::{self, Origin};
use crate::scenario::{ControllerKind, Linearize, Scenario};
use egui::{Key, RichText, Ui};
use std::path::{Path, PathBuf};

/// The views of presenter mode when no lesson is open.
pub const DEFAULT_VIEWS: [View; 3] = [View::Time, View::PoleZero, View::Measures];

/// One of the app's views, as a lesson names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum View {
    /// Poles and zeros of P, P_r, F and P_r + F (Fig. 2 right).
    PoleZero,
    /// Root locus: PI (16) over k_P (Fig. 4) or P̃_r under u = −k e (Fig. 9).
    RootLocus,
    /// Bode diagram, full vs reduced model (Fig. 8).
    Bode,
    /// Time responses r, φ̇₀, φ̇_L, ỹ (Figs. 5, 6, 11, 16).
    Time,
    /// The adaptive gain k(t) (Fig. 11).
    Gain,
    /// The field φ̇(z, t) as a heat map (Fig. 12).
    Field,
    /// The friction curve (4) with the operating point (Fig. 2 left).
    Friction,
    /// Measures and verdicts, pfclab beside the paper.
    Measures,
}

impl View {
    /// Every view, in the order of the full workbench.
    pub const ALL: [View; 8] = [
        View::PoleZero,
        View::RootLocus,
        View::Bode,
        View::Time,
        View::Gain,
        View::Field,
        View::Friction,
        View::Measures,
    ];

    /// The view's title (the heading drawn above it).
    pub fn title(self) -> &'static str {
        match self {
            View::PoleZero => "Pole–zero map (|s| < 30; unstable closed-loop poles < 80)",
            View::RootLocus => "Root locus",
            View::Bode => "Bode: full vs reduced",
            View::Time => "Time responses",
            View::Gain => "Gain k(t) (log)",
            View::Field => "Shaft speed dφ/dt (z, t)",
            View::Friction => "Friction (4) and operating point",
            View::Measures => "Measures: pfclab [paper]",
        }
    }
}

/// Where a lesson's parameters come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A bundled scenario, by name (the file `NAME.toml` in the scenario folder).
    Bundled(&'static str),
    /// The paper's nominal design ([`Scenario::paper`]).
    Nominal,
}

/// One scenario of a lesson: a label for its button, the source and a change applied to it.
#[derive(Debug, Clone, Copy)]
pub struct Part {
    /// Button label, e.g. "k_P = 405 (Fig. 5)".
    pub label: &'static str,
    /// The scenario loaded.
    pub source: Source,
    /// Name given to the loaded scenario when `tweak` changes it (None: keep the file's).
    pub name: Option<&'static str>,
    /// A change to the loaded scenario (identity for most parts).
    pub tweak: fn(&mut Scenario),
}

/// One step of the guided tour.
#[derive(Debug, Clone, Copy)]
pub struct Lesson {
    /// Heading.
    pub title: &'static str,
    /// Three to six lines of explanation, citing the paper's equations and figures.
    pub text: &'static [&'static str],
    /// What to do with the controls and what to watch.
    pub try_this: &'static str,
    /// The scenarios it loads (the first on opening; buttons switch between them).
    pub parts: &'static [Part],
    /// The views shown while the lesson is open.
    pub views: &'static [View],
    /// The fewer, larger views of presenter mode (a subset of `views`).
    pub present_views: &'static [View],
}

fn keep(_: &mut Scenario) {}

fn open_loop(sc: &mut Scenario) {
    sc.controller.kind = ControllerKind::None;
    sc.design.linearize = Linearize::DesignSlope;
    sc.sim.t_end = 20.0;
}

const fn part(label: &'static str, source: Source) -> Part {
    Part { label, source, name: None, tweak: keep }
}

/// The lessons, in order (`--lesson N` opens `LESSONS[N − 1]`).
pub const LESSONS: [Lesson; 7] = [
    Lesson {
        title: "1. The friction curve (4) and its negative slope",
        text: &[
            "The load feels the friction torque τ_fr(ω_L) of (4): Coulomb τ_co, viscous τ_vi, the Stribeck peak τ_st decaying with b_sb.",
            "Where the curve falls (the red band), more speed means less friction. The paper gives a negative slope up to 5 rad/s and unstable operating points at 0.1 … 4 rad/s (Fig. 2, red); (4) with Table 1's values falls over a narrower band, which the friction view shades and pfclab analyze prints.",
            "Linearized there, (10)–(11) get a negative slope k_fr: friction feeds energy into the load instead of damping it.",
            "The paper designs at k_fr = −75 N m s (Table 1), the steepest part of the Stribeck branch.",
        ],
        try_this: "Switch \"linearize at\" to operating speed and move ω_L from 0.05 to 6 rad/s: the tangent turns, and k_fr changes sign where the red band ends. Raise τ_st and watch the dip deepen.",
        parts: &[Part { label: "open loop, paper's plant", source: Source::Nominal, name: Some("lesson-1-friction"), tweak: open_loop }],
        views: &[View::Friction, View::PoleZero, View::Measures],
        present_views: &[View::Friction, View::PoleZero],
    },
    Lesson {
        title: "2. Poles and zeros over k_fr: unstable and non-minimum phase",
        text: &[
            "Measured at the motor (y = ω₀), the shaft–load chain has zeros: the zero dynamics of (10)–(11).",
            "Fig. 2 (right): as k_fr falls, one real pole and one low complex pair of poles and zeros move right; the rest stay.",
            "The paper: zeros in the RHP (non-minimum phase) for k_fr < −5, the real pole for k_fr < −15 (pfclab's numbers in the measures).",
            "Unstable and non-minimum phase at once: a high-gain loop drives the poles into those RHP zeros.",
        ],
        try_this: "Drag k_fr from −75 up to +10 N m s and back: watch the zero pair (circles) cross the imaginary axis; the first line of the measures reads how many zeros and poles are in the RHP.",
        parts: &[Part { label: "open loop, k_fr = −75", source: Source::Nominal, name: Some("lesson-2-poles-zeros"), tweak: open_loop }],
        views: &[View::PoleZero, View::Bode, View::Measures],
        present_views: &[View::PoleZero, View::Measures],
    },
    Lesson {
        title: "3. PI control (16): the root locus of Fig. 4",
        text: &[
            "The cascade's velocity PI (16) with T_I = 0.8 s, closed on ω₀ only (Fig. 3).",
            "Fig. 4: the loop is stable only for k_P ≈ 90 … 1500; k_P = 405 is stable but slow (Fig. 5).",
            "Raising k_P pulls the poles onto the RHP zeros: at k_P = 2e5 the linear loop is unstable,",
            "and the nonlinear plant settles into a friction-induced limit cycle of ω_L while ω₀ looks fine (Fig. 6).",
        ],
        try_this: "Start at k_P = 405, then press \"k_P = 2e5\" (or drag k_P up): watch the red poles in the root locus reach the zeros and ω_L start to stick and slip.",
        parts: &[part("k_P = 405 (Fig. 5)", Source::Bundled("pi-kp405")), part("k_P = 2e5 (Fig. 6)", Source::Bundled("pi-kp2e5"))],
        views: &[View::RootLocus, View::Time, View::Field, View::Measures],
        present_views: &[View::RootLocus, View::Time],
    },
    Lesson {
        title: "4. The parallel compensator (20) and ASPR",
        text: &[
            "PFC: add F(s) = s A(s)/B(s) (18) in parallel, so the controller sees the augmented output y + y_F of P~ = P + F (19).",
            "Solve s D A + M B = L_d (20) by Sylvester's matrix: the zeros of P~ become the roots of L_d, all in the LHP.",
            "On the reduced model P_r (n_r = 5, Fig. 8) with deg L_d = 2 n_r − 1 (21), P~ has relative degree 1 (22) and is ASPR.",
            "The root locus of P~_r (Fig. 9) is stable for all k > k* (paper: 3.2e3): high gain is now safe.",
        ],
        try_this: "Move ζ2 below 0: a root of L_d goes into the RHP and the app reports \"not ASPR\". Change n_r and see the Bode fit and the design fail or recover.",
        parts: &[part("the paper's design (23)–(24)", Source::Bundled("paper"))],
        views: &[View::PoleZero, View::RootLocus, View::Bode, View::Measures],
        present_views: &[View::PoleZero, View::RootLocus],
    },
    Lesson {
        title: "5. λ-tracking: the gain adapts until |e| ≤ λ",
        text: &[
            "u = k(t) e with e = y_r − (y + y_F) (25), (26); k grows as dk/dt = ξ max(|e| − λ, 0)² (27), k(0) = k0.",
            "No model needed, only ASPR and the sign of the high-frequency gain (negative here, so u = −k e).",
            "Scenario 1 (Fig. 11): two pulses adapt k; the paper's k settles at 2.25e4 after ≈ 8.5 s, then the step at 30 s is tracked.",
            "Fig. 12: the whole shaft dφ/dt (z, t) settles, not only the two ends.",
        ],
        try_this: "Move λ from 0.1 to 0.01 and to 0.5: k(t) ends higher or lower and the tracking changes. Try a larger k0 or a smaller ξ (slower adaptation) and watch k(t) and the tracking change.",
        parts: &[part("scenario 1 (Figs. 11, 12)", Source::Bundled("scenario1-tracking"))],
        views: &[View::Time, View::Gain, View::Field, View::Measures],
        present_views: &[View::Time, View::Gain],
    },
    Lesson {
        title: "6. Robustness over the ±50 % box (scenario 3)",
        text: &[
            "The controller is designed once, for the nominal case 1, and kept (Fig. 15).",
            "Cases 2–9 vary the Stribeck peak τ_st and the load inertia J₂ by ±50 % (the corners and edge midpoints of the box).",
            "Fig. 16, Tables 2–3 (60 s): all look stable; rise, settling and overshoot change a little. P~_r stays ASPR over the box.",
            "pfclab's verdict for every case is \"spillover\": the full-order loop at each adapted gain has unstable shaft modes (lesson 7).",
        ],
        try_this: "Read every case's verdict and Table 2 beside it. Then raise τ_st far outside the box (τ_st = 1500) and watch when the design stops working. (Moving J₂ here redesigns F for the new plant; the nominal design on other plants is what pfclab atlas and the robust-full-order scenario show.)",
        parts: &[part("scenario 3, 9 cases (Figs. 15, 16)", Source::Bundled("scenario3-robustness"))],
        views: &[View::Time, View::Measures, View::PoleZero],
        present_views: &[View::Time, View::Measures],
    },
    Lesson {
        title: "7. Beyond the paper: spillover over long horizons",
        text: &[
            "The PFC is designed on the reduced P_r (n_r = 5); the plant is the full-order model (8)–(9).",
            "λ-tracking stops adapting as soon as |e| ≤ λ; the full-order P + F needs k above k*_full, several times more (both in the measures).",
            "So shaft modes above the reduced model's band are unstable at the adapted gain: they grow slowly (the verdict gives σ and ω) — spillover of the neglected modes.",
            "Over a few hundred seconds the ω₀ ripple grows, while |e| stays near λ: y_F cancels most of it in the augmented output y + y_F.",
            "The paper's simulations stop at 60 s (Figs. 11, 12), where this is not yet visible.",
        ],
        try_this: "Watch ω₀ after 200 s and the ripple in the field; compare \"k*: full P + F\" with k_final in the measures (untick \"only the lesson's views\" for the pole–zero map and its red closed-loop poles). Move the gain floor m to 1.2 (k never below 1.2 k*_full): the verdict turns stable. Shorten t_end to 60 s and the paper's design looks clean.",
        parts: &[part("scenario 1 over 400 s", Source::Bundled("scenario1-long")), part("remedy: gain floor 1.2 k*_full", Source::Bundled("robust-full-order"))],
        views: &[View::Time, View::Gain, View::Field, View::Measures],
        present_views: &[View::Time, View::Gain],
    },
];

/// Which lesson is open, and where the bundled scenarios are.
#[derive(Debug, Clone)]
pub struct Tour {
    /// Folder of the bundled scenarios.
    pub dir: PathBuf,
    /// (lesson index, part index) of the open lesson.
    pub current: Option<(usize, usize)>,
    /// The lesson panel shows the lesson's views (else the full workbench).
    pub lesson_views: bool,
    /// Why the last lesson could not be loaded.
    pub error: Option<String>,
}

impl Tour {
    /// No lesson open; scenarios from `dir`.
    pub fn new(dir: &Path) -> Self {
        Self { dir: dir.to_path_buf(), current: None, lesson_views: true, error: None }
    }

    /// The open lesson.
    pub fn lesson(&self) -> Option<&'static Lesson> {
        self.current.map(|(i, _)| &LESSONS[i])
    }
}

/// The scenario of a lesson part, and where it came from: a file of `dir` of that name if
/// there is one, else the scenario bundled into the binary.
pub(crate) fn part_scenario(dir: &Path, p: &Part) -> Result<(Scenario, Option<Origin>)> {
    let (mut sc, file) = match p.source {
        Source::Nominal => (Scenario::paper(), None),
        Source::Bundled(name) => {
            let o = bundled::resolve_origin(Path::new(name), dir)?;
            (o.load()?, Some(o))
        }
    };
    (p.tweak)(&mut sc);
    if let Some(n) = p.name {
        sc.name = n.into();
    }
    Ok((sc, file))
}

impl App {
    /// Opens lesson `n` (1-based) at its first scenario; an error names the lesson number.
    pub fn open_lesson(&mut self, n: usize) -> Result<()> {
        if n == 0 || n > LESSONS.len() {
            return Err(Error::Usage(format!("lesson {n}: there are lessons 1 … {}", LESSONS.len())));
        }
        self.open_part(n - 1, 0)
    }

    /// Opens part `part` of lesson index `i` (0-based) and recomputes.
    pub(crate) fn open_part(&mut self, i: usize, part: usize) -> Result<()> {
        let l = LESSONS.get(i).ok_or_else(|| Error::Usage(format!("lesson {}: no such lesson", i + 1)))?;
        let p = l.parts.get(part).ok_or_else(|| Error::Usage(format!("lesson {}: no part {}", i + 1, part + 1)))?;
        self.tour.current = Some((i, part));
        match part_scenario(&self.tour.dir, p) {
            Ok((sc, file)) => {
                self.tour.error = None;
                self.load(sc, file);
                Ok(())
            }
            Err(e) => {
                let e = Error::Lesson { lesson: i + 1, source: Box::new(e) };
                self.tour.error = Some(e.to_string());
                Err(e)
            }
        }
    }

    /// The next lesson (from none: the first); stays at the last.
    pub(crate) fn next_lesson(&mut self) {
        let i = self.tour.current.map_or(0, |(i, _)| (i + 1).min(LESSONS.len() - 1));
        let _ = self.open_part(i, 0);
    }

    /// The previous lesson; stays at the first.
    pub(crate) fn previous_lesson(&mut self) {
        let i = self.tour.current.map_or(0, |(i, _)| i.saturating_sub(1));
        let _ = self.open_part(i, 0);
    }

    /// Reloads the open lesson part (every slider back to the lesson's values).
    pub(crate) fn reset_lesson(&mut self) {
        if let Some((i, p)) = self.tour.current {
            let _ = self.open_part(i, p);
        }
    }

    /// Closes the tour (the full workbench again; the parameters stay).
    pub fn close_lesson(&mut self) {
        self.tour.current = None;
        self.tour.error = None;
    }

    /// The views the central panel shows: the lesson's (fewer in presenter mode), or None
    /// for the full workbench.
    pub(crate) fn lesson_view_list(&self) -> Option<&'static [View]> {
        match (self.tour.lesson(), self.present) {
            (Some(l), true) => Some(l.present_views),
            (Some(l), false) if self.tour.lesson_views => Some(l.views),
            (None, true) => Some(&DEFAULT_VIEWS),
            _ => None,
        }
    }

    /// Keyboard: PageDown / → next, PageUp / ← previous, R reset (arrows and R only when no
    /// widget has the keyboard focus, so sliders and text fields keep them), F5 presenter mode.
    pub(super) fn lesson_keys(&mut self, ctx: &egui::Context) {
        let free = ctx.memory(|m| m.focused().is_none());
        let (next, prev, reset, present) = ctx.input(|i| {
            (
                i.key_pressed(Key::PageDown) || (free && i.key_pressed(Key::ArrowRight)),
                i.key_pressed(Key::PageUp) || (free && i.key_pressed(Key::ArrowLeft)),
                free && i.key_pressed(Key::R) && !i.modifiers.any(),
                i.key_pressed(Key::F5),
            )
        });
        if next {
            self.next_lesson();
        }
        if prev {
            self.previous_lesson();
        }
        if reset {
            self.reset_lesson();
        }
        if present {
            self.set_present(ctx, !self.present);
        }
    }

    /// The verdict line the lesson panel shows (one line per case): "name: verdict", or
    /// "name: computing…" while the verdict follows the time responses.
    pub(crate) fn verdict_lines(&self) -> Vec<String> {
        let text = |c: &super::CaseView| c.verdict.as_ref().map_or("computing…", |v| v.text.as_str()).to_string();
        self.shown_measures()
            .map(|cs| cs.iter().map(|c| format!("{}: {}", c.name, text(c))).collect())
            .unwrap_or_default()
    }

    /// The verdict word of each case of the shown simulation ("name: word"), `computing…` while
    /// a verdict is pending.
    pub fn verdict_words(&self) -> Vec<String> {
        let word = |c: &super::CaseView| c.verdict.as_ref().map_or("computing…", |v| v.verdict.word()).to_string();
        self.shown_measures()
            .map(|cs| cs.iter().map(|c| format!("{}: {}", c.name, word(c))).collect())
            .unwrap_or_default()
    }

    /// The lesson panel (top of the window): picker, text, "try this", parts, buttons.
    pub(super) fn lesson_panel(&mut self, ui: &mut Ui) {
        let mut action: Option<Box<dyn FnOnce(&mut App)>> = None;
        ui.horizontal_wrapped(|ui| {
            ui.label(RichText::new("Lessons").strong());
            let cur = self.tour.current.map(|c| c.0);
            for (i, l) in LESSONS.iter().enumerate() {
                let short = l.title.split_once(' ').map_or(l.title, |s| s.1);
                let b = ui.selectable_label(cur == Some(i), format!("{}", i + 1)).on_hover_text(short);
                if b.clicked() {
                    action = Some(Box::new(move |a| {
                        let _ = a.open_part(i, 0);
                    }));
                }
            }
            ui.separator();
            if ui.button("< previous").on_hover_text("PageUp or ←").clicked() {
                action = Some(Box::new(|a| a.previous_lesson()));
            }
            if ui.button("next >").on_hover_text("PageDown or →").clicked() {
                action = Some(Box::new(|a| a.next_lesson()));
            }
            if cur.is_some() {
                if ui.button("reset lesson").on_hover_text("R: the lesson's values again").clicked() {
                    action = Some(Box::new(|a| a.reset_lesson()));
                }
                ui.checkbox(&mut self.tour.lesson_views, "only the lesson's views");
                if ui.button("close").clicked() {
                    action = Some(Box::new(|a| a.close_lesson()));
                }
            }
            ui.separator();
            let mut p = self.present;
            if ui
                .checkbox(&mut p, "presenter mode")
                .on_hover_text("F5: larger text, fewer and larger views, high contrast")
                .changed()
            {
                let ctx = ui.ctx().clone();
                action = Some(Box::new(move |a| a.set_present(&ctx, p)));
            }
            if ui.button("save views as PNG").on_hover_text("a screenshot of the window").clicked() {
                let ctx = ui.ctx().clone();
                action = Some(Box::new(move |a| a.request_shot(&ctx)));
            }
            if let Some(m) = self.shot_message() {
                ui.label(RichText::new(m).small());
            }
        });
        if let Some(e) = &self.tour.error {
            ui.colored_label(egui::Color32::LIGHT_RED, e);
        }
        if let Some((i, part)) = self.tour.current {
            let l = &LESSONS[i];
            ui.label(RichText::new(l.title).heading());
            for line in l.text {
                ui.label(*line);
            }
            ui.label(RichText::new(format!("Try this: {}", l.try_this)).italics());
            ui.horizontal_wrapped(|ui| {
                if l.parts.len() > 1 {
                    for (k, p) in l.parts.iter().enumerate() {
                        if ui.selectable_label(k == part, p.label).clicked() && k != part {
                            action = Some(Box::new(move |a| {
                                let _ = a.open_part(i, k);
                            }));
                        }
                    }
                    ui.separator();
                }
                let v = self.verdict_lines();
                if v.is_empty() {
                    ui.label(RichText::new("verdict: simulating…").strong());
                } else if v.len() == 1 {
                    ui.label(RichText::new(format!("verdict: {}", v[0])).strong());
                } else {
                    // several cases: one word each, so that the lesson's views keep their room
                    // (the sentences are on hover and in the measures)
                    let words = self.verdict_words();
                    ui.label(RichText::new(format!("verdicts: {}", words.join(" | "))).strong())
                        .on_hover_text(v.join("\n"));
                }
            });
        }
        if let Some(f) = action {
            f(self);
        }
    }
}
