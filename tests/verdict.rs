//! Stability verdicts from the physics: the full-order loop at the end state, the
//! simulated ripple, and the verdict word.

mod common;

use common::{run1, scenario};
use pfclab::analysis;
use pfclab::design::pfc;
use pfclab::linear::statespace::StateSpace;
use pfclab::linear::tridiag::dense_eigenvalues;
use pfclab::scenario::{GivenPfc, PlantParams, Scenario};
use pfclab::sim;
use pfclab::sim::verdict::Verdict;

fn sorted(mut v: Vec<pfclab::linear::tridiag::C64>) -> Vec<pfclab::linear::tridiag::C64> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

/// The tridiagonal full-order closed loop (O(n²) eigenvalues) has the eigenvalues of the
/// dense A − sign·k·B C of P + F, for the designed F and for the paper's printed (24).
#[test]
fn tridiagonal_closed_loop_matches_dense() {
    for given in [false, true] {
        let mut sc = Scenario { plant: PlantParams { n: 20, ..Default::default() }, ..Scenario::paper() };
        if given {
            sc.design.given_pfc = Some(GivenPfc {
                gain: -0.02,
                num_factors: vec![vec![1.0, 0.0], vec![1.0, 17.12], vec![1.0, -2.5, 3.4]],
                den_factors: vec![vec![1.0, 31.4], vec![1.0, -15.2], vec![1.0, 0.2], vec![1.0, 0.84, 3.8]],
            });
        }
        let core = analysis::core(&sc).unwrap();
        let d = core.design.as_ref().unwrap();
        let f: StateSpace = analysis::pfc_statespace(&d.pfc).unwrap();
        let sign = d.aspr_reduced.feedback_sign();
        for k in [1.0, 1.5e4, 2e5] {
            let tri = analysis::pfc_closed_loop(&core.plant, &f.tridiagonal_form().unwrap(), sign, k).unwrap();
            let got = sorted(tri.eigenvalues().unwrap());
            let want = sorted(dense_eigenvalues(&core.plant.to_dense().parallel(&f).closed_loop_a(sign * k)).unwrap());
            assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(&want) {
                // both are backward stable on matrices of norm ~ 1e3: 1e-7 relative to |λ| + 1
                assert!((a - b).norm() < 1e-7 * (1.0 + b.norm()), "given = {given}, k = {k}: {a} vs {b}");
            }
        }
    }
}

/// The paper's F(24) taken as given: the design keeps its numbers.
#[test]
fn given_pfc_is_used_as_printed() {
    let sc = scenario("paper-f24.toml");
    let core = analysis::core(&sc).unwrap();
    let d = core.design.as_ref().unwrap();
    assert!((d.pfc.gain + 0.02).abs() < 1e-15);
    assert!(d.pfc.poles.iter().any(|p| (p.re - 15.2).abs() < 1e-9 && p.im == 0.0), "{:?}", d.pfc.poles);
    let want = pfc::ld_from_factors(&[vec![1.0, 31.4], vec![1.0, -15.2], vec![1.0, 0.2], vec![1.0, 0.84, 3.8]]);
    assert_eq!(d.pfc.den, want);
}

/// Scenario 1 run to 200 s (|e| ≤ λ from 4 s on, so k is constant over the ripple window
/// 133–200 s): the verdict is spillover, and the simulated ripple of φ̇₀ grows at the
/// frequency and rate of one of the predicted unstable modes of the full-order loop.
/// Tolerances: the frequency to 0.1 % (the spectrum of the 67-s window has bins of
/// 0.047 rad/s, refined by a parabola, against modes 6.5 rad/s apart); the growth rate to 5 %
/// (the envelope fit's standard error is about 2 % of σ; unstable neighbours 6.5 rad/s away
/// leak a few per cent into the 2-s blocks).
#[test]
fn spillover_ripple_grows_like_a_predicted_mode() {
    let mut sc = scenario("scenario1-tracking.toml");
    sc.sim.t_end = 200.0;
    let c = run1(&sc);
    let st = &c.stability;
    assert_eq!(st.verdict, Verdict::Spillover, "{}", st.text);
    assert!(!c.is_stable());
    let lt = st.lambda_tracking.as_ref().unwrap();
    assert!(lt.held_from.unwrap() < 10.0, "{:?}", lt.held_from);
    let fo = st.full_order.as_ref().unwrap();
    assert!(!fo.stable && fo.unstable_modes > 10, "{} unstable modes", fo.unstable_modes);
    // k*_full ≈ 1.12e5 at n = 100 (README), the adapted k ≈ 1.5e4
    let ks = fo.k_star.unwrap();
    assert!((ks - 1.122e5).abs() < 0.01 * 1.122e5, "k* = {ks}");
    assert!((fo.margin.unwrap() - c.k_final / ks).abs() < 1e-12);
    assert!(fo.margin.unwrap() < 0.2);
    // every unstable mode lies above the reduced model's band (7.1 rad/s)
    assert!(fo.rightmost.iter().filter(|m| m[0] >= 0.0).all(|m| m[1] > fo.design_band.unwrap()));
    let r = st.ripple().unwrap();
    assert_eq!(r.signal, "omega_0");
    let mode = fo
        .poles
        .iter()
        .filter(|z| z.re > 0.0 && z.im > 0.0)
        .min_by(|a, b| (a.im - r.freq).abs().total_cmp(&(b.im - r.freq).abs()))
        .unwrap();
    assert!((r.freq - mode.im).abs() < 1e-3 * mode.im, "ripple at {} rad/s, nearest unstable mode {mode}", r.freq);
    let g = r.growth_rate.unwrap();
    assert!((g - mode.re).abs() < 0.05 * mode.re, "ripple grows at {g} 1/s, the mode at {} 1/s", mode.re);
}

