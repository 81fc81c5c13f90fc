#![cfg(feature = "gui")]
//! The guided lessons and presenter mode, driven headless with egui_kittest like a lecturer
//! would: the lesson buttons, PageDown/PageUp, R, the part buttons and the presenter
//! checkbox. Every step is checked for the scenario it loads, the controller and key
//! parameters it sets, the views it shows and the verdict the lesson bar shows.

mod common;

use common::gui::{harness_of, has_label, label_containing, label_text, live_app, set_slider, settle_until};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use pfclab::app::lessons::{View, LESSONS};
use pfclab::app::App;
use pfclab::scenario::{ControllerKind, Scenario};
use std::time::Duration;

/// The verdict each lesson part shows, by the start of the text after "name: " (one entry
/// per case; easy to update when the verdict words change).
const VERDICTS: [(usize, usize, &str); 9] = [
    (1, 0, "stable"),
    (2, 0, "stable"),
    (3, 0, "stable"),
    (3, 1, "limit-cycle"),
    (4, 0, "spillover"),
    (5, 0, "spillover"),
    (6, 0, "spillover"),
    (7, 0, "spillover"),
    (7, 1, "stable"),
];

fn expected_verdict(lesson: usize, part: usize) -> &'static str {
    VERDICTS.iter().find(|v| v.0 == lesson && v.1 == part).map_or("", |v| v.2)
}

fn harness() -> Harness<'static, App> {
    // start small (the lessons load their own scenarios)
    let mut sc = Scenario::paper();
    sc.plant.n = 20;
    sc.sim.t_end = 1.0;
    let mut h = harness_of(live_app(sc));
    settle(&mut h);
    h
}

/// Steps the UI until the fast worker has answered the latest request and its run is shown
/// (at most 300 s: the long and the nine-case scenarios).
fn settle(h: &mut Harness<'static, App>) {
    settle_until(h, Duration::from_secs(300), |app| {
        app.fast_idle() && app.shown_sim().is_some_and(|s| s.0 == app.last_request())
    });
}

/// The view titles drawn in the central panel.
fn shown_views(h: &Harness<'static, App>) -> Vec<View> {
    View::ALL.into_iter().filter(|v| has_label(h, v.title())).collect()
}

/// `v` in the workbench's order (the order `shown_views` finds them in).
fn in_order(v: &[View]) -> Vec<View> {
    View::ALL.into_iter().filter(|a| v.contains(a)).collect()
}

