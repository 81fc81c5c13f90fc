//! Tests of the modal (exponential) integrator against known solutions and against a tight
//! Rodas4 reference.

mod common;

use common::scenario;
use nalgebra::{DMatrix, DVector};
use pfclab::model::friction::Friction;
use pfclab::model::shaft::Shaft;
use pfclab::scenario::{Method, Scenario};
use pfclab::sim::closed_loop::{ClosedLoop, Controller};
use pfclab::sim::signals::Inputs;
use pfclab::sim::{self, CaseResult};

/// The same scenario and controller by Rodas4 at a tight tolerance (atol = rtol / 10).
fn rodas4_reference(sc: &Scenario, ctrl: Controller, rtol: f64) -> CaseResult {
    let mut tight = sc.clone();
    tight.sim.method = Method::Rodas4;
    (tight.sim.rtol, tight.sim.atol) = (rtol, rtol * 0.1);
    sim::simulate(&tight, ctrl, "reference").unwrap()
}

/// `sc` by its own method with its controller, and the Rodas4 reference at `rtol`.
fn run_and_reference(sc: &Scenario, rtol: f64) -> (CaseResult, CaseResult) {
    let ctrl = sim::controller_for(sc).unwrap();
    let run = sim::simulate(sc, ctrl.clone(), "modal").unwrap();
    (run, rodas4_reference(sc, ctrl, rtol))
}

/// `sc` changed by `edit`, with the controller of `sc`.
fn variant(sc: &Scenario, name: &str, edit: impl FnOnce(&mut Scenario)) -> CaseResult {
    let mut c = sc.clone();
    edit(&mut c);
    sim::simulate(&c, sim::controller_for(sc).unwrap(), name).unwrap()
}

/// The largest difference of two signals sample by sample.
fn max_diff(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
}

/// The largest differences of φ̇₀ and of φ̇_L between two runs on the same output grid.
fn max_err(a: &CaseResult, b: &CaseResult) -> (f64, f64) {
    assert_eq!(a.trace.t.len(), b.trace.t.len());
    (max_diff(&a.trace.omega0, &b.trace.omega0), max_diff(&a.trace.omega_l, &b.trace.omega_l))
}

/// Asserts that φ̇₀ and φ̇_L of `a` stay within `tol` of those of `b` over the whole run.
fn assert_speeds_within(a: &CaseResult, b: &CaseResult, tol: f64, what: &str) {
    let (e0, el) = max_err(a, b);
    assert!(e0 < tol && el < tol, "{what}: max error φ̇₀ {e0:e}, φ̇_L {el:e}");
}

/// Asserts that `a` ends at the adapted gain of `reference` to 1e-3 relative.
fn assert_same_gain(a: &CaseResult, reference: &CaseResult) {
    let (k, kr) = (a.k_final, reference.k_final);
    assert!((k - kr).abs() < 1e-3 * kr, "{k} vs {kr}");
}

/// With a linear friction curve (τ_co = τ_st = 0) the loop is linear and the modal method is
/// exact whatever its step: a PI loop on a short shaft against the matrix exponential of the
/// augmented system [A g; 0 0], sampled on the output grid, at a loose tolerance.
#[test]
fn linear_loop_is_exact_against_the_matrix_exponential() {
    let mut sc = scenario("pi-kp405.toml");
    (sc.friction.tau_co, sc.friction.tau_st) = (0.0, 0.0);
    (sc.plant.n, sc.sim.t_end, sc.sim.initial_speed) = (6, 3.0, 0.5);
    (sc.sim.rtol, sc.sim.atol) = (1e-2, 1e-3);
    sc.reference.steps = vec![[0.0, 2.0]];
    sc.validate().unwrap();
    let ctrl = sim::controller_for(&sc).unwrap();
    assert!(matches!(ctrl, Controller::Pi { .. }), "PI expected");
    let r = sim::simulate(&sc, ctrl.clone(), "linear").unwrap();
    assert!(r.stats.modal_steps > 0 && r.stats.decompositions == 1, "{:?}", r.stats);
    // the same loop as a dense linear system: x_plant, x_I, and the constant input r
    let cl = ClosedLoop::new(Shaft::new(&sc.plant), Friction::from(&sc.friction), ctrl);
    let inp = Inputs { r: 2.0, tp: 1.0, ..Default::default() };
    let x0 = cl.initial_state(0.5);
    let n = x0.len();
    let mut a = DMatrix::zeros(n + 1, n + 1);
    let mut f0 = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    let mut xe = vec![0.0; n];
    cl.rhs(&inp, &xe, &mut f0); // the affine part
    for c in 0..n {
        xe[c] = 1.0;
        cl.rhs(&inp, &xe, &mut f1);
        xe[c] = 0.0;
        for rr in 0..n {
            a[(rr, c)] = f1[rr] - f0[rr];
        }
    }
    for rr in 0..n {
        a[(rr, n)] = f0[rr];
    }
    let dt = sc.sim.output_dt;
    let step = (&a * dt).exp();
    let mut x = DVector::from_iterator(n + 1, x0.iter().copied().chain([1.0]));
    let il = cl.idx_load();
    let mut worst = 0.0f64;
    for i in 1..r.trace.t.len() {
        x = &step * x;
        worst = worst.max((x[0] - r.trace.omega0[i]).abs()).max((x[il] - r.trace.omega_l[i]).abs());
    }
    assert!(worst < 1e-9, "modal vs matrix exponential: {worst:e}");
}

