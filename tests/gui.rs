#![cfg(feature = "gui")]
//! The app driven headless with egui_kittest: widgets are found through the accessibility
//! tree by their labels and moved like a user (or a screen reader) would; the worker threads
//! run for real. The scenarios are made small (n, t_end) where the assertion allows.

mod common;

use common::gui::{harness_of, label_containing, label_where, live_app, set_slider, settle_until};
use common::{wait_until, Pfclab, TempDir};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use pfclab::app::compute::Tol;
use pfclab::app::{App, TolMode};
use pfclab::scenario::Scenario;
use std::path::Path;
use std::time::{Duration, Instant};

/// The bound on every wait for the app's workers.
const WAIT: Duration = Duration::from_secs(60);

fn scenario1(n: usize, t_end: f64) -> Scenario {
    let mut sc = common::scenario("scenario1-tracking.toml");
    sc.plant.n = n;
    sc.sim.t_end = t_end;
    sc
}

/// A harness of `app`, stepped until its first result is in.
fn settled(app: App) -> Harness<'static, App> {
    let mut h = harness_of(app);
    settle(&mut h);
    h
}

/// A harness of the app on `sc` at the live tolerances, its first result in.
fn harness(sc: Scenario) -> Harness<'static, App> {
    settled(live_app(sc))
}

/// Steps the UI until the fast worker has answered the latest request.
fn settle(h: &mut Harness<'static, App>) {
    settle_until(h, WAIT, App::fast_idle);
}

/// Presses the pointer on the k_fr slider's rail at the fraction `path[0]` of its width and
/// moves it, held, through the other fractions a frame apart; then waits for the run. Where
/// the pointer is, to release it there.
fn drag_k_fr(h: &mut Harness<'static, App>, path: &[f32]) -> egui::Pos2 {
    let rail = h.get_by_role_and_label(egui::Role::Slider, "k_fr").rect();
    let at = |f: f32| egui::pos2(rail.left() + f * rail.width(), rail.center().y);
    h.hover_at(at(path[0]));
    h.drag_at(at(path[0]));
    for &f in &path[1..] {
        h.step();
        h.hover_at(at(f));
    }
    settle(h);
    at(path[path.len() - 1])
}

#[test]
fn kfr_slider_moves_the_zero_pair_out_of_the_rhp() {
    let mut h = harness(scenario1(40, 2.0));
    // at the paper's −75 N m s the low zero pair is in the RHP (README: it crosses at −0.25)
    let before = label_containing(&h, "at k_fr = ");
    assert!(before.starts_with("at k_fr = -75.000 N m s: zeros: 2 in the RHP"), "{before}");
    let id_before = h.state().shown_analysis().map(|a| a.0).unwrap_or(0);

    set_slider(&h, "k_fr", 10.0);
    h.run_ok();
    assert_eq!(h.state().params.sc.design.design_slope, 10.0, "the slider must set the design slope");
    settle(&mut h);
    let (id_after, a) = h.state().shown_analysis().expect("analysis");
    assert!(id_after > id_before, "moving the slider must trigger a recompute ({id_before} → {id_after})");
    assert_eq!(a.kfr, 10.0);
    // the app's numbers are those of the library on the same parameters
    let core = pfclab::analysis::core(&h.state().params.sc).expect("core");
    let max_re = pfclab::analysis::abscissa(&core.zeros);
    assert!(max_re < 0.0, "with a positive slope all zeros are in the LHP: {max_re}");
    let after = label_containing(&h, "at k_fr = ");
    assert!(after.starts_with("at k_fr = 10.000 N m s: zeros: none in the RHP"), "{after}");
    assert!(after.contains(&format!("max Re = {max_re:.4}")), "{after} vs {max_re}");
    // back below the crossing: the pair returns to the RHP
    set_slider(&h, "k_fr", -1.0);
    settle(&mut h);
    let again = label_containing(&h, "at k_fr = ");
    assert!(again.starts_with("at k_fr = -1.000 N m s: zeros: 2 in the RHP"), "{again}");
}

