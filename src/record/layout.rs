//! The default layouts (blueprints) sent with each recording: a newcomer sees the signals,
//! the shaft's field, the pole–zero map and the report without arranging anything.

use super::{shaft3d, Kind, KFR, SIM_TIME};
use crate::scenario::Scenario;
use crate::signal::Signal;
use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel,
    Spatial2DView, Spatial3DView, Tabs, TensorView, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_sdk_types::blueprint::archetypes::{EyeControls3D, LineGrid3D};
use rerun::log::LogMsg;
use rerun::{EntityPath, RecordingStream, RecordingStreamBuilder, RecordingStreamResult};

fn ts(name: &str, contents: Vec<String>) -> ContainerLike {
    TimeSeriesView::new(name).with_origin("/").with_contents(contents).into()
}

fn signals(prefix: &str, sigs: &[Signal]) -> Vec<String> {
    sigs.iter().map(|k| format!("+ /{prefix}signals/{}", k.name())).collect()
}

/// The unit of signals that share one (the speeds: rad/s), for a view's title.
fn unit_of(sigs: &[Signal]) -> &'static str {
    let u = sigs[0].unit();
    debug_assert!(sigs.iter().all(|s| s.unit() == u), "one view, one unit");
    u
}

/// Signals | field (profile at the cursor, space–time heat map) | pole–zero map, report;
/// with the blueprint path of the 3D shaft view (its camera is set by [`send`]). `cases`:
/// the prefixes `cases/<case>/` of the run's cases ([`super::case_prefixes`]); the views of
/// one case show the nominal one ([`crate::scenario::Scenario::nominal_case`]).
fn run_layout(sc: &Scenario, cases: &[String]) -> (ContainerLike, EntityPath) {
    let speeds = [Signal::R, Signal::Yr, Signal::Omega0, Signal::OmegaL, Signal::Ytilde];
    let n_cases = cases.len();
    let nom = if n_cases > 1 { sc.nominal_case().min(n_cases - 1) } else { 0 };
    let p = cases.get(nom).cloned().unwrap_or_default();
    let left: ContainerLike = if n_cases <= 1 {
        Vertical::new([
            ts(&format!("speeds r, y_r, φ̇0, φ̇L, ỹ [{}]", unit_of(&speeds)), signals(&p, &speeds)),
            ts(&format!("error e [{}]", Signal::E.unit()), signals(&p, &[Signal::E])),
            ts(&format!("control u [{}]", Signal::U.unit()), signals(&p, &[Signal::U])),
            ts(&format!("adaptive gain k(t) [{}]", Signal::K.unit()), signals(&p, &[Signal::K])),
        ])
        .with_row_shares([3.0, 1.0, 1.0, 1.0])
        .into()
    } else {
        let all = |k: Signal| cases.iter().map(|c| format!("+ /{c}signals/{}", k.name())).collect::<Vec<_>>();
        Vertical::new([
            ts(&format!("φ̇0 [{}] of every case (Fig. 16), nominal wide", Signal::Omega0.unit()), all(Signal::Omega0)),
            ts(&format!("φ̇L [{}] of every case", Signal::OmegaL.unit()), all(Signal::OmegaL)),
            ts(&format!("k(t) [{}] of every case", Signal::K.unit()), all(Signal::K)),
            ts(&format!("nominal case: r, y_r, φ̇0, φ̇L, ỹ [{}]", unit_of(&speeds)), signals(&p, &speeds)),
        ])
        .with_row_shares([2.0, 1.0, 1.0, 1.5])
        .into()
    };
    let nominal = if n_cases > 1 { " (nominal case)" } else { "" };
    let middle = Vertical::new([
        BarChartView::new(format!("shaft speed φ̇(z) [rad/s] over z [m] at the time cursor{nominal}"))
            .with_origin(format!("/{p}shaft/profile"))
            .into(),
        Tabs::new([
            Spatial2DView::new(format!(
                "full-order closed loop at the end state{nominal}, |s| < 80 rad/s, red = unstable (Re right, Im down)"
            ))
            .with_origin(format!("/{p}verdict/closed_loop"))
            .into(),
            Spatial2DView::new("poles and zeros, |s| < 25 rad/s (Re right, Im down)")
                .with_origin("/analysis/pz")
                .into(),
        ])
        .into(),
    ]);
    let top = Horizontal::new([left, middle.into(), TextDocumentView::new("report").with_origin("/report").into()])
        .with_column_shares([4.0, 3.0, 3.0]);
    let heat = TensorView::new(format!(
        "φ̇(z, t) [rad/s]: rows z from the motor (top) to the load, columns t from 0 to t_end (Fig. 12){nominal}"
    ))
    .with_origin(format!("/{p}shaft/heatmap"));
    let shaft: ContainerLike = Spatial3DView::new(shaft_title(sc, nominal)).with_origin(format!("/{p}shaft/3d")).into();
    let eye = match &shaft {
        ContainerLike::View(v) => v.blueprint_path(),
        _ => EntityPath::root(),
    };
    let bottom = Horizontal::new([heat.into(), shaft]).with_column_shares([1.0, 1.0]);
    (Vertical::new([top.into(), bottom.into()]).with_row_shares([3.0, 1.8]).with_name("Run").into(), eye)
}

