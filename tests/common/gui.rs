//! The app driven headless with egui_kittest: a harness of the workbench's window size,
//! waits for its workers, and its labels and sliders found through the accessibility tree.

use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::{Harness, Node};
use pfclab::app::{App, TolMode};
use pfclab::scenario::Scenario;
use std::path::Path;
use std::time::Duration;

/// The app on `sc` with the scenarios of the repository, recomputing at the live tolerances
/// while a slider is dragged.
pub fn live_app(sc: Scenario) -> App {
    let mut app = App::new(sc, None, Path::new("scenarios"));
    app.params.tol_mode = TolMode::Live;
    app
}

/// A 1600 × 1000 harness drawing `app` (not stepped yet).
pub fn harness_of(app: App) -> Harness<'static, App> {
    Harness::builder().with_size([1600.0, 1000.0]).build_ui_state(|ui, app: &mut App| app.ui_root(ui), app)
}

/// Steps the UI until `done` holds for the app (at most `limit`), then runs it to rest.
#[track_caller]
pub fn settle_until(h: &mut Harness<'static, App>, limit: Duration, done: impl Fn(&App) -> bool) {
    super::wait_until("the app's workers", limit, || {
        h.step();
        done(h.state())
    });
    h.run_ok();
}

/// The first label (egui puts a label's text into the accesskit value) whose text passes `pred`.
pub fn label_where<'a>(h: &'a Harness<'static, App>, pred: impl Fn(&str) -> bool + 'a) -> Option<Node<'a>> {
    h.query_all_by(move |n| n.role() == egui::Role::Label && n.value().is_some_and(|v| pred(&v))).next()
}

/// The text of the first label that passes `pred`; empty if there is none.
pub fn label_text(h: &Harness<'static, App>, pred: impl Fn(&str) -> bool) -> String {
    label_where(h, pred).and_then(|n| n.accesskit_node().value()).unwrap_or_default()
}

/// The text of the first label that contains `part`; empty if there is none.
pub fn label_containing(h: &Harness<'static, App>, part: &str) -> String {
    label_text(h, |v| v.contains(part))
}

/// Whether a label reads exactly `text`.
pub fn has_label(h: &Harness<'static, App>, text: &str) -> bool {
    label_where(h, |v| v == text).is_some()
}

/// Sets the slider labelled `label` to `v` like a screen reader would.
pub fn set_slider(h: &Harness<'static, App>, label: &str, v: f64) {
    h.get_by_role_and_label(egui::Role::Slider, label).set_value_accesskit(v);
}
