//! Tests of the numerical core: each asserts numbers that change if the math breaks.

mod common;

use nalgebra::DMatrix;
use pfclab::analysis;
use pfclab::design::pfc;
use pfclab::linear::poly;
use pfclab::linear::statespace::StateSpace;
use pfclab::linear::tridiag::{dense_eigenvalues, C64};
use pfclab::model::shaft::Shaft;
use pfclab::scenario::{PlantParams, Scenario};

/// Lowest eigenfrequencies [rad/s] of the continuous free shaft with end inertias, from
/// (1 − a1 a2 κ²) sin κL + (a1 + a2) κ cos κL = 0, a_i = J_i / (ρ I), ω = κ √(G/ρ).
fn analytic_frequencies(p: &PlantParams, count: usize) -> Vec<f64> {
    let (a1, a2) = (p.j1 / (p.rho * p.i), p.j2 / (p.rho * p.i));
    let f = |k: f64| (1.0 - a1 * a2 * k * k) * (k * p.l).sin() + (a1 + a2) * k * (k * p.l).cos();
    let c = (p.g / p.rho).sqrt();
    let mut out = Vec::new();
    let dk = 1e-6 / p.l;
    let mut k = dk;
    let mut fk = f(k);
    while out.len() < count {
        let k2 = k + dk * 50.0;
        let f2 = f(k2);
        if fk.signum() != f2.signum() {
            out.push(pfclab::linear::bisect(f, k, k2, 200) * c);
        }
        k = k2;
        fk = f2;
    }
    out
}

fn undamped(n: usize) -> PlantParams {
    PlantParams { gamma: 0.0, beta: 0.0, n, ..Default::default() }
}

fn discrete_frequencies(p: &PlantParams, count: usize) -> Vec<f64> {
    let sh = Shaft::new(p);
    let mut w: Vec<f64> = sh
        .velocity_realization(0.0)
        .poles()
        .unwrap()
        .iter()
        .filter(|x| x.im > 1e-6)
        .map(|x| {
            // undamped: eigenvalues are ±iω (up to rounding)
            assert!(x.re.abs() < 1e-8 * x.im.max(1.0), "undamped shaft has a damped eigenvalue {x}");
            x.im
        })
        .collect();
    w.sort_by(f64::total_cmp);
    w.truncate(count);
    w
}

#[test]
fn free_shaft_frequencies_converge_at_second_order() {
    // Central differences (5)-(6) with the ghost-node boundary rows: O(h²).
    let exact = analytic_frequencies(&undamped(100), 6);
    // the first modes of Table 1's shaft: ≈ 1.98 rad/s (two-mass mode) and up
    assert!(exact[0] > 1.0 && exact[0] < 3.0, "{exact:?}");
    let mut errs = Vec::new();
    for n in [25, 50, 100, 200] {
        let w = discrete_frequencies(&undamped(n), 6);
        let e = w.iter().zip(&exact).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max);
        errs.push(e);
    }
    for pair in errs.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!(ratio > 3.5 && ratio < 4.5, "error ratio per halving of h = {ratio} (errors {errs:?})");
    }
    assert!(errs[3] < 1e-3, "{errs:?}");
}

#[test]
fn structured_freq_response_equals_dense_full_model() {
    // P(jω) of the O(n) tridiagonal path vs C (jωI − A)^{-1} B of the paper's (10) with
    // angle states (which has the extra pole/zero pair at 0 that cancels).
    let sc = Scenario::paper();
    let sh = Shaft::new(&sc.plant);
    let vm = sh.velocity_realization(-75.0);
    let full = sh.dense_full(-75.0);
    assert_eq!(full.order(), 2 * (sc.plant.n + 1));
    for &w in &[0.05, 0.3, 1.0, 2.5, 6.0, 10.0, 40.0, 150.0, 400.0] {
        let s = C64::new(0.0, w);
        let a = vm.eval(s).unwrap();
        let b = full.eval(s).unwrap();
        assert!((a - b).norm() <= 1e-10 * b.norm(), "ω = {w}: {a} vs {b}");
    }
}