/// The 3D view's title: what is compressed and scaled, and the colour range.
pub(crate) fn shaft_title(sc: &Scenario, nominal: &str) -> String {
    let (lo, hi) = shaft3d::colour_range(sc);
    format!(
        "the shaft in 3D at the time cursor{nominal}: z compressed (L = {} m drawn {} units long, disks not to scale); stripes turned by the twist relative to the motor, scaled (factor on the load label); colour φ̇ from {lo} (purple) to {hi} rad/s (yellow)",
        sc.plant.l,
        shaft3d::DRAWN_LENGTH
    )
}

/// Pole–zero map, k_fr sweep, report | friction, Bode, root loci.
fn analysis_layout() -> ContainerLike {
    Grid::new([
        Spatial2DView::new("poles and zeros of P, P_r, P~ = P_r + F and F (|s| < 25 rad/s)")
            .with_origin("/analysis/pz")
            .into(),
        Spatial2DView::new("k_fr sweep: poles and zeros at the k_fr cursor, red = RHP")
            .with_origin("/analysis/sweep/map")
            .into(),
        TextDocumentView::new("report").with_origin("/report").into(),
        BarChartView::new("friction (4): τ_fr [N m] over φ̇_L [rad/s], red = negative slope")
            .with_origin("/analysis/friction")
            .into(),
        Tabs::new([
            ts(
                "largest real parts over k_fr [N m s]; red dots: RHP crossings",
                vec!["+ /analysis/sweep/max_re/**".into(), "+ /analysis/sweep/crossings".into()],
            ),
            BarChartView::new("Bode |P(jω)| [dB] over log10 ω; blue full, orange reduced")
                .with_origin("/analysis/bode/magnitude")
                .into(),
            BarChartView::new("Bode phase [deg] over log10 ω").with_origin("/analysis/bode/phase").into(),
        ])
        .into(),
        Tabs::new([
            Spatial2DView::new("root locus, PI (16) over k_P (Fig. 4); dark = low gain")
                .with_origin("/analysis/locus/pi")
                .into(),
            Spatial2DView::new("root locus, P~_r = P_r + F over k (Fig. 9); dark = low gain")
                .with_origin("/analysis/locus/p_tilde")
                .into(),
        ])
        .into(),
    ])
    .with_grid_columns(3)
    .with_name("Analysis")
    .into()
}

/// The blueprint of a recording of `kind`, with the blueprint path of the 3D shaft view (if
/// the layout has one); `cases`: the prefixes `cases/<case>/` of the run's cases.
pub fn blueprint(kind: Kind, sc: &Scenario, cases: &[String], playback: Playback) -> (Blueprint, Option<EntityPath>) {
    let (root, timeline, eye): (ContainerLike, &str, Option<EntityPath>) = match kind {
        Kind::Run => {
            let (run, eye) = run_layout(sc, cases);
            (run, SIM_TIME, Some(eye))
        }
        Kind::Analysis => (analysis_layout(), KFR, None),
        Kind::Full => {
            let (run, eye) = run_layout(sc, cases);
            (Tabs::new([run, analysis_layout()]).into(), SIM_TIME, Some(eye))
        }
    };
    let bp = frame(root, Some((timeline, playback)));
    (bp, eye.filter(|e| !e.is_root()))
}

/// The layout of the app's session ([`super::session`]): the shown case's time responses,
/// the pole–zero map, the verdict and the scenario at the time cursor's design iteration;
/// below, measures over the iterations. The time panel follows the newest iteration, so a
/// viewer of a live session (a desktop viewer, a browser) shows each recompute as it comes.
pub fn session_blueprint() -> Blueprint {
    let m = |names: &[&str]| names.iter().map(|n| format!("+ /measures/{n}")).collect::<Vec<_>>();
    let top = Horizontal::new([
        BarChartView::new("time responses r, φ̇0, φ̇L [rad/s] over t [s] (the first case)")
            .with_origin("/response")
            .into(),
        Spatial2DView::new("poles and zeros of P, P_r, P~ and F, |s| < 30 rad/s (Re right, Im down)")
            .with_origin("/analysis/pz")
            .into(),
        Tabs::new([
            TextDocumentView::new("verdict").with_origin("/measures/verdict").into(),
            TextDocumentView::new("scenario (TOML: save it and `pfclab run` it)").with_origin("/scenario").into(),
        ])
        .into(),
    ])
    .with_column_shares([4.0, 3.0, 2.5]);
    let bottom = Horizontal::new([
        ts("final adaptive gain k_final [N m s/rad] over the design iterations", m(&["k_final"])),
        ts(
            "φ̇0 rise, settling and adaptation times [s] over the design iterations",
            m(&["omega0_t_rise", "omega0_t_settle", "t_adapted"]),
        ),
        ts(
            "overshoots of φ̇0 and φ̇L [%] over the design iterations",
            m(&["omega0_overshoot_pct", "omegaL_overshoot_pct"]),
        ),
    ]);
    frame(
        Vertical::new([top.into(), bottom.into()]).with_row_shares([3.0, 1.6]).with_name("Session"),
        Some((super::session::DESIGN_ITERATION, Playback::AtEnd)),
    )
}