/// Scenario 1 (60 s, n = 100) at the default tolerances stays within 1e-4 rad/s of a tight
/// Rodas4 run (rtol 1e-10) in φ̇₀ and φ̇_L over the whole run, and ends at the same gain.
#[test]
fn scenario1_modal_matches_tight_rodas4() {
    let sc = scenario("scenario1-tracking.toml");
    assert_eq!(sc.sim.method, Method::Modal);
    let (fast, reference) = run_and_reference(&sc, 1e-10);
    assert_speeds_within(&fast, &reference, 1e-4, "rtol 1e-6");
    assert_same_gain(&fast, &reference);
    // most of the run is modal, in far fewer steps than Rodas4 takes at the same tolerance
    assert!(fast.stats.modal_steps * 2 > fast.stats.steps, "{:?}", fast.stats);
    let rodas = variant(&sc, "rodas4", |c| c.sim.method = Method::Rodas4);
    assert!(fast.stats.steps * 2 < rodas.stats.steps, "{:?} vs {:?}", fast.stats, rodas.stats);
    // at rtol 1e-4 most modal steps span several output samples, which come from the step's
    // collocation polynomials: every signal, not only the speeds, stays close
    let long = variant(&sc, "modal 1e-4", |c| c.sim.rtol = 1e-4);
    assert!(long.stats.steps * 2 < long.trace.t.len(), "steps {:?} for {} samples", long.stats, long.trace.t.len());
    assert_speeds_within(&long, &reference, 1e-4, "rtol 1e-4");
    let e = max_diff;
    let (tr, rf) = (&long.trace, &reference.trace);
    assert!(
        e(&tr.e, &rf.e) < 1e-4 && e(&tr.ytilde, &rf.ytilde) < 1e-4,
        "e {:e}, ỹ {:e}",
        e(&tr.e, &rf.e),
        e(&tr.ytilde, &rf.ytilde)
    );
    assert!(e(&tr.yr, &rf.yr) < 1e-9, "y_r {:e}", e(&tr.yr, &rf.yr));
    let kmax = rf.k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        e(&tr.k, &rf.k) < 1e-4 * kmax && e(&tr.u, &rf.u) < 1e-4 * kmax,
        "k {:e}, u {:e} (k up to {kmax:e})",
        e(&tr.k, &rf.k),
        e(&tr.u, &rf.u)
    );
    // the app's live tolerances (rtol 1e-3, atol 1e-4: its "fast preview" while dragging)
    // are accurate too by the same measure (measured 2.0e-5 rad/s in φ̇₀)
    let quick = variant(&sc, "modal live", |c| (c.sim.rtol, c.sim.atol) = (1e-3, 1e-4));
    assert_speeds_within(&quick, &reference, 1e-4, "live tolerances");
}

/// Over 400 s the spillover ripple of φ̇₀ grows at the rate a tight Rodas4 run measures
/// (within 2 %): the exponential method does not damp the slowly growing shaft modes.
#[test]
fn long_run_keeps_the_growth_rate() {
    let (fast, reference) = run_and_reference(&scenario("scenario1-long.toml"), 1e-9);
    let g = |r: &CaseResult| {
        let rp = r.stability.ripples.iter().find(|p| p.signal == "omega_0").expect("a φ̇₀ ripple");
        (rp.growth_rate.expect("a growth rate"), rp.freq)
    };
    let ((gf, wf), (gr, wr)) = (g(&fast), g(&reference));
    assert!(gr > 0.0, "the reference ripple grows: {gr}");
    assert!((gf - gr).abs() <= 0.02 * gr.abs(), "growth {gf} vs {gr}");
    assert!((wf - wr).abs() <= 1e-3 * wr, "frequency {wf} vs {wr}");
    // and the signals stay close over the whole run, relative to the ripple they carry
    let (e0, el) = max_err(&fast, &reference);
    let swing =
        reference.trace.omega0.iter().skip(reference.trace.t.len() / 2).fold(0.0f64, |m, v| m.max((v - 2.0).abs()));
    assert!(
        e0 < 2e-3 * swing && el < 2e-3 * swing,
        "max error over 400 s: φ̇₀ {e0:e}, φ̇_L {el:e}, ripple swing {swing:e}"
    );
}