#[test]
fn zeros_and_poles_of_structured_path_equal_dense_general_ones() {
    // The dense model (10) has 2(n+1) poles, one at s = 0, and 2n+1 zeros, one at s = 0;
    // leaving out that pair (pfclab::model::choices, the angle mode) must give exactly the velocity realization's lists.
    let p = PlantParams { n: 30, ..PlantParams::default() };
    let sh = Shaft::new(&p);
    let vm = sh.velocity_realization(-75.0);
    let full = sh.dense_full(-75.0);
    let zf = full.zeros().unwrap();
    let pf = full.poles().unwrap();
    let zs = vm.zeros().unwrap();
    let ps = vm.poles().unwrap();
    assert_eq!(zf.len(), zs.len() + 1);
    assert_eq!(pf.len(), ps.len() + 1);
    let near_zero = |v: &[C64]| v.iter().filter(|x| x.norm() < 1e-7).count();
    assert_eq!(near_zero(&zf), 1);
    assert_eq!(near_zero(&pf), 1);
    let matched = |a: &[C64], b: &[C64]| a.iter().all(|x| b.iter().any(|y| (x - y).norm() < 1e-7 * (1.0 + x.norm())));
    assert!(matched(&zs, &zf) && matched(&ps, &pf));
    // and the low zero pair is the paper's non-minimum-phase one at ≈ 0.59 rad/s
    let low = zs.iter().filter(|z| z.im > 0.0).min_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap();
    assert!(low.re > 0.0 && (low.im - 0.585).abs() < 0.01, "{low}");
}

#[test]
fn paper_design_satisfies_diophantine_identity() {
    let sc = Scenario::paper();
    let c = analysis::core(&sc).unwrap();
    let d = c.design.as_ref().unwrap();
    assert!(d.pfc.residual < 1e-9, "{}", d.pfc.residual);
    assert_eq!(d.pfc.f0, 0.0);
    // independent check: evaluate s D A + M B − L_d/b at a few points
    let (num, _den) = pfc::augmented_tf(&c.reduced.num, &c.reduced.den, &d.pfc);
    let scale = d.pfc.ld[0] / poly::trim(&num, 1e-13)[0];
    for s in [C64::new(0.3, 0.0), C64::new(-1.0, 2.0), C64::new(0.0, 5.0)] {
        let l = poly::eval(&d.pfc.ld, s);
        let x = poly::eval(&num, s) * scale;
        assert!((l - x).norm() < 1e-9 * l.norm(), "{l} vs {x}");
    }
    // F is (24)-shaped: relative degree 1, negative leading coefficient, one unstable pole
    assert_eq!(poly::degree(&d.pfc.den), 5);
    assert_eq!(poly::degree(&d.pfc.num), 4);
    assert!(d.pfc.gain < 0.0);
    assert_eq!(d.pfc.poles.iter().filter(|p| p.re > 0.0).count(), 1);
    assert!(d.aspr_reduced.aspr && d.aspr_reduced.hf_gain < 0.0);
}

/// Dense closed loop of the PI (16) on the velocity realization, built independently of
/// the tridiagonal construction of the library.
fn pi_abscissa_dense(ss: &StateSpace, kp: f64, ti: f64) -> f64 {
    let n = ss.order();
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n)).copy_from(&(&ss.a - &ss.b * ss.c.transpose() * kp));
    for i in 0..n {
        a[(i, n)] = ss.b[i] * kp / ti;
        a[(n, i)] = -ss.c[i];
    }
    dense_eigenvalues(&a).unwrap().iter().map(|x| x.re).fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn reported_thresholds_are_stability_boundaries() {
    let sc = Scenario::paper();
    let c = analysis::core(&sc).unwrap();
    let th = analysis::thresholds(&sc, &c).unwrap();
    let vm = c.plant.to_dense();
    assert_eq!(th.pi_kp_stable.len(), 1, "{:?}", th.pi_kp_stable);
    let (lo, hi) = th.pi_kp_stable[0];
    let ti = sc.controller.ti;
    assert!(pi_abscissa_dense(&vm, lo * 0.999, ti) > 0.0);
    assert!(pi_abscissa_dense(&vm, lo * 1.001, ti) < 0.0);
    assert!(pi_abscissa_dense(&vm, (lo * hi).sqrt(), ti) < 0.0);
    assert!(pi_abscissa_dense(&vm, hi * 0.999, ti) < 0.0);
    assert!(pi_abscissa_dense(&vm, hi * 1.001, ti) > 0.0);
    // k*: reduced P_r + F as a state-space model (not the polynomials the library uses)
    let d = c.design.as_ref().unwrap();
    let sign = d.aspr_reduced.feedback_sign();
    assert_eq!(sign, -1.0);
    let f = analysis::pfc_statespace(&d.pfc).unwrap();
    let red = StateSpace::from_tf(&c.reduced.num, &c.reduced.den).unwrap().parallel(&f);
    let ab = |ss: &StateSpace, k: f64| {
        dense_eigenvalues(&ss.closed_loop_a(sign * k)).unwrap().iter().map(|x| x.re).fold(f64::NEG_INFINITY, f64::max)
    };
    let ks = th.k_star_reduced.unwrap();
    assert!(ab(&red, ks * 0.999) > 0.0 && ab(&red, ks * 1.001) < 0.0);
    assert!(ab(&red, 1e7) < 0.0);
    let kf = th.k_star_full.unwrap();
    let full = analysis::augmented_full(&c, &d.pfc).unwrap();
    assert!(ab(&full, kf * 0.999) > 0.0 && ab(&full, kf * 1.001) < 0.0);
    assert!(kf > ks, "the truncated modes should demand more gain");
}