/// With the gain floor above k*_full the same run is stable: the full-order loop at the
/// end state has all poles in the LHP and the simulated ripple decays.
#[test]
fn gain_floor_above_k_star_is_stable() {
    let mut sc = scenario("scenario1-tracking.toml");
    sc.sim.t_end = 200.0;
    sc.controller.gain_floor = 1.2;
    let c = run1(&sc);
    let st = &c.stability;
    assert_eq!(st.verdict, Verdict::Stable, "{}", st.text);
    assert!(c.is_stable());
    let fo = st.full_order.as_ref().unwrap();
    assert!(fo.stable && fo.unstable_modes == 0);
    assert!((fo.margin.unwrap() - 1.2).abs() < 0.01, "margin {:?}", fo.margin);
    // k(0) = 1.2 k*_full and λ-tracking never needs more
    assert!((c.trace.k[0] - 1.2 * fo.k_star.unwrap()).abs() < 0.01 * c.trace.k[0]);
    let r = st.ripple().unwrap();
    assert!(r.decaying(), "ripple σ = {:?} ± {:?}", r.growth_rate, r.growth_se);
}

/// Scenario 3 case 2 (τ_st × 0.5, J₂ × 0.5): the verdict rests on the full-order loop, not
/// on a ripple threshold, so it is the same at rtol 1e-6 and 1e-4.
#[test]
fn case_2_verdict_does_not_depend_on_the_tolerance() {
    let sc = scenario("scenario3-robustness.toml");
    let case = sc.with_case(&sc.cases[1]);
    let ctrl = sim::controller_for(&sc).unwrap();
    let mut words = vec![];
    for (rtol, atol) in [(1e-6, 1e-7), (1e-4, 1e-5)] {
        let mut s = case.clone();
        (s.sim.rtol, s.sim.atol) = (rtol, atol);
        let c = sim::simulate(&s, ctrl.clone(), "case 2").unwrap();
        let fo = c.stability.full_order.clone().unwrap();
        words.push((c.stability.verdict, fo.unstable_modes, fo.margin.unwrap()));
    }
    assert_eq!(words[0].0, Verdict::Spillover);
    assert_eq!(words[0].0, words[1].0);
    assert_eq!(words[0].1, words[1].1);
    assert!((words[0].2 - words[1].2).abs() < 0.01 * words[0].2, "{words:?}");
}

/// The PI loop with k_P = 2e5 (Fig. 6): stable when linearized at the mean load speed, but
/// the load speed's oscillation sweeps through the negative slope of (4), where it is not:
/// a limit cycle, found without an amplitude threshold.
#[test]
fn pi_stick_slip_is_a_limit_cycle() {
    let c = run1(&scenario("pi-kp2e5.toml"));
    let st = &c.stability;
    assert_eq!(st.verdict, Verdict::LimitCycle, "{}", st.text);
    let fo = st.full_order.as_ref().unwrap();
    assert!(fo.stable, "linearized at the mean φ̇_L = {} the loop is stable", fo.speed);
    assert!(fo.range_checks.iter().any(|c| !c.2 && c.1 < 0.0), "{:?}", fo.range_checks);
    let r = st.ripple().unwrap();
    assert_eq!(r.signal, "omega_L");
    assert!(r.amplitude > 1.0 && !r.decaying(), "{r:?}");
    // and the slow PI (k_P = 405) is stable
    let c = run1(&scenario("pi-kp405.toml"));
    assert_eq!(c.stability.verdict, Verdict::Stable, "{}", c.stability.text);
}

/// The shipped remedy (`scenarios/robust-full-order.toml`, gain floor 1.2 k*_full): every
/// case — the nine of scenario 3 and the variations beyond the box it lists — ends `stable`
/// over 400 s, with the full-order loop at the end state stable and k ≥ k*_full.
#[test]
fn robust_full_order_is_stable_in_every_case() {
    let sc = scenario("robust-full-order.toml");
    assert_eq!(sc.sim.t_end, 400.0);
    assert!(sc.cases.len() >= 15);
    for c in sim::run_scenario(&sc).unwrap() {
        assert_eq!(c.stability.verdict, Verdict::Stable, "{}: {}", c.name, c.stability.text);
        let fo = c.stability.full_order.as_ref().unwrap();
        assert!(fo.stable && fo.margin.unwrap() >= 1.2 - 1e-9, "{}: margin {:?}", c.name, fo.margin);
    }
}

/// The paper's printed F(24) on pfclab's plant, held at the paper's adapted gain k = 2.25e4
/// (ξ = 0): the full-order loop is unstable there (its k*_full is ≈ 8e4), and the simulated
/// ripple grows at the predicted rate of its fastest mode (within 5 %, as above).
#[test]
fn paper_f24_at_the_papers_gain_is_spillover() {
    let mut sc = scenario("paper-f24.toml");
    (sc.controller.k0, sc.controller.xi, sc.sim.t_end) = (2.25e4, 0.0, 200.0);
    let c = run1(&sc);
    let st = &c.stability;
    assert_eq!(st.verdict, Verdict::Spillover, "{}", st.text);
    let fo = st.full_order.as_ref().unwrap();
    assert!(fo.k_star.unwrap() > 5e4 && fo.k_star.unwrap() < 1.2e5, "{:?}", fo.k_star);
    let [sg, w] = fo.fastest().unwrap();
    let m = st.mode_ripple.as_ref().unwrap();
    assert!((m.freq - w).abs() < 1e-3 * w, "{} vs {w}", m.freq);
    assert!((m.growth_rate.unwrap() - sg).abs() < 0.05 * sg, "{:?} vs {sg}", m.growth_rate);
}
