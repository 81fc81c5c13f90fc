//! Tests of the closed-loop simulation.

mod common;

use common::{run1, scenario};
use pfclab::model::friction::Friction;
use pfclab::model::shaft::Shaft;
use pfclab::scenario::{ControllerKind, Scenario};
use pfclab::sim;
use pfclab::sim::closed_loop::{ClosedLoop, Controller, WSolver};
use pfclab::sim::signals::Inputs;

#[test]
fn structured_jacobian_and_solver_match_dense() {
    let sc = Scenario {
        plant: pfclab::scenario::PlantParams { n: 12, ..Default::default() },
        ..scenario("scenario1-tracking.toml")
    };
    let ctrl = sim::controller_for(&Scenario::paper()).unwrap();
    let cl = ClosedLoop::new(Shaft::new(&sc.plant), Friction::from(&sc.friction), ctrl);
    let mut x = cl.initial_state(0.0);
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.3 * ((i as f64) * 0.7).sin();
    }
    let np = cl.np();
    x[np + cl.controller.dim() - 1] = 1.5e4; // k
    let inp = Inputs { r: 2.0, tp: 1.0, noise: 0.01, tau_d1: 5.0, tau_d2: -3.0 };
    let j = cl.jacobian_dense(&inp, &x);
    let n = x.len();
    let mut f0 = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    for c in 0..n {
        let d = 1e-6 * (1.0 + x[c].abs());
        let mut xp = x.clone();
        xp[c] += d;
        let mut xm = x.clone();
        xm[c] -= d;
        cl.rhs(&inp, &xp, &mut f0);
        cl.rhs(&inp, &xm, &mut f1);
        for r in 0..n {
            let fd = (f0[r] - f1[r]) / (2.0 * d);
            assert!((fd - j[(r, c)]).abs() <= 1e-5 * (1.0 + j[(r, c)].abs()), "J[{r},{c}] = {} vs fd {fd}", j[(r, c)]);
        }
    }
    // W z = b by the bordered O(n) solver vs a dense solve
    let g = 0.01;
    let jp = cl.jacobian(&inp, &x);
    let w = WSolver::new(&jp, g, cl.shaft.bu0).unwrap();
    let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
    let mut z = b.clone();
    w.solve(&mut z);
    let wd = nalgebra::DMatrix::<f64>::identity(n, n) - &j * g;
    let zd = wd.lu().solve(&nalgebra::DVector::from_vec(b)).unwrap();
    for i in 0..n {
        assert!((z[i] - zd[i]).abs() < 1e-10 * (1.0 + zd[i].abs()), "{i}: {} vs {}", z[i], zd[i]);
    }
}

#[test]
fn tightening_tolerances_changes_scenario1_by_less_than_1e4() {
    let sc = scenario("scenario1-tracking.toml");
    let a = run1(&sc);
    let mut tight = sc.clone();
    (tight.sim.rtol, tight.sim.atol) = (1e-9, 1e-10);
    let b = run1(&tight);
    assert_eq!(a.trace.t.len(), b.trace.t.len());
    let d0 = a.trace.omega0.iter().zip(&b.trace.omega0).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let dl = a.trace.omega_l.iter().zip(&b.trace.omega_l).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(d0 < 1e-4 && dl < 1e-4, "max change φ̇0 {d0:e}, φ̇L {dl:e}");
    // the run is not trivial: it adapted and tracks
    assert!(b.k_final > 1e3);
}

#[test]
fn scenario1_adapts_tracks_and_k_never_decreases() {
    let sc = scenario("scenario1-tracking.toml");
    let c = run1(&sc);
    assert!(c.divergence.is_none());
    for w in c.trace.k.windows(2) {
        assert!(w[1] >= w[0], "k decreased: {} -> {}", w[0], w[1]);
    }
    assert!(c.trace.k[0] == sc.controller.k0 && c.k_final > 100.0 * sc.controller.k0);
    let r = 2.0;
    let wl = *c.trace.omega_l.last().unwrap();
    assert!((wl - r).abs() <= sc.controller.lambda, "φ̇L(end) = {wl}");
    assert!(c.t_adapted.is_some());
    // the measures are those of a step response that rises and settles
    assert!(c.omega0.t_rise.unwrap() > 1.0 && c.omega0.t_settle.is_some());
}