#[test]
fn crossings_are_sign_changes_of_the_spectrum() {
    let sc = Scenario::paper();
    let sw = analysis::sweep(&sc).unwrap();
    let sh = Shaft::new(&sc.plant);
    let kz = sw.zero_crossing_kfr.unwrap();
    let maxre = |v: Vec<C64>| v.iter().map(|x| x.re).fold(f64::NEG_INFINITY, f64::max);
    assert!(maxre(sh.velocity_realization(kz + 1e-3).zeros().unwrap()) < 0.0);
    assert!(maxre(sh.velocity_realization(kz - 1e-3).zeros().unwrap()) > 0.0);
    let kr = sw.real_pole_crossing_kfr.unwrap();
    let realmax = |v: Vec<C64>| v.iter().filter(|x| x.im == 0.0).map(|x| x.re).fold(f64::NEG_INFINITY, f64::max);
    assert!(realmax(sh.velocity_realization(kr + 1e-3).poles().unwrap()) < 0.0);
    assert!(realmax(sh.velocity_realization(kr - 1e-3).poles().unwrap()) > 0.0);
    // the rigid-body real pole crosses where the friction slope cancels the total damping
    // (structural γL plus the motor's share): k_fr ≈ −(γ L + β ρ h² / G)
    let p = &sc.plant;
    let h = p.l / p.n as f64;
    let expect = -(p.gamma * p.l + p.beta * p.rho * h * h / p.g);
    assert!((kr - expect).abs() < 0.05 * expect.abs(), "{kr} vs {expect}");
    assert_eq!(sw.kfr.len(), sc.analysis.sweep_points);
}