#[test]
fn invalid_values_show_messages_not_panics() {
    let mut h = harness(scenario1(40, 2.0));
    assert!(h.state().messages().is_empty(), "{:?}", h.state().messages());

    // a non-physical value: the validation error names the key and the value
    set_slider(&h, "τ_co", -10.0);
    settle(&mut h);
    let m = label_containing(&h, "friction.tau_co");
    assert!(m.contains("friction.tau_co = -10: must be a finite number >= 0"), "{m}");
    set_slider(&h, "τ_co", 165.0);
    settle(&mut h);
    assert_eq!(label_containing(&h, "friction.tau_co"), "", "the message must go away");

    // a reduced order that does not fit L_d: the PFC design fails, the analysis stands
    set_slider(&h, "reduced order n_r", 4.0);
    settle(&mut h);
    let m = label_containing(&h, "reduced_order = 4");
    assert!(m.contains("cannot be met with complete conjugate pairs"), "{m:?} {:?}", h.state().messages());
    set_slider(&h, "reduced order n_r", 3.0);
    settle(&mut h);
    let m = label_containing(&h, "L_d has degree");
    assert!(m.contains("L_d has degree 9, but (21) needs degree 5"), "{m:?} {:?}", h.state().messages());
    assert!(
        !label_containing(&h, "the PFC controller needs a design").is_empty(),
        "the simulation must say why it did not run"
    );
    assert!(!label_containing(&h, "at k_fr = ").is_empty(), "the pole–zero analysis must still be shown");
    set_slider(&h, "reduced order n_r", 5.0);
    settle(&mut h);
    assert!(h.state().messages().is_empty(), "stale messages must go: {:?}", h.state().messages());

    // a pair of L_d in the RHP (ζ < 0): P_r + F is not minimum phase, so not ASPR
    set_slider(&h, "ζ2", -0.3);
    settle(&mut h);
    let m = label_containing(&h, "not ASPR");
    assert!(m.contains("zeros in the closed RHP"), "{m}");
    let (_, a) = h.state().shown_analysis().expect("analysis");
    let p = a.pfc.as_ref().expect("the design itself succeeds");
    assert!(!p.aspr && p.ptilde_zeros.iter().any(|z| z.re > 0.0));
}

#[test]
fn exported_toml_reproduces_the_shown_measures_with_pfclab_run() {
    let mut h = harness(scenario1(60, 60.0));
    // change something first, so the export is not just the file we started from
    set_slider(&h, "k0", 10.0);
    settle(&mut h);
    let shown = h.state().shown_measures().expect("measures").to_vec();
    assert_eq!(shown.len(), 1);
    assert!(
        shown[0].measures.k_final > 1e3 && shown[0].measures.omega0.t_rise.is_some(),
        "a non-trivial run: {:?}",
        shown[0]
    );
    assert_eq!(h.state().shown_sim().expect("sim").1.scenario.controller.k0, 10.0);
    let dir = TempDir::new("export");
    let path = dir.join("export.toml");
    h.state_mut().export_path = path.display().to_string();
    h.get_by_label("Export scenario TOML").click();
    h.run_ok();
    let text = std::fs::read_to_string(&path).expect("the export must write the file");
    let live = h.state().params.live_tol;
    let exported = Scenario::from_file(&path).expect("exported scenario");
    assert_eq!((exported.sim.rtol, exported.sim.atol), live, "the live tolerances used must be in the file:\n{text}");
    assert_eq!(exported.controller.k0, 10.0);

    // the library on the file (what `pfclab run` calls): the same measures, to the last bit
    let runs = pfclab::sim::run_scenario(&exported).expect("run");
    let mut again = pfclab::app::compute::case_view(&runs[0]);
    again.wall_ms = shown[0].wall_ms; // the one thing that may differ
    assert_eq!(again, shown[0]);

    // `pfclab run --json` on the file: the same measures. serde_json's default float parser
    // is not correctly rounded (it can be off by one ulp), so the JSON numbers are compared
    // to 1e-14 relative; the exact comparison is the one above.
    let v = Pfclab::new(["run", "--json"]).arg(&path).json();
    let c = &v["cases"][0];
    let close = |x: &serde_json::Value, want: Option<f64>, what: &str| match (x.as_f64(), want) {
        (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-14 * b.abs().max(1e-300), "{what}: {a} vs {b}"),
        (a, b) => assert_eq!(a, b, "{what}"),
    };
    let m0 = &c["metrics"]["omega0"];
    close(&m0["t_rise"], shown[0].measures.omega0.t_rise, "t_rise");
    close(&m0["t_settle"], shown[0].measures.omega0.t_settle, "t_settle");
    close(&m0["overshoot_pct"], Some(shown[0].measures.omega0.overshoot_pct), "overshoot");
    close(&c["metrics"]["omegaL"]["overshoot_pct"], Some(shown[0].measures.omega_l.overshoot_pct), "overshoot L");
    close(&c["k_final"], Some(shown[0].measures.k_final), "k_final");
    close(&c["t_adapted"], shown[0].measures.t_adapted, "t_adapted");
    let verdict = shown[0].verdict.as_ref().expect("the verdict is in once the worker is idle");
    assert_eq!(c["verdict"].as_str(), Some(verdict.verdict.word()));
    assert_eq!(c["verdict_text"].as_str(), Some(verdict.text.as_str()));
    assert_eq!(c["steps"].as_u64(), Some(shown[0].steps as u64));
    // and the measures panel shows the verdict word, nothing pending
    assert!(
        !label_containing(&h, &format!("{}: {}", shown[0].name, verdict.verdict.word().to_uppercase())).is_empty(),
        "the verdict word is shown"
    );
    assert!(label_containing(&h, "verdict: computing").is_empty());
}