/// A PI limit cycle through zero load speed (the stiff tanh corner of (4)) agrees with Rodas4.
#[test]
fn stick_slip_limit_cycle_matches_rodas4() {
    let mut sc = scenario("pi-kp2e5.toml");
    sc.sim.t_end = 20.0;
    let (fast, reference) = run_and_reference(&sc, 1e-10);
    let lmin = reference.trace.omega_l.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(lmin < 0.05, "the load nearly stops: min φ̇_L = {lmin}");
    assert_speeds_within(&fast, &reference, 1e-3, "stick-slip");
}

/// Field frames at a rate that is not a whole number of signal samples (13.3 fps against
/// 100 samples/s) are taken at the nearest signal sample, so the modal steps stay on the
/// signal grid: about as many steps as at 12.5 fps (a frame every 8 samples), where a frame
/// between samples would cut a step short at every frame (more steps, and new step
/// coefficients at almost every step). The frames are where they say they are.
#[test]
fn field_frames_between_samples_do_not_cut_the_steps() {
    let mut sc = scenario("scenario1-tracking.toml");
    sc.sim.t_end = 20.0;
    let ctrl = sim::controller_for(&sc).unwrap();
    let run = |fps: f64| {
        let mut c = sc.clone();
        c.sim.field_fps = fps;
        sim::simulate(&c, ctrl.clone(), "fps").unwrap()
    };
    let (on, off) = (run(12.5), run(40.0 / 3.0));
    assert!((off.stats.steps as f64) < 1.05 * on.stats.steps as f64, "{:?} vs {:?}", off.stats, on.stats);
    let dt = sc.sim.output_dt;
    let tr = &off.trace;
    assert_eq!(tr.field_t.len(), (20.0f64 * 40.0 / 3.0).floor() as usize + 1);
    for (k, &t) in tr.field_t.iter().enumerate() {
        let want = k as f64 * 3.0 / 40.0;
        assert!((t - want).abs() <= 0.5 * dt + 1e-12, "frame {k} at {t}, wanted near {want}");
        assert!((t / dt - (t / dt).round()).abs() < 1e-9, "frame {k} at {t} is off the signal grid");
        assert!(tr.field[k].iter().all(|v| v.is_finite()) && tr.field[k].len() == sc.sim.field_points(sc.plant.n));
    }
    // the frame at a sample is the shaft at that sample: its ends are that sample's φ̇₀, φ̇_L
    for (k, &t) in tr.field_t.iter().enumerate().step_by(7) {
        let i = (t / dt).round() as usize;
        assert!((tr.t[i] - t).abs() < 1e-9);
        assert!((tr.field[k][0] - tr.omega0[i]).abs() < 1e-9 * (1.0 + tr.omega0[i].abs()), "frame {k}");
        let last = tr.field[k][tr.field[k].len() - 1];
        assert!((last - tr.omega_l[i]).abs() < 1e-9 * (1.0 + tr.omega_l[i].abs()), "frame {k}");
    }
}

/// Keeping every 3rd field frame (what the app does to fit its image) changes nothing else:
/// the same steps and signals bit for bit, and the frames kept are the full run's frames
/// 0, 3, 6, … (to rounding: the modal frames are made in batches, whose product may take
/// another kernel), with both methods.
#[test]
fn fewer_field_frames_are_the_same_run() {
    let mut sc = scenario("scenario1-tracking.toml");
    sc.sim.t_end = 12.0;
    let ctrl = sim::controller_for(&sc).unwrap();
    for method in [Method::Modal, Method::Rodas4] {
        let mut c = sc.clone();
        c.sim.method = method;
        let all = sim::integrate_case_frames(&c, ctrl.clone(), "all", &|| false, 1).unwrap();
        let some = sim::integrate_case_frames(&c, ctrl.clone(), "some", &|| false, 3).unwrap();
        assert_eq!(all.stats, some.stats, "{method:?}");
        assert_eq!(all.trace.t, some.trace.t);
        assert_eq!(all.trace.omega0, some.trace.omega0);
        assert_eq!(all.trace.omega_l, some.trace.omega_l);
        assert_eq!(all.trace.k, some.trace.k);
        assert_eq!(all.trace.field_t.len(), 12 * 25 + 1);
        assert_eq!(some.trace.field_t.len(), 12 * 25 / 3 + 1);
        for (j, (t, f)) in some.trace.field_t.iter().zip(&some.trace.field).enumerate() {
            assert_eq!(*t, all.trace.field_t[3 * j], "{method:?} frame {j}");
            let want = &all.trace.field[3 * j];
            assert_eq!(f.len(), want.len());
            let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (a, b) in f.iter().zip(want) {
                assert!((a - b).abs() <= 1e-13 * scale, "{method:?} frame {j}: {a} vs {b}");
            }
        }
    }
}

