//! The figures the README reports, pinned: a change that moves one of them fails
//! here. Each tolerance says why it is what it is. The runs are deterministic (same inputs,
//! same bits), so the tolerances only absorb the README's rounding, not noise.

mod common;

use common::{run1, scenario, Pfclab};
use pfclab::sim::CaseResult;

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!((got - want).abs() <= tol, "{what}: {got} vs README {want} (± {tol})");
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Quadratic s² + a s + b of a complex pair [re, im].
fn quad(p: &serde_json::Value) -> (f64, f64) {
    let (re, im) = (f(&p[0]), f(&p[1]));
    (-2.0 * re, re * re + im * im)
}

/// `pfclab analyze --json --no-timing` on the paper's design (n = 100): the numbers of the
/// README's "paper vs pfclab" table, from the CLI as a user gets them.
#[test]
fn analyze_reports_the_readme_numbers() {
    let v = Pfclab::new(["analyze", "scenarios/paper.toml", "--json", "--no-timing"]).json();
    // crossings: bisected to 1e-7 relative; the README prints 4 digits, so half a unit of
    // the last printed digit (5e-5) is the tolerance
    close("zero pair crossing", f(&v["zero_crossing_kfr"]), -0.2526, 5e-5);
    close("real pole crossing", f(&v["real_pole_crossing_kfr"]), -0.7954, 5e-5);
    close("complex pair crossing", f(&v["complex_pole_crossing_kfr"]), -15.33, 5e-3);
    // PI interval 115.7 … 1341.8 (bisected to 1e-7 relative): half a unit of the printed 0.1
    // plus the bisection width
    let pi = &v["thresholds"]["pi_kp_stable"];
    close("PI k_P lower", f(&pi[0]), 115.7, 0.05);
    close("PI k_P upper", f(&pi[1]), 1341.8, 0.05 + 1e-6 * 1341.8);
    // k*: 3606 (4 digits printed) and 1.12e5 (1.122e5 in the table, 4 digits)
    close("k* reduced", f(&v["thresholds"]["k_star_reduced"]), 3606.0, 0.5);
    close("k* full order", f(&v["thresholds"]["k_star_full"]), 1.122e5, 50.0);
    // F(s) = −0.01365 s(s² − 1.849 s + 3.246)(s + 13.83) / (s + 0.1939)(s² + 0.9032 s + 3.767)(s − 10.49)(s + 19):
    // 4 printed digits, so half a unit of the 4th digit, relative (5e-4)
    let rel = |what: &str, got: f64, want: f64| close(what, got, want, 5e-4 * want.abs());
    let p = &v["pfc"];
    rel("F gain", f(&p["gain"]), -0.01365);
    assert_eq!(p["num"].as_array().unwrap().last().unwrap().as_f64(), Some(0.0), "F(0) = 0: the factor s");
    let zeros = p["zeros"].as_array().unwrap();
    let poles = p["poles"].as_array().unwrap();
    assert_eq!((zeros.len(), poles.len()), (4, 5));
    let zpair = zeros.iter().find(|z| f(&z[1]) > 0.0).unwrap();
    let (a, b) = quad(zpair);
    rel("F zero pair s¹", a, -1.849);
    rel("F zero pair s⁰", b, 3.246);
    let zreal: Vec<f64> = zeros.iter().filter(|z| f(&z[1]) == 0.0).map(|z| f(&z[0])).collect();
    assert!(zreal.iter().any(|&z| z.abs() < 1e-12), "{zreal:?}");
    assert!(zreal.iter().any(|&z| (z + 13.83).abs() < 5e-4 * 13.83), "{zreal:?}");
    let ppair = poles.iter().find(|z| f(&z[1]) > 0.0).unwrap();
    let (a, b) = quad(ppair);
    rel("F pole pair s¹", a, 0.9032);
    rel("F pole pair s⁰", b, 3.767);
    let mut preal: Vec<f64> = poles.iter().filter(|z| f(&z[1]) == 0.0).map(|z| f(&z[0])).collect();
    preal.sort_by(f64::total_cmp);
    assert_eq!(preal.len(), 3);
    rel("F pole", preal[0], -19.0);
    rel("F pole", preal[1], -0.1939);
    rel("F unstable pole", preal[2], 10.49);
    // ASPR: high-frequency gains −0.007657 (reduced), −0.007013 (full), C B = 0.0066401
    rel("hf gain P_r + F", f(&v["augmented"]["hf_gain"]), -0.007657);
    rel("hf gain P + F", f(&v["augmented"]["hf_gain_full"]), -0.007013);
    rel("C B", f(&v["hf_gain"]), 0.0066401);
    assert_eq!(v["augmented"]["aspr_reduced"], true);
    assert_eq!(v["augmented"]["aspr_full"], true);
}