#[test]
fn the_time_responses_come_before_their_verdicts() {
    use pfclab::app::worker::{Msg, Request, Workers};
    let sc = scenario1(40, 5.0);
    let (w, _wake) = Workers::start();
    w.submit(Request { id: 1, scenario: sc.clone(), tol: Tol::Accurate, submitted: Instant::now() });
    let mut sim = None;
    let shown = loop {
        match w.rx.recv_timeout(WAIT).expect("a message of the workers") {
            Msg::Sim { id: 1, result, .. } => {
                let s = result.expect("the simulation");
                assert!(
                    s.verdict_pending() && s.cases.iter().all(|c| c.verdict.is_none()),
                    "the traces come without their verdicts"
                );
                sim = Some(s);
            }
            Msg::Verdict { id: 1, result, .. } => {
                let mut s = sim.take().expect("the time responses arrive before their verdicts");
                s.fill_verdicts(result.expect("the verdicts"));
                assert!(!s.verdict_pending());
                break s;
            }
            _ => {}
        }
    };
    // traces, measures and verdict as the library makes them in one go
    let runs = pfclab::sim::run_scenario(&sc).expect("run");
    let mut want = pfclab::app::compute::case_view(&runs[0]);
    want.wall_ms = shown.cases[0].wall_ms;
    assert_eq!(shown.cases, vec![want]);
    assert_eq!(shown.omega0.last(), runs[0].trace.omega0.last());
}

#[test]
fn save_session_writes_each_recompute_as_a_design_iteration() {
    let mut h = harness(scenario1(40, 5.0));
    for k0 in [10.0, 100.0] {
        set_slider(&h, "k0", k0);
        settle(&mut h);
    }
    // the first run and the two slider moves: three design iterations recorded
    assert_eq!(h.state().session.steps.len(), 3);
    let dir = TempDir::new("design-iterations");
    let path = dir.join("iterations.rrd");
    h.state_mut().rrd_path = path.display().to_string();
    h.get_by_label("Rerun").click(); // open the collapsed group
    h.run_ok();
    // the viewer target (not started here); with the URL field shown the accessibility check
    // of the harness still passes: every input has a name
    h.get_by_label("connect to").click();
    h.run_ok();
    assert_eq!(h.state().rerun_target, pfclab::app::session::Target::Connect(String::new()));
    assert!(!h.state().session.streaming());
    h.get_by_label("Save session to .rrd").click();
    wait_until("the save of the .rrd", WAIT, || {
        h.step();
        h.state_mut().save_finished()
    });
    let msg = h.state().rerun_message().cloned();
    assert!(matches!(&msg, Some(Ok(m)) if m.starts_with("saved the session (3 steps")), "{msg:?}");
    let r = pfclab::record::Rrd::open(&path).expect("a readable .rrd");
    assert!(r.timelines().contains(pfclab::app::session::DESIGN_ITERATION), "{:?}", r.timelines());
    // k0 over the iterations: exactly what the slider set, one row per recompute
    assert_eq!(r.scalars("params/k0", "design_iteration"), vec![(0, 1.0), (1, 10.0), (2, 100.0)]);
    let kf: Vec<f64> = h.state().session.steps.iter().map(|s| s.sim.cases[0].measures.k_final).collect();
    let logged: Vec<f64> = r.scalars("measures/k_final", "design_iteration").into_iter().map(|x| x.1).collect();
    assert_eq!(logged, kf);
    assert_eq!(r.positions("analysis/pz/plant/poles", Some("design_iteration")).len(), 3);
}