#[test]
fn bad_scenarios_name_the_key() {
    let e = Scenario::from_toml_str("[plant]\nJ3 = 1.0\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains("J3"), "{e}");
    let e = Scenario::from_toml_str("[plant]\nJ1 = -150\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains("plant.J1") && e.contains("-150"), "{e}");
    let e = Scenario::from_toml_str("[plant]\nn = 1\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains("plant.n") && e.contains('1'), "{e}");
    let e = Scenario::from_toml_str("[plant]\nrho = -8000\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains("plant.rho"), "{e}");
    let e = Scenario::from_toml_str("[controller]\nlambda = -0.1\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains("controller.lambda"), "{e}");
    let e = Scenario::from_toml_str("[frictoin]\ntau_co = 1\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains("frictoin"), "{e}");
    let e = Scenario::from_toml_str("[plant]\nG = \"steel\"\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains('G'), "{e}");
    // a wrong L_d degree is a design error, reported, not a crash
    let sc = Scenario::from_toml_str("[design]\nld_factors = [[1, 1], [1, 2]]\n", "x.toml").unwrap();
    let c = analysis::core(&sc).unwrap();
    let e = c.design.unwrap_err().to_string();
    assert!(e.contains("degree 2") && e.contains("degree 9"), "{e}");
}

#[test]
fn paper_scenario_file_is_the_default() {
    let sc = common::scenario("paper.toml");
    let d = Scenario::paper();
    assert_eq!(sc.plant, d.plant);
    assert_eq!(sc.friction, d.friction);
    assert_eq!(sc.design, d.design);
}

/// The frequency-response margins (linear::nyquist) agree with the eigenvalue scans of the
/// root loci: PI interval and k* of the full-order P̃, at the nominal design and at a
/// varied plant (J2 and tau_st changed, F kept). Tolerance 1e-5 relative: the scans are
/// bisected to 1e-7, the crossings to 1e-13 in ω.
#[test]
fn nyquist_margins_match_eigenvalue_scans() {
    use pfclab::analysis;
    let nominal = pfclab::scenario::Scenario::paper();
    let c0 = analysis::core(&nominal).unwrap();
    let d = c0.design.as_ref().unwrap().clone();
    let sign = d.aspr_reduced.feedback_sign();
    for (j2, tau) in [(1.0, 1.0), (1.5, 0.5)] {
        let mut sc = nominal.clone();
        sc.plant.j2 *= j2;
        sc.friction.tau_st *= tau;
        sc.analysis.locus_points_per_decade = 8;
        let core = analysis::core(&sc).unwrap();
        let mut core_f = core.clone();
        core_f.design = Ok(d.clone()); // nominal F on the varied plant
        let th = analysis::thresholds(&sc, &core_f).unwrap();
        let pi = analysis::pi_margins(&core.plant, &core.poles, &core.zeros, sc.controller.ti).unwrap();
        let iv: Vec<(f64, f64)> = pi
            .stable
            .iter()
            .map(|&(a, b)| (a, b.min(sc.analysis.kp_range[1])))
            .filter(|iv| iv.1 > sc.analysis.kp_range[0])
            .collect();
        assert_eq!(iv.len(), th.pi_kp_stable.len(), "PI intervals {iv:?} vs {:?}", th.pi_kp_stable);
        for (a, b) in iv.iter().zip(&th.pi_kp_stable) {
            assert!((a.0 / b.0 - 1.0).abs() < 1e-5 && (a.1 / b.1 - 1.0).abs() < 1e-5, "PI {a:?} vs {b:?}");
        }
        let pf = analysis::pfc_margins(&core.plant, &core.poles, &core.zeros, &d.pfc, sign).unwrap();
        let ks = pf.k_star();
        match (ks, th.k_star_full) {
            (Some(a), Some(b)) => assert!((a / b - 1.0).abs() < 1e-5, "k* {a} vs {b}"),
            (a, b) => assert_eq!(a.is_some(), b.is_some(), "k* {a:?} vs {b:?}"),
        }
        // minimum phase from the count at g → ∞ = RHP zeros of the dense P + F
        let aspr = analysis::aspr_full(&core_f, &d.pfc).unwrap();
        let rhp_zeros = aspr.zeros.iter().filter(|z| z.re > 0.0).count() as i32;
        assert_eq!(pf.z_inf, rhp_zeros);
    }
}

/// `[plant] G = 7e-4` at n = 8 (an input the `analyze` fuzz target reaches, as it clamps n to 8):
/// the reduced plant's numerator is NaN, on which nalgebra's SVD of the Sylvester matrix of
/// (20) would iterate forever, so that `pfclab analyze` would never return. The design
/// refuses non-finite entries and caps the SVD's iterations: the analysis returns (in
/// milliseconds) with the design's error.
#[test]
fn analysis_of_a_tiny_shear_modulus_returns() {
    let mut sc = Scenario::from_toml_str("\n[plant]\nG=7e-4 ", "fuzz.toml").unwrap();
    sc.plant.n = 8;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let r = analysis::analyze(&sc)
            .map(|a| a.core.design.as_ref().err().map(|e| e.to_string()))
            .map_err(|e| e.to_string());
        let _ = tx.send(r);
    });
    let r = rx
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("analysis of G = 7e-4, n = 8 did not return within 60 s");
    let e = r.as_ref().ok().and_then(|e| e.clone()).unwrap_or_default();
    assert!(
        e.contains("SVD of the Sylvester matrix of (20) did not converge") && e.contains("non-finite entries"),
        "{r:?}"
    );
}