/// Checks what lesson `n` (1-based), part `part` set and shows.
fn check(h: &Harness<'static, App>, n: usize, part: usize) {
    let app = h.state();
    assert_eq!(app.tour.current, Some((n - 1, part)), "lesson {n}");
    let sc = &app.params.sc;
    let shown = &h.state().shown_sim().expect("a run").1.scenario;
    assert_eq!(shown.name, sc.name, "the run shown is the lesson's");
    match (n, part) {
        (1, _) | (2, _) => {
            assert!(sc.name.starts_with(&format!("lesson-{n}-")), "{}", sc.name);
            assert_eq!(sc.controller.kind, ControllerKind::None);
            assert_eq!(sc.design.design_slope, -75.0);
            assert_eq!(sc.plant.n, 100);
            assert_eq!(sc.sim.t_end, 20.0);
        }
        (3, 0) => {
            assert_eq!(sc.name, "pi-kp405");
            assert_eq!((sc.controller.kind, sc.controller.kp, sc.controller.ti), (ControllerKind::Pi, 405.0, 0.8));
        }
        (3, 1) => {
            assert_eq!(sc.name, "pi-kp2e5");
            assert_eq!((sc.controller.kind, sc.controller.kp), (ControllerKind::Pi, 2e5));
        }
        (4, _) => {
            assert_eq!(sc.name, "paper");
            assert_eq!(
                (sc.controller.kind, sc.design.reduced_order, sc.design.ld_factors.len()),
                (ControllerKind::Pfc, 5, 5)
            );
            let (_, a) = app.shown_analysis().expect("analysis");
            let p = a.pfc.as_ref().expect("the paper's design");
            assert!(p.aspr && p.relative_degree == 1, "P_r + F is ASPR with ν = 1");
            assert!((p.gain - pfclab::paper::PFC_GAIN).abs() < 0.01, "F's gain {} near (24)'s −0.02", p.gain);
        }
        (5, _) => {
            assert_eq!(sc.name, "scenario1-tracking");
            assert_eq!(
                (sc.controller.kind, sc.controller.lambda, sc.controller.xi, sc.controller.k0),
                (ControllerKind::Pfc, 0.1, 1e8, 1.0)
            );
            let c = &app.shown_measures().expect("measures")[0];
            assert!(
                c.measures.k_final > 1e4 && c.measures.k_final < 1e5,
                "k adapts to the order of the paper's 2.25e4: {}",
                c.measures.k_final
            );
        }
        (6, _) => {
            assert_eq!(sc.name, "scenario3-robustness");
            assert_eq!(sc.cases.len(), 9);
            assert_eq!(app.shown_measures().expect("measures").len(), 9);
        }
        (7, 0) => {
            assert_eq!(sc.name, "scenario1-long");
            assert_eq!(sc.sim.t_end, 400.0);
            assert_eq!((sc.controller.kind, sc.controller.gain_floor), (ControllerKind::Pfc, 0.0));
        }
        (7, 1) => {
            assert_eq!(sc.name, "robust-full-order");
            assert_eq!((sc.controller.kind, sc.controller.gain_floor), (ControllerKind::Pfc, 1.2));
        }
        _ => unreachable!(),
    }
    let l = &LESSONS[n - 1];
    assert_eq!(shown_views(h), in_order(l.views), "lesson {n} shows its views");
    assert!(has_label(h, l.title), "the title is shown");
    assert!(!label_containing(h, "Try this: ").is_empty());
    // the verdict line: every case, as the measures have it (the sentence for one case, the
    // word of each for several)
    let cases = app.shown_measures().expect("measures");
    let texts: Vec<&str> = cases.iter().map(|c| c.verdict.as_ref().map_or("(pending)", |v| v.text.as_str())).collect();
    if cases.len() == 1 {
        let v = label_containing(h, "verdict: ");
        assert!(v.contains(&format!("{}: {}", cases[0].name, texts[0])), "{v}");
    } else {
        // (the status bar's "verdicts: idle" is another label that contains the word)
        let v = label_text(h, |v| v.starts_with("verdicts: "));
        for c in cases.iter() {
            let word = c.verdict.as_ref().map_or("(pending)", |v| v.verdict.word());
            assert!(v.contains(&format!("{}: {word}", c.name)), "{v}");
        }
    }
    let want = expected_verdict(n, part);
    assert!(texts.iter().all(|t| t.starts_with(want)), "lesson {n}.{part}: verdicts {texts:?}, expected {want:?}");
}