#[test]
fn dragging_uses_live_tolerances_and_release_the_accurate_ones() {
    let mut app = live_app(scenario1(40, 5.0));
    app.params.tol_mode = TolMode::FastPreview;
    let mut h = settled(app);
    assert_eq!(h.state().shown_sim().expect("sim").1.tol, Tol::Accurate, "the first run is accurate");
    let end = drag_k_fr(&mut h, &[0.3, 0.5, 0.7]);
    // still held: the shown run has the live tolerances, and the export would say so
    let (_, s) = h.state().shown_sim().expect("sim");
    assert_eq!(s.tol, Tol::Live);
    assert_eq!((s.scenario.sim.rtol, s.scenario.sim.atol), h.state().params.live_tol);
    let held = h.state().params.sc.design.design_slope;
    assert!(held > -75.0 && held < 30.0, "the drag moved k_fr: {held}");
    assert_eq!(s.scenario.design.design_slope, held, "the live run is of the value under the pointer");
    h.drop_at(end);
    settle(&mut h);
    let (_, s) = h.state().shown_sim().expect("sim");
    assert_eq!(s.tol, Tol::Accurate, "on release the accurate run follows");
    assert_eq!((s.scenario.sim.rtol, s.scenario.sim.atol), (1e-6, 1e-7));
    assert_eq!(s.scenario.design.design_slope, held);
}

#[test]
fn dragging_uses_the_scenarios_tolerances_by_default_and_release_sends_nothing_more() {
    let app = App::new(scenario1(40, 5.0), None, Path::new("scenarios"));
    assert_eq!(app.params.tol_mode, TolMode::Accurate, "accurate while dragging is the default");
    let mut h = settled(app);
    let end = drag_k_fr(&mut h, &[0.3, 0.6]);
    let (id, s) = h.state().shown_sim().expect("sim");
    assert_eq!(s.tol, Tol::Accurate, "a run during the drag");
    assert_eq!((s.scenario.sim.rtol, s.scenario.sim.atol), (1e-6, 1e-7), "with the scenario's own tolerances");
    let held = h.state().params.sc.design.design_slope;
    assert!(held > -75.0 && held < 30.0, "the drag moved k_fr: {held}");
    assert_eq!(s.scenario.design.design_slope, held);
    let before = h.state().last_request();
    assert_eq!(id, before, "the run of the value under the pointer is shown");
    h.drop_at(end);
    settle(&mut h);
    assert_eq!(
        h.state().last_request(),
        before,
        "the run under the pointer was already accurate: no second run on release"
    );
    assert_eq!(h.state().shown_sim().expect("sim").1.scenario.design.design_slope, held);
}

/// `pfclab gui NAME`: the app resolves a scenario name like the CLI, and its picker offers
/// every scenario once (here, in the checkout, each as the local file that overrides the
/// bundled copy); an empty folder leaves the bundled set.
#[test]
fn the_app_opens_a_name_and_offers_the_catalogue() {
    use pfclab::scenario::bundled::{self, Origin};
    let app = App::open(Some(Path::new("pi-kp2e5"))).expect("open by name");
    assert_eq!(app.params.sc.controller.kp, 2e5);
    assert_eq!(app.params.source, Some(Origin::File(Path::new("scenarios/pi-kp2e5.toml").to_path_buf())));
    assert_eq!(app.params.scenario_choices.len(), common::repo_scenarios().len());
    assert!(app.params.scenario_choices.iter().all(|e| e.overrides_bundled));
    let empty = TempDir::new("empty");
    let app2 = App::new(Scenario::paper(), Some(Origin::Bundled("paper")), &empty);
    assert_eq!(app2.params.scenario_choices.len(), bundled::bundled_names().len());
    assert!(app2
        .params
        .scenario_choices
        .iter()
        .all(|e| matches!(e.origin, Origin::Bundled(_)) && !e.description.is_empty()));
    let e = App::open(Some(Path::new("no-such-scenario"))).err().expect("unknown name").to_string();
    assert!(e.contains("scenario1-tracking"), "{e}");
}

