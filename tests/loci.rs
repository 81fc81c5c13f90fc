//! The structured root loci and thresholds against dense eigenvalue problems built
//! independently of the tridiagonal forms: the paper's dense model (10)-(11) in [φ; ω]
//! (2(n + 1) states, the angle mode included) and F in its controllable canonical form,
//! balanced, by nalgebra's Schur decomposition.

mod common;

use nalgebra::DMatrix;
use pfclab::analysis::{self, Core, IntervalMethod};
use pfclab::linear::statespace::StateSpace;
use pfclab::linear::tf::Locus;
use pfclab::linear::tridiag::{dense_eigenvalues, C64};
use pfclab::model::shaft::Shaft;
use pfclab::scenario::Scenario;

/// The dense P of (10)-(11) at the core's slope, y = φ̇₀.
fn dense_plant(sc: &Scenario, core: &Core) -> StateSpace {
    Shaft::new(&sc.plant).dense_full(core.slope.kfr)
}

/// The dense P + F (19) with F from its polynomials.
fn dense_p_tilde(sc: &Scenario, core: &Core) -> StateSpace {
    let f = &core.design.as_ref().expect("a PFC design").pfc;
    dense_plant(sc, core).parallel(&StateSpace::from_tf(&f.num, &f.den).unwrap())
}

/// The dense closed loop of the PI (16): u = k_P (e + x_I / T_I), ẋ_I = e, e = r − y.
fn dense_pi(ss: &StateSpace, kp: f64, ti: f64) -> DMatrix<f64> {
    let n = ss.order();
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n)).copy_from(&(&ss.a - &ss.b * ss.c.transpose() * kp));
    for i in 0..n {
        a[(i, n)] = ss.b[i] * kp / ti;
        a[(n, i)] = -ss.c[i];
    }
    a
}