/// Where the viewer starts on the timeline of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Playback {
    /// Playing from the start.
    #[default]
    FromStart,
    /// At the last time, following the data: a picture of the end state (record with
    /// `--t-end T` for the state at T).
    AtEnd,
}

/// A blueprint of `root` alone: no automatic views, the side and time panels collapsed (the
/// time panel on `timeline`, if one is given, starting as `playback` says; see [`time_panel`]).
pub fn frame(root: impl Into<ContainerLike>, timeline: Option<(&str, Playback)>) -> Blueprint {
    let time = match timeline {
        Some((t, playback)) => time_panel(t, playback),
        None => TimePanel::new().with_state(PanelState::Collapsed),
    };
    Blueprint::new(root)
        .with_auto_layout(false)
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(time)
}

/// The time panel: collapsed, on `timeline`; with [`Playback::AtEnd`] the viewer opens
/// following the data, at its last time, instead of playing from the start.
pub(crate) fn time_panel(timeline: &str, playback: Playback) -> TimePanel {
    let p = TimePanel::new().with_state(PanelState::Collapsed).with_timeline(timeline);
    if playback == Playback::AtEnd {
        p.with_play_state(rerun::blueprint::components::PlayState::Following)
    } else {
        p
    }
}

/// Sends the blueprint of `kind` to `rec`, active and default. The Rust blueprint builder of
/// rerun 0.36.3 has no setter for a 3D view's camera (`EyeControls3D`) or grid (`LineGrid3D`;
/// Python has `Spatial3DView(eye_controls=…, line_grid=…)`), so the blueprint is built into
/// memory first and the two view properties are logged into the same blueprint store, at
/// `<view path>/EyeControls3D` and `<view path>/LineGrid3D` as the builder logs the
/// properties it has, before the activation command.
pub fn send(
    rec: &RecordingStream,
    kind: Kind,
    sc: &Scenario,
    cases: &[String],
    playback: Playback,
) -> RecordingStreamResult<()> {
    let (bp, eye) = blueprint(kind, sc, cases, playback);
    let activation = BlueprintActivation { make_active: true, make_default: true };
    let Some(eye) = eye else { return bp.send(rec, activation) };
    let app = rec.store_info().map(|i| i.application_id().clone()).unwrap_or_else(|| "pfclab".into());
    let (mem, storage) = RecordingStreamBuilder::new(app.clone()).memory()?;
    bp.send(&mem, activation)?;
    let msgs = storage.take();
    let cmd = msgs.iter().find_map(|m| match m {
        LogMsg::BlueprintActivationCommand(c) => Some(c.clone()),
        _ => None,
    });
    let Some(cmd) = cmd else { return bp.send(rec, activation) };
    let id = cmd.blueprint_id.clone();
    let mut out: Vec<LogMsg> = msgs
        .into_iter()
        .filter(|m| !matches!(m, LogMsg::BlueprintActivationCommand(_)) && *m.store_id() == id)
        .collect();
    let (props, pstore) =
        RecordingStreamBuilder::new(app.clone()).recording_id(id.recording_id().clone()).blueprint().memory()?;
    props.set_time_sequence("blueprint", 0);
    let (pos, target, up) = shaft3d::EYE;
    props.log(
        format!("{eye}/EyeControls3D"),
        &EyeControls3D::new().with_position(pos).with_look_target(target).with_eye_up(up),
    )?;
    props.log(
        format!("{eye}/LineGrid3D"),
        &LineGrid3D::new()
            .with_visible(true)
            .with_plane(rerun::components::Plane3D::new([0.0, 1.0, 0.0], -shaft3d::FLOOR))
            .with_spacing(1.0),
    )?;
    out.extend(pstore.take().into_iter().filter(|m| matches!(m, LogMsg::ArrowMsg(..)) && *m.store_id() == id));
    rec.send_blueprint(out, cmd);
    Ok(())
}