/// One frame of `app` on a plain context (as `pfclab bench --gui` runs it): the shapes it
/// drew (nested lists flattened) and the triangles they tessellate to.
fn frame_shapes(ctx: &egui::Context, app: &mut App) -> (Vec<egui::Shape>, usize) {
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1600.0, 1000.0))),
        ..Default::default()
    };
    let out = ctx.run_ui(input, |ui| app.ui_root(ui));
    let mut flat = Vec::new();
    let mut todo: Vec<egui::Shape> = out.shapes.iter().map(|c| c.shape.clone()).collect();
    while let Some(s) = todo.pop() {
        match s {
            egui::Shape::Vec(v) => todo.extend(v),
            s => flat.push(s),
        }
    }
    let tris = pfclab::app::bench::triangles(&ctx.tessellate(out.shapes, out.pixels_per_point));
    (flat, tris)
}

/// The plots' lines are stroked as paths, never as egui_plot's bands (which lose the steps of
/// r, steep parts of the time responses and the Bode plot's spikes); turning anti-aliasing
/// off (`pfclab gui --antialias off`, the default on a software OpenGL) reaches egui's
/// tessellator and leaves well under half the triangles.
#[test]
fn plot_lines_are_paths_and_antialiasing_off_cuts_the_triangles() {
    let mut app = live_app(scenario1(60, 20.0));
    let ctx = egui::Context::default();
    wait_until("the first run", WAIT, || {
        let done = app.is_idle() && app.shown_sim().is_some();
        if !done {
            frame_shapes(&ctx, &mut app);
        }
        done
    });
    let (shapes, tris_aa) = frame_shapes(&ctx, &mut app);
    let bands = shapes.iter().filter(|s| matches!(s, egui::Shape::Band(_))).count();
    let long_paths = shapes.iter().filter(|s| matches!(s, egui::Shape::Path(p) if p.points.len() > 300)).count();
    assert_eq!(bands, 0, "no band shapes");
    // the Bode plot's two magnitude and two phase lines (400 frequencies), the time responses
    // (r, ω₀, ω_L, ỹ: 2 000 samples each, decimated) and the gain
    assert!(long_paths >= 8, "{long_paths} paths of more than 300 points");
    assert!(ctx.tessellation_options(|o| o.feathering), "anti-aliased by default");
    app.paint.antialias = false;
    frame_shapes(&ctx, &mut app);
    assert!(!ctx.tessellation_options(|o| o.feathering), "the app's setting reaches egui");
    let (_, tris_plain) = frame_shapes(&ctx, &mut app);
    // the text's quads are the same either way, so the bar (under two thirds) is looser than
    // the ratio of the plot lines alone
    assert!(3 * tris_plain < 2 * tris_aa, "{tris_plain} triangles without anti-aliasing, {tris_aa} with");
}

/// Which OpenGL renderers count as software ones (anti-aliasing off by default there).
#[test]
fn software_renderers_are_recognized_by_name() {
    use pfclab::app::present::{software_renderer, Paint};
    for soft in [
        "llvmpipe (LLVM 19.1.7, 256 bits)",
        "softpipe",
        "Mesa X11 swrast",
        "Google SwiftShader",
        "Apple Software Renderer",
        "GDI Generic",
    ] {
        assert!(software_renderer(soft), "{soft}");
    }
    for hw in [
        "NVIDIA GeForce RTX 3060/PCIe/SSE2",
        "AMD Radeon Pro 5500M",
        "Mesa Intel(R) UHD Graphics 620 (KBL GT2)",
        "Apple M1",
    ] {
        assert!(!software_renderer(hw), "{hw}");
    }
    assert!(!Paint::for_renderer(Some("llvmpipe (LLVM 19.1.7, 256 bits)".into()), None).antialias);
    assert!(Paint::for_renderer(Some("llvmpipe".into()), Some(true)).antialias);
    assert!(Paint::for_renderer(Some("AMD Radeon Pro 5500M".into()), None).antialias);
    assert!(!Paint::for_renderer(Some("AMD Radeon Pro 5500M".into()), Some(false)).antialias);
    assert!(Paint::for_renderer(None, None).antialias, "no renderer known: on");
}