#[test]
fn undamped_free_shaft_keeps_its_energy() {
    let mut sc = Scenario::paper();
    (sc.plant.gamma, sc.plant.beta) = (0.0, 0.0);
    (sc.friction.tau_co, sc.friction.tau_vi, sc.friction.tau_st) = (0.0, 0.0, 0.0);
    (sc.controller.kind, sc.reference.steps, sc.sim.t_end) = (ControllerKind::None, vec![[0.0, 0.0]], 10.0);
    (sc.sim.rtol, sc.sim.atol) = (1e-10, 1e-10);
    let cl = ClosedLoop::new(Shaft::new(&sc.plant), Friction::from(&sc.friction), Controller::None);
    // a smooth initial speed profile (first few modes), shaft untwisted
    let mut x = cl.initial_state(0.0);
    let n = cl.shaft.n;
    for i in 0..=n {
        let z = i as f64 / n as f64;
        x[Shaft::idx_omega(i)] = 1.0 + (std::f64::consts::PI * z).cos() + 0.3 * (3.0 * std::f64::consts::PI * z).cos();
    }
    let e0 = cl.shaft.energy(&x);
    let res = sim::simulate_loop(&sc, &cl, x.clone(), "energy").unwrap();
    // rebuild the final state from the last field snapshot is not enough (no twists), so
    // integrate directly and compare energies at the end
    let mut xe = x;
    let sig = pfclab::sim::signals::Signals::new(&sc, sc.sim.t_end);
    let tol = pfclab::sim::run_types::Tolerances { rtol: 1e-10, atol: 1e-10, max_step: 0.05 };
    pfclab::sim::integrate::integrate(&cl, &sig, &mut xe, &tol.into(), 1e3, &mut |_, _, _, _, _, _, _| {}, None)
        .unwrap();
    let e1 = cl.shaft.energy(&xe);
    assert!(((e1 - e0) / e0).abs() < 1e-6, "energy {e0} -> {e1}");
    // and something moved: the motor speed changed along the way
    let w0 = &res.trace.omega0;
    let spread =
        w0.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - w0.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.1, "{spread}");
}