/// Scenario 1-long at n = 200 over 230 s, at rtol 1e-6 and 1e-8: the handover's basis and the
/// settled gain's reproduce a probe state to ≈ 1e-14 … 4e-13 (each eigenvector gets two
/// inverse-iteration solves; the check, [`pfclab::sim::modal::basis_tolerance`], is a tenth of
/// rtol), so even the tight run
/// keeps both (its check is 1e-9) and stays modal to the end: two decompositions, Rodas4 only
/// before the handover. With one solve per eigenvector the bases are good to 1.3e-8 … 1.5e-8
/// only, which the tight run's check refuses, leaving the rest of that run to Rodas4. The two
/// runs agree.
#[test]
fn tight_runs_keep_their_modal_basis() {
    let mut sc = scenario("scenario1-long.toml");
    (sc.plant.n, sc.sim.t_end, sc.sim.field_fps) = (200, 230.0, 1.0);
    let loose = variant(&sc, "rtol 1e-6", |_| {});
    let strict = variant(&sc, "rtol 1e-8", |c| (c.sim.rtol, c.sim.atol) = (1e-8, 1e-9));
    for st in [loose.stats, strict.stats] {
        assert_eq!(st.decompositions, 2, "{st:?}");
        assert!(st.steps - st.modal_steps < 500, "Rodas4 only at the start: {st:?}");
    }
    assert_speeds_within(&loose, &strict, 1e-4, "rtol 1e-6 against 1e-8");
}

/// Scenario 1's gain adapts from 8 010 (the handover to the modal method, t = 0.30 s) to
/// 15 255 (t = 3.9 s) and then holds. The decomposition of the handover then serves a gain
/// 0.9 away in κ, and the collocated mismatch μ sets 0.01–0.02 s steps; a decomposition at the
/// settled gain (μ ≡ 0 after it) is made once the gain has held for
/// [`pfclab::sim::modal::SETTLE_HOLD`] if half the steps expected to the end pay for it
/// ([`pfclab::sim::modal::settle_cost`]). At n = 50 (dim 107: 486 steps, and ≈ 55 steps/s
/// before it) that is a rest of more than ≈ 17.7 s after t = 4.9 s: the 20 s run does not make
/// it, the 25 s run does, and takes fewer steps than the shorter run (913 against 1 097). Both
/// agree where they overlap, and the long one with a tight Rodas4 run.
#[test]
fn a_settled_gain_gets_its_own_decomposition_when_it_pays() {
    let mut sc = scenario("scenario1-long.toml");
    (sc.plant.n, sc.sim.field_fps, sc.sim.t_end) = (50, 1.0, 20.0);
    let ctrl = sim::controller_for(&sc).unwrap();
    let short = sim::simulate(&sc, ctrl.clone(), "20 s").unwrap();
    assert_eq!(short.stats.decompositions, 1, "{:?}", short.stats);
    let mut longer = sc.clone();
    longer.sim.t_end = 25.0;
    let long = sim::simulate(&longer, ctrl.clone(), "25 s").unwrap();
    assert_eq!(long.stats.decompositions, 2, "handover and settled gain: {:?}", long.stats);
    assert!(
        long.stats.modal_steps < short.stats.modal_steps,
        "25 s in fewer steps than 20 s: {:?} vs {:?}",
        long.stats,
        short.stats
    );
    let m = short.trace.t.len();
    let (a, b) = (&long.trace, &short.trace);
    assert!((a.t[m - 1] - b.t[m - 1]).abs() < 1e-12);
    let d =
        (0..m).fold(0.0f64, |w, i| w.max((a.omega0[i] - b.omega0[i]).abs()).max((a.omega_l[i] - b.omega_l[i]).abs()));
    assert!(d < 1e-5, "the two runs over their common 20 s: {d:e}");
    let reference = rodas4_reference(&longer, ctrl, 1e-10);
    assert_speeds_within(&long, &reference, 1e-4, "25 s");
    assert_same_gain(&long, &reference);
}