/// The Display group's checkbox turns anti-aliasing off and on again.
#[test]
fn the_antialiasing_checkbox_sets_the_paint() {
    let mut h = harness(scenario1(40, 2.0));
    assert!(h.state().paint.antialias, "on without a window's renderer");
    // the group sits below the fold of the controls panel: scrolled into view first
    h.get_by_label("anti-aliased lines and shapes").scroll_to_me();
    h.run_ok();
    h.get_by_label("anti-aliased lines and shapes").click();
    h.run_ok();
    assert!(!h.state().paint.antialias);
    assert!(!h.ctx.tessellation_options(|o| o.feathering), "the checkbox reaches egui's tessellator");
    h.get_by_label("anti-aliased lines and shapes").click();
    h.run_ok();
    assert!(h.state().paint.antialias);
    assert!(h.ctx.tessellation_options(|o| o.feathering));
}

/// Presenter mode without a lesson: three views, the time responses across both columns
/// above the pole–zero map.
#[test]
fn presenter_mode_puts_the_time_responses_across_the_width() {
    let mut h = harness(scenario1(40, 2.0));
    h.state_mut().request_present(true);
    h.run_ok();
    settle(&mut h);
    let rect = |part: &str| {
        label_where(&h, |v| v.starts_with(part)).map(|n| n.rect()).unwrap_or_else(|| panic!("no label {part}"))
    };
    let (time, pz, measures) = (rect("Time responses"), rect("Pole–zero map"), rect("Measures"));
    assert!(pz.top() > time.bottom() + 100.0, "the pole–zero map below the time responses: {time:?}, {pz:?}");
    assert!((pz.left() - time.left()).abs() < 1.0, "in the same column: {time:?}, {pz:?}");
    assert!(
        measures.left() > pz.left() + 200.0 && (measures.top() - pz.top()).abs() < 1.0,
        "the measures beside it: {pz:?}, {measures:?}"
    );
}

/// "serve to web browsers": streaming on starts the server, the group shows its URL (and
/// the QR code of it), every recompute streams to it, and "stop serving" closes it.
#[cfg(feature = "web")]
#[test]
fn serve_to_web_browsers_shows_the_url_and_streams_each_recompute() {
    use std::io::{Read, Write};
    let mut h = harness(scenario1(40, 5.0));
    // free ports: tests run side by side
    h.state_mut().serving.opts.web_port = 0;
    h.state_mut().serving.opts.grpc_port = 0;
    h.get_by_label("Rerun").click();
    h.run_ok();
    h.get_by_label("serve to web browsers").click();
    h.run_ok();
    assert!(h.state().serving.chosen && h.state().serving.server.is_none(), "the server starts with the stream");
    h.get_by_label("stream each recompute to Rerun").click();
    h.run_ok();
    assert!(h.state().session.streaming());
    assert_eq!(h.state().rerun_message(), Some(&Ok("streaming to web browsers".to_string())));
    let url = label_containing(&h, "http://127.0.0.1:");
    assert!(url.contains("/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"), "{url}");
    // the page is served at the URL shown
    let hp = url.trim_start_matches("http://").split('/').next().unwrap().to_string();
    let mut s = std::net::TcpStream::connect(&hp).unwrap();
    write!(s, "GET / HTTP/1.1\r\nHost: {hp}\r\nConnection: close\r\n\r\n").unwrap();
    let mut page = String::new();
    s.read_to_string(&mut page).unwrap();
    assert!(page.starts_with("HTTP/1.1 200") && page.contains("re_viewer"), "{}", &page[..page.len().min(200)]);
    // a recompute is a step of the stream
    set_slider(&h, "k0", 10.0);
    settle(&mut h);
    assert_eq!(h.state().session.steps.len(), 2);
    assert!(h.state().session.streaming());
    h.get_by_label("stop serving").click();
    h.run_ok();
    assert!(h.state().serving.server.is_none() && !h.state().session.streaming());
    // the stream is flushed in the background, then the server goes, and its ports with it
    wait_until("the page's port to be free again", WAIT, || std::net::TcpListener::bind(&hp).is_ok());
}