#[test]
fn pi_high_gain_holds_motor_while_load_limit_cycles() {
    let sc = scenario("pi-kp2e5.toml");
    let c = run1(&sc);
    assert!(c.divergence.is_none());
    let tail = |y: &[f64]| -> (f64, f64) {
        let t = &c.trace.t;
        let v: Vec<f64> = t.iter().zip(y).filter(|(&tt, _)| tt >= 40.0).map(|(_, &v)| v).collect();
        (v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
    };
    let (lo0, hi0) = tail(&c.trace.omega0);
    assert!((lo0 - 2.0).abs() < 0.02 && (hi0 - 2.0).abs() < 0.02, "φ̇0 in [{lo0}, {hi0}]");
    let (lol, hil) = tail(&c.trace.omega_l);
    assert!(0.5 * (hil - lol) > 1.0, "φ̇L amplitude {}", 0.5 * (hil - lol));
    assert!(!c.is_stable() && c.oscillations.iter().any(|o| o.signal == "omega_L"));
}

#[test]
fn every_case_of_scenario3_stays_bounded() {
    let sc = scenario("scenario3-robustness.toml");
    let cases = sim::run_scenario(&sc).unwrap();
    assert_eq!(cases.len(), 9);
    for c in &cases {
        assert!(c.divergence.is_none(), "{}: {:?}", c.name, c.divergence);
        let m = c.trace.omega_l.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(m < 5.0, "{}: max |φ̇L| = {m}", c.name);
    }
    // the variation matters: the cases differ in their measures
    assert!((cases[1].omega0.overshoot_pct - cases[8].omega0.overshoot_pct).abs() > 1.0);
}

#[test]
fn noisy_run_is_reproducible_for_a_seed() {
    let mut sc = scenario("scenario2-noise.toml");
    sc.sim.t_end = 12.0;
    let a = run1(&sc);
    let b = run1(&sc);
    assert_eq!(a.trace, b.trace, "same seed must give bit-identical traces");
    sc.noise.seed = 2;
    let c = run1(&sc);
    assert_ne!(a.trace.omega0, c.trace.omega0);
    // the noise is in the loop: ỹ − (φ̇0 + y_F) is not identically zero ... e differs
    assert!(a.trace.e.iter().zip(&c.trace.e).any(|(x, y)| (x - y).abs() > 1e-4));
}

#[test]
fn divergence_is_reported_not_a_nan_row() {
    // open loop with a constant 1e5 N m torque on the motor: the drive runs away
    let mut sc = Scenario::paper();
    sc.controller.kind = ControllerKind::None;
    sc.reference.steps = vec![[0.0, 0.0]];
    sc.disturbances = vec![pfclab::scenario::Disturbance { mass: 1, start: 0.0, width: 100.0, torque: 1e5 }];
    sc.sim.t_end = 20.0;
    sc.sim.divergence_bound = 100.0;
    let c = run1(&sc);
    let d = c.divergence.as_ref().expect("must diverge");
    // the torque accelerates the motor inertia first: 100 rad/s after 100 · J1 / 1e5 = 0.15 s
    // if nothing else moved; the shaft takes a little (its wave needs 2L/c ≈ 0.95 s to return)
    assert_eq!(d.signal, "omega_0");
    assert!(d.t > 0.15 && d.t < 0.3, "{d:?}");
    assert!(d.value.abs() > 100.0);
    assert!(!c.is_stable());
    for v in c.trace.omega0.iter().chain(&c.trace.omega_l).chain(&c.trace.u) {
        assert!(v.is_finite());
    }
    assert!(c.trace.t.last().unwrap() <= &d.t);
}

/// A cancelled run stops early with `Error::Cancelled` (the app drops superseded runs);
/// a run whose cancel check never fires is the plain run.
#[test]
fn cancelled_run_stops_early() {
    let mut sc = scenario("scenario1-tracking.toml");
    sc.sim.t_end = 20.0;
    (sc.sim.rtol, sc.sim.atol) = (1e-4, 1e-5);
    let ctrl = sim::controller_for(&sc).unwrap();
    let calls = std::cell::Cell::new(0usize);
    let r = sim::simulate_cancellable(&sc, ctrl.clone(), "c", &|| {
        calls.set(calls.get() + 1);
        calls.get() >= 3
    });
    assert!(matches!(r, Err(pfclab::Error::Cancelled)), "{r:?}");
    assert_eq!(calls.get(), 3, "checked every 64 steps, stopped at the third check");
    let a = sim::simulate_cancellable(&sc, ctrl.clone(), "c", &|| false).unwrap();
    let b = sim::simulate(&sc, ctrl, "c").unwrap();
    assert_eq!(a.trace, b.trace);
    assert!(a.stats.steps > 3 * 64);
}

/// A field frame has min(n + 1, sim.field_nodes) points, evenly spaced from the motor to the
/// load: at n = 400 and 101 points every 4th node, at n = 150 every 1.5th (a node, then the
/// middle of an interval). The points are the node speeds there (or the mean of the two nodes
/// around a midpoint) of the same run with every node, for the modal method (frames from its
/// modal coordinates) and for Rodas4 (Hermite interpolation inside its steps); the frames
/// change nothing else.
#[test]
fn field_frames_at_fewer_points_are_the_full_frames_there() {
    use pfclab::scenario::Method;
    use pfclab::sim::FieldGrid;
    let g = FieldGrid::new(400, 101);
    assert_eq!(g.points(), 101);
    assert_eq!(g.nodes(), (0..=100).map(|k| 4 * k).collect::<Vec<_>>());
    let g = FieldGrid::new(150, 101);
    assert_eq!(g.points(), 101);
    assert_eq!(&g.nodes()[..4], &[0, 1, 2, 3]);
    let f = g.sample(|i| i as f64);
    assert!(f.iter().enumerate().all(|(k, v)| (v - 1.5 * k as f64).abs() < 1e-12), "{:?}", &f[..4]);
    assert!(FieldGrid::new(100, 101).is_all_nodes() && FieldGrid::new(100, 1000).is_all_nodes());
    assert_eq!(FieldGrid::new(100, 0).points(), 2);
    for (n, method, t_end) in [(200, Method::Modal, 12.0), (150, Method::Modal, 12.0), (150, Method::Rodas4, 2.0)] {
        let mut sc = scenario("scenario1-tracking.toml");
        sc.plant.n = n;
        sc.sim.t_end = t_end;
        sc.sim.method = method;
        sc.sim.field_nodes = 101;
        let some = run1(&sc);
        sc.sim.field_nodes = n + 1;
        let all = run1(&sc);
        assert_eq!(some.trace.omega0, all.trace.omega0, "n = {n}: the signals do not depend on the frames");
        assert_eq!(some.trace.field_t, all.trace.field_t);
        let grid = FieldGrid::new(n, 101);
        let mut worst = 0.0f64;
        for (a, b) in some.trace.field.iter().zip(&all.trace.field) {
            assert_eq!((a.len(), b.len()), (101, n + 1));
            let want = grid.sample(|i| b[i]);
            for (x, y) in a.iter().zip(&want) {
                worst = worst.max((x - y).abs() / (1.0 + y.abs()));
            }
        }
        assert!(worst < 1e-12, "n = {n}, {method:?}: frames at the points differ by {worst:e}");
    }
}