/// What the lecturer does: press a key or click the button of that label.
#[derive(Clone, Copy)]
enum Do {
    Key(egui::Key),
    Click(&'static str),
}

/// Each step in turn: the lecturer's action, then the check of the lesson (1-based) and part
/// it leads to, once the run is in.
fn walk(h: &mut Harness<'static, App>, steps: &[(Do, usize, usize)]) {
    for &(action, n, part) in steps {
        match action {
            Do::Key(k) => h.key_press(k),
            Do::Click(label) => h.get_by_label(label).click(),
        }
        settle(h);
        check(h, n, part);
    }
}

#[test]
fn lessons_1_to_4_by_buttons_keys_and_parts() {
    let mut h = harness();
    assert_eq!(h.state().tour.current, None);
    assert_eq!(shown_views(&h), View::ALL, "without a lesson: the full workbench");
    walk(&mut h, &[(Do::Click("next >"), 1, 0)]);
    // a slider move, then R: the lesson's values again
    set_slider(&h, "k_fr", 10.0);
    settle(&mut h);
    assert_eq!(h.state().params.sc.design.design_slope, 10.0);
    walk(
        &mut h,
        &[
            (Do::Key(egui::Key::R), 1, 0),
            (Do::Key(egui::Key::PageDown), 2, 0),
            (Do::Key(egui::Key::ArrowRight), 3, 0),
            // the second part of lesson 3: the limit cycle of k_P = 2e5
            (Do::Click("k_P = 2e5 (Fig. 6)"), 3, 1),
            (Do::Click("reset lesson"), 3, 1),
            (Do::Click("next >"), 4, 0),
            (Do::Key(egui::Key::PageUp), 3, 0),
        ],
    );
    // "only the lesson's views" off: the full workbench with the lesson bar
    h.get_by_label("only the lesson's views").click();
    h.run_ok();
    assert_eq!(shown_views(&h), View::ALL);
    h.get_by_label("close").click();
    h.run_ok();
    assert_eq!(h.state().tour.current, None);
}

#[test]
fn lessons_5_to_7_and_the_lesson_picker() {
    let mut h = harness();
    walk(
        &mut h,
        &[
            (Do::Click("5"), 5, 0),
            (Do::Key(egui::Key::PageDown), 6, 0),
            (Do::Key(egui::Key::PageDown), 7, 0),
            // the remedy: the same loop with the gain floor, every case stable
            (Do::Click("remedy: gain floor 1.2 k*_full"), 7, 1),
        ],
    );
    // at the last lesson "next" stays
    h.key_press(egui::Key::PageDown);
    h.run_ok();
    assert_eq!(h.state().tour.current, Some((6, 0)));
}

#[test]
fn open_lesson_checks_the_number_and_a_missing_file_is_a_message() {
    let mut h = harness();
    let e = h.state_mut().open_lesson(8).expect_err("there is no lesson 8");
    assert!(e.to_string().contains("lesson 8: there are lessons 1 … 7"), "{e}");
    assert!(h.state_mut().open_lesson(0).is_err());
    // a working folder without scenario files: the lessons use the scenarios bundled into
    // the binary, so they open from anywhere
    h.state_mut().tour.dir = std::env::temp_dir().join("pfclab-no-such-folder");
    h.state_mut().open_lesson(3).expect("bundled pi-kp405");
    assert_eq!(h.state().params.sc.name, "pi-kp405");
    assert!(h.state().tour.error.is_none());
}

#[test]
fn presenter_mode_zooms_raises_contrast_and_shows_the_lessons_few_views() {
    let mut h = harness();
    let zoom0 = h.ctx.zoom_factor();
    h.state_mut().open_lesson(5).expect("lesson 5");
    settle(&mut h);
    assert_eq!(shown_views(&h), in_order(LESSONS[4].views));
    h.get_by_label("presenter mode").click();
    h.run_ok();
    assert!(h.state().present);
    assert_eq!(h.ctx.zoom_factor(), pfclab::app::present::PRESENT_ZOOM);
    let v = h.ctx.global_style().visuals.clone();
    assert_eq!(v.panel_fill, egui::Color32::BLACK);
    assert_eq!(v.override_text_color, Some(egui::Color32::WHITE));
    assert_eq!(shown_views(&h), in_order(LESSONS[4].present_views), "fewer views");
    assert!(LESSONS[4].present_views.len() < LESSONS[4].views.len());
    // F5 toggles back: the zoom and the visuals of the workbench
    h.key_press(egui::Key::F5);
    h.run_ok();
    assert!(!h.state().present);
    assert_eq!(h.ctx.zoom_factor(), zoom0);
    assert_ne!(h.ctx.global_style().visuals.panel_fill, egui::Color32::BLACK);
    assert_eq!(shown_views(&h), in_order(LESSONS[4].views));
    // presenter mode without a lesson: the default three views
    h.state_mut().close_lesson();
    h.state_mut().request_present(true);
    h.run_ok();
    assert_eq!(shown_views(&h), in_order(&pfclab::app::lessons::DEFAULT_VIEWS));
}