/// The eigenvalues of `m` after balancing it (D⁻¹ m D with D a diagonal of powers of two,
/// chosen so that each row and its column have about the same off-diagonal 1-norm, as
/// LAPACK's gebal does): the dense model's entries span ten orders of magnitude at high
/// gains, and the Schur decomposition of the unbalanced matrix is accurate only to ε‖m‖.
fn balanced_eigenvalues(mut m: DMatrix<f64>) -> Vec<C64> {
    let n = m.nrows();
    for _ in 0..100 {
        let mut changed = false;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&j| j != i).map(|j| m[(j, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&j| j != i).map(|j| m[(i, j)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let f = 2f64.powi((0.5 * (r / c).log2()).round() as i32);
            if c * f + r / f < 0.95 * (c + r) {
                for j in 0..n {
                    m[(j, i)] *= f;
                    m[(i, j)] /= f;
                }
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    dense_eigenvalues(&m).unwrap()
}

fn abscissa(v: &[C64]) -> f64 {
    v.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
}

/// The largest relative distance |λ − μ|/|λ| from an eigenvalue of one set to the nearest of
/// the other, both ways; the dense set has one more, the angle mode at s = 0 (its |s| is
/// returned), which is left out.
fn spectra_distance(structured: &[C64], dense: &[C64]) -> (f64, f64) {
    let mut dense = dense.to_vec();
    let (j0, _) = dense.iter().enumerate().min_by(|a, b| a.1.norm().total_cmp(&b.1.norm())).unwrap();
    let angle = dense.swap_remove(j0).norm();
    assert_eq!(structured.len(), dense.len(), "one eigenvalue per state");
    let near = |z: &C64, set: &[C64]| set.iter().map(|w| (w - z).norm()).fold(f64::INFINITY, f64::min) / z.norm();
    let a = structured.iter().map(|z| near(z, &dense)).fold(0.0, f64::max);
    let b = dense.iter().map(|z| near(z, structured)).fold(0.0, f64::max);
    (a.max(b), angle)
}

/// Every `step`-th gain of a locus and its last one.
fn sampled(l: &Locus, step: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (0..l.len()).step_by(step).collect();
    if v.last() != Some(&(l.len() - 1)) {
        v.push(l.len() - 1);
    }
    v
}

/// The dense copy of a tridiagonal matrix balanced by the diagonal similarity that makes
/// |lower| = |upper| (no rounding: the product of each pair is kept), its eigenvalues by
/// nalgebra's Schur decomposition.
fn balanced_tridiagonal_eigenvalues(t: &pfclab::linear::tridiag::Tridiag) -> Vec<C64> {
    let n = t.dim();
    let mut dsc = vec![1.0; n];
    for i in 0..n - 1 {
        dsc[i + 1] = dsc[i] * (t.lower[i].abs() / t.upper[i].abs()).sqrt();
    }
    let mut m = t.to_dense();
    for i in 0..n {
        for j in 0..n {
            m[(i, j)] *= dsc[j] / dsc[i];
        }
    }
    dense_eigenvalues(&m).unwrap()
}

/// The largest relative distance |λ − μ|/|λ| between two spectra of the same size, nearest to
/// nearest, both ways.
fn distance(a: &[C64], b: &[C64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let near = |z: &C64, set: &[C64]| set.iter().map(|w| (w - z).norm()).fold(f64::INFINITY, f64::min) / z.norm();
    a.iter().map(|z| near(z, b)).fold(0.0, f64::max).max(b.iter().map(|z| near(z, a)).fold(0.0, f64::max))
}

/// The full-order P̃ locus and the PI locus of a scenario against dense eigenvalues at
/// sampled gains, every eigenvalue relative to its modulus:
///
/// - against the Schur decomposition of the same closed loop (the tridiagonal matrix, dense
///   and balanced): within 1e-8 at every sampled gain;
/// - against the independent dense model (P of (10)-(11), F in controllable canonical form,
///   balanced): within 1e-8 up to k = 1e7 and 1e-6 above, where that reference loses digits
///   in proportion to k (its eigenvalues near the zeros of P̃ are ill-conditioned in the
///   canonical form: 3.7e-9 at k = 1e7, 9e-8 at 1e8, while the tridiagonal one stays at 3e-10).
fn loci_match_dense(sc: &Scenario) {
    let core = analysis::core(sc).unwrap();
    let loci = analysis::loci(sc, &core).unwrap();
    let d = core.design.as_ref().unwrap();
    let sign = d.aspr_reduced.feedback_sign();
    let full = loci.p_tilde_full.as_ref().expect("the full-order locus");
    let methods = loci.p_tilde_full_methods.unwrap();
    assert_eq!(methods.dense, 0, "{methods:?}");
    assert!(methods.continued > methods.total() / 2, "mostly continued: {methods:?}");
    let f_ss = StateSpace::from_tf(&d.pfc.num, &d.pfc.den).unwrap();
    let tf = f_ss.tridiagonal_form().unwrap();
    let ss = dense_p_tilde(sc, &core);
    let (mut same, mut indep) = (0.0f64, 0.0f64);
    for i in sampled(full, 8) {
        let k = full.gains[i];
        let t = analysis::pfc_closed_loop(&core.plant, &tf, sign, k).unwrap();
        let e = distance(&full.poles[i], &balanced_tridiagonal_eigenvalues(&t));
        assert!(e < 1e-8, "{}: P̃ at k = {k:e}: {e:e} from the dense eigenvalues of the same loop", sc.name);
        same = same.max(e);
        let (e, angle) = spectra_distance(&full.poles[i], &balanced_eigenvalues(ss.closed_loop_a(sign * k)));
        assert!(angle < 1e-6, "{}: the dense angle mode at |s| = {angle:e}", sc.name);
        let tol = if k <= 1e7 { 1e-8 } else { 1e-6 };
        assert!(e < tol, "{}: P̃ at k = {k:e}: {e:e} from the dense model", sc.name);
        indep = indep.max(if k <= 1e7 { e } else { 0.0 });
    }
    let plant = dense_plant(sc, &core);
    for i in sampled(&loci.pi, 6) {
        let kp = loci.pi.gains[i];
        let e = distance(
            &loci.pi.poles[i],
            &balanced_tridiagonal_eigenvalues(&analysis::pi_closed_loop(&core.plant, kp, sc.controller.ti)),
        );
        assert!(e < 1e-8, "{}: PI at k_P = {kp:e}: {e:e} from the dense eigenvalues of the same loop", sc.name);
        same = same.max(e);
        let (e, _) = spectra_distance(&loci.pi.poles[i], &balanced_eigenvalues(dense_pi(&plant, kp, sc.controller.ti)));
        let tol = if kp <= 1e6 { 1e-8 } else { 1e-6 };
        assert!(e < tol, "{}: PI at k_P = {kp:e}: {e:e} from the dense model", sc.name);
        indep = indep.max(if kp <= 1e6 { e } else { 0.0 });
    }
    eprintln!("{}: structured loci within {same:.2e} of the same loops' dense eigenvalues, {indep:.2e} of the dense model's (k ≤ 1e7, k_P ≤ 1e6)", sc.name);
}

#[test]
fn the_loci_of_our_f_are_the_dense_eigenvalues() {
    loci_match_dense(&Scenario::paper());
}

#[test]
fn the_loci_of_the_papers_f24_are_the_dense_eigenvalues() {
    let sc = common::scenario("paper-f24.toml");
    assert!(sc.design.given_pfc.is_some(), "the scenario gives (24)");
    loci_match_dense(&sc);
}

/// Stable intervals by a dense eigenvalue scan: 8 gains per decade, each change of stability
/// bisected (in log k) to 1e-10 (the analysis' scans bisected to 1e-7).
fn dense_scan(lo: f64, hi: f64, abscissa_at: &dyn Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let (a, b) = (lo.log10(), hi.log10());
    let m = ((b - a) * 8.0).ceil() as usize;
    let grid: Vec<f64> = (0..=m).map(|i| 10f64.powf(a + (b - a) * i as f64 / m as f64)).collect();
    let stable: Vec<bool> = grid.iter().map(|&k| abscissa_at(k) < 0.0).collect();
    let edge = |mut x: f64, mut y: f64, sx: bool| {
        while y / x > 1.0 + 1e-10 {
            let mid = (x * y).sqrt();
            if (abscissa_at(mid) < 0.0) == sx {
                x = mid;
            } else {
                y = mid;
            }
        }
        (x * y).sqrt()
    };
    let mut out = Vec::new();
    let mut start = stable[0].then_some(lo);
    for i in 0..m {
        match (stable[i], stable[i + 1]) {
            (false, true) => start = Some(edge(grid[i], grid[i + 1], false)),
            (true, false) => out.push((start.take().unwrap_or(lo), edge(grid[i], grid[i + 1], true))),
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, hi));
    }
    out
}

fn assert_intervals(what: &str, got: &[(f64, f64)], want: &[(f64, f64)], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        let rel = (g.0 / w.0 - 1.0).abs().max((g.1 / w.1 - 1.0).abs());
        assert!(rel < tol, "{what}: {g:?} vs {want:?}: {rel:e}");
    }
}

/// The thresholds of the analysis (the frequency response's crossings, confirmed by the
/// structured loci) are those of a dense eigenvalue scan to within the scans' resolution
/// (bisection to 1e-7): the PI k_P interval, k*_full with our F and with the paper's F(24).
/// The scans take the dense copy of the velocity realization (the dense model of (10)-(11)
/// has the angle mode at s = 0 in every closed loop, whose sign is rounding).
#[test]
fn thresholds_are_those_of_a_dense_eigenvalue_scan() {
    for (sc, with_pi) in [(Scenario::paper(), true), (common::scenario("paper-f24.toml"), false)] {
        let core = analysis::core(&sc).unwrap();
        let th = analysis::thresholds(&sc, &core).unwrap();
        assert!(
            matches!(th.method_full, IntervalMethod::Nyquist { confirmed } if confirmed > 50),
            "{:?}",
            th.method_full
        );
        let d = core.design.as_ref().unwrap();
        let sign = d.aspr_reduced.feedback_sign();
        let f = &d.pfc;
        let ss = core.plant.to_dense().parallel(&StateSpace::from_tf(&f.num, &f.den).unwrap());
        let [lo, hi] = sc.analysis.k_range;
        let want = dense_scan(lo, hi, &|k| abscissa(&dense_eigenvalues(&ss.closed_loop_a(sign * k)).unwrap()));
        assert_intervals(&format!("{}: k intervals", sc.name), &th.k_stable_full, &want, 1e-7);
        let ks = th.k_star_full.expect("k*_full in range");
        eprintln!("{}: k*_full = {ks:.10e}, dense scan {:.10e}", sc.name, want.last().unwrap().0);
        if with_pi {
            assert!(matches!(th.method_pi, IntervalMethod::Nyquist { .. }), "{:?}", th.method_pi);
            let plant = core.plant.to_dense();
            let ti = sc.controller.ti;
            let [lo, hi] = sc.analysis.kp_range;
            let want = dense_scan(lo, hi, &|kp| abscissa(&dense_eigenvalues(&dense_pi(&plant, kp, ti)).unwrap()));
            assert_intervals("PI k_P intervals", &th.pi_kp_stable, &want, 1e-7);
        }
    }
}