/// Scenario 1 (README "pfclab run --all", Table 2 case 1): the step measures after 30 s and
/// the adapted gain.
#[test]
fn scenario1_measures_and_k_final() {
    let c = run1(&scenario("scenario1-tracking.toml"));
    // times are read on the 10 ms output grid, printed with 2 decimals: ± one sample
    let t = |what: &str, got: Option<f64>, want: f64| close(what, got.unwrap_or(f64::NAN), want, 0.01 + 1e-9);
    t("φ̇0 rise", c.omega0.t_rise, 9.80);
    t("φ̇0 settle", c.omega0.t_settle, 24.46);
    t("φ̇L rise", c.omega_l.t_rise, 8.02);
    t("φ̇L settle", c.omega_l.t_settle, 17.26);
    t("|e| ≤ λ after", c.t_adapted, 3.96);
    // overshoot in %, printed with 2 decimals: half a unit of the last digit
    close("φ̇0 overshoot %", c.omega0.overshoot_pct, 7.73, 0.005);
    close("φ̇L overshoot %", c.omega_l.overshoot_pct, 9.41, 0.005);
    // k_final = 15255 (converge table, 5 digits): half a unit of the last digit
    close("k_final", c.k_final, 15255.0, 0.5);
}

fn at(c: &CaseResult, t: f64) -> (f64, f64) {
    let i = c.trace.t.iter().position(|&x| (x - t).abs() < 1e-9).unwrap();
    (c.trace.omega0[i], c.trace.omega_l[i])
}

/// The PI trajectories (Figs. 5, 6) at a few times. Tightening the tolerances 1000× changes
/// the trajectories by < 1e-4 rad/s (tests/sim.rs), so 1e-3 rad/s holds across integrator
/// settings but not across a change of the model or of the controller.
#[test]
fn pi_trajectories_at_a_few_times() {
    let c = run1(&scenario("pi-kp405.toml"));
    for (t, w0, wl) in [
        (1.0, 1.7221366, 0.0393972),
        (5.0, 2.1211900, 2.6218552),
        (10.0, 2.6774493, 3.0948992),
        (20.0, 1.9725180, 2.1393655),
        (40.0, 2.2840136, 2.5135021),
    ] {
        let (a, b) = at(&c, t);
        close(&format!("k_P = 405: φ̇0({t})"), a, w0, 1e-3);
        close(&format!("k_P = 405: φ̇L({t})"), b, wl, 1e-3);
    }
    close("k_P = 405: φ̇0 overshoot %", c.omega0.overshoot_pct, 45.34, 0.005);
    // k_P = 2e5: φ̇0 held at 2 rad/s ± 1 % after the first second while φ̇L limit-cycles with
    // a half peak-to-peak of 1.966 rad/s in the last 5 s (README: ±1.97)
    let c = run1(&scenario("pi-kp2e5.toml"));
    for t in [5.0, 10.0, 20.0, 40.0, 60.0] {
        let (a, _) = at(&c, t);
        close(&format!("k_P = 2e5: φ̇0({t})"), a, 2.0, 0.02);
    }
    let tail: Vec<f64> = c.trace.t.iter().zip(&c.trace.omega_l).filter(|(t, _)| **t >= 55.0).map(|(_, w)| *w).collect();
    let (lo, hi) = tail.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &w| (a.min(w), b.max(w)));
    close("k_P = 2e5: φ̇L half peak-to-peak", 0.5 * (hi - lo), 1.966, 0.005);
}
