//! Rodas4 apart from the closed loop: the stepper through its problem trait on
//! small dense problems with known solutions. It shows the order of the method (global
//! error ∝ h⁴), of its embedded estimate (local error ∝ h⁴, an order-3 solution), its
//! L-stability on a stiff 2×2 system, the tolerance an adaptive run meets, and the limits
//! of [`Rodas4Options`] (cancel interval, step cap, underflow).
//!
//! Observed orders come from halving h: p = log2(e(h) / e(h/2)). The bounds 3.7..4.3 (and
//! 4.7..5.3 for a local error of order 5) fail for the neighbouring orders.

use nalgebra::DMatrix;
use pfclab::sim::rodas4::{Attempt, OdeProblem, Rodas4, Rodas4Options};
use pfclab::sim::run_types::{Divergence, Tolerances};
use pfclab::Error;

type Field = Box<dyn Fn(&[f64], &mut [f64])>;
type Jac = Box<dyn Fn(&[f64]) -> DMatrix<f64>>;

/// A small dense problem: f and its exact Jacobian; W = I − gJ by a pivoted LU.
struct Dense {
    n: usize,
    f: Field,
    jac: Jac,
    lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    rhs_calls: usize,
}

impl Dense {
    fn new(n: usize, f: Field, jac: Jac) -> Self {
        Self { n, f, jac, lu: None, rhs_calls: 0 }
    }

    /// ẏ = A y.
    fn linear(a: DMatrix<f64>) -> Self {
        let (a1, a2) = (a.clone(), a.clone());
        Self::new(
            a.nrows(),
            Box::new(move |x, f| {
                let y = &a1 * nalgebra::DVector::from_column_slice(x);
                f.copy_from_slice(y.as_slice());
            }),
            Box::new(move |_| a2.clone()),
        )
    }
}

impl OdeProblem for Dense {
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&mut self, x: &[f64], f: &mut [f64]) {
        self.rhs_calls += 1;
        (self.f)(x, f);
    }
    fn prepare(&mut self, x: &[f64], g: f64) -> bool {
        let w = DMatrix::identity(self.n, self.n) - (self.jac)(x) * g;
        let lu = w.lu();
        let ok = lu.is_invertible();
        self.lu = Some(lu);
        ok
    }
    fn solve(&mut self, b: &mut [f64]) {
        let v = self.lu.as_ref().unwrap().solve(&nalgebra::DVector::from_column_slice(b)).unwrap();
        b.copy_from_slice(v.as_slice());
    }
}

/// Limits for fixed steps h: the first and largest step h, and tolerances so loose
/// (err ≈ |k_6| ≪ 0.66, where the controller would shrink the step) that every step is
/// accepted at h; the runs assert it.
fn fixed(h: f64) -> Rodas4Options {
    Rodas4Options { initial_step: h, ..Rodas4Options::from(Tolerances { rtol: 1.0, atol: 1.0, max_step: h }) }
}

/// Integrates `p` from `y0` over [0, t_end] in `n` equal steps; the end state.
fn fixed_run(p: &mut Dense, y0: &[f64], t_end: f64, n: usize) -> Vec<f64> {
    let h = t_end / n as f64;
    let mut r = Rodas4::new(p, fixed(h));
    let mut x = y0.to_vec();
    let mut t = 0.0;
    let mut hmin = f64::INFINITY;
    let mut hmax = 0.0f64;
    let div = r
        .run(
            p,
            &mut t,
            t_end,
            &mut x,
            |t0, _, _, t1, _, _| {
                hmin = hmin.min(t1 - t0);
                hmax = hmax.max(t1 - t0);
            },
            None,
        )
        .unwrap();
    assert!(div.is_none());
    assert_eq!((r.stats.steps, r.stats.rejected), (n, 0), "not {n} fixed steps");
    assert!((hmin - h).abs() <= 1e-12 * h && (hmax - h).abs() <= 1e-12 * h, "steps {hmin}..{hmax}, not {h}");
    assert_eq!(t, t_end);
    x
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// Observed orders from errors at h, h/2, h/4, ….
fn orders(e: &[f64]) -> Vec<f64> {
    e.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// The global errors at t_end of fixed-step runs with n = n0, 2n0, 4n0, … steps.
fn global_errors(mk: &dyn Fn() -> Dense, y0: &[f64], exact: &[f64], t_end: f64, n0: usize, levels: usize) -> Vec<f64> {
    (0..levels).map(|j| dist(&fixed_run(&mut mk(), y0, t_end, n0 << j), exact)).collect()
}

fn sci(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ")
}

fn assert_order(name: &str, e: &[f64], lo: f64, hi: f64) {
    let p = orders(e);
    eprintln!("{name}: errors {}, observed orders {p:.3?}", sci(e));
    for q in &p {
        assert!((lo..=hi).contains(q), "{name}: observed order {q:.3} outside {lo}..{hi} (errors {})", sci(e));
    }
}

/// ẏ = λy, λ = −1 (real): the global error at t = 1 falls as h⁴.
#[test]
fn order_four_on_real_lambda() {
    let mk = || Dense::linear(DMatrix::from_element(1, 1, -1.0));
    let e = global_errors(&mk, &[1.0], &[(-1.0f64).exp()], 1.0, 8, 5);
    assert_order("y' = -y", &e, 3.7, 4.3);
}

/// ẏ = λy, λ = ±2πi, as the real 2×2 rotation: one revolution, global error ∝ h⁴.
#[test]
fn order_four_on_rotation() {
    let w = 2.0 * std::f64::consts::PI;
    let mk = || Dense::linear(DMatrix::from_row_slice(2, 2, &[0.0, -w, w, 0.0]));
    let e = global_errors(&mk, &[1.0, 0.0], &[1.0, 0.0], 1.0, 16, 5);
    assert_order("rotation", &e, 3.7, 4.3);
}

/// Kaps' problem (a classic test of Rosenbrock methods), here with ε = 1, not stiff: ẏ₁ = −3y₁ + y₂², ẏ₂ = y₁ − y₂(1 + y₂), y(0) = (1, 1), exact y = (e^{−2t}, e^{−t}).
/// Nonlinear and coupled, with a Jacobian that changes along the way: order 4 holds with the
/// exact Jacobian beyond linear problems.
fn kaps() -> Dense {
    Dense::new(
        2,
        Box::new(|x, f| {
            f[0] = -3.0 * x[0] + x[1] * x[1];
            f[1] = x[0] - x[1] * (1.0 + x[1]);
        }),
        Box::new(|x| DMatrix::from_row_slice(2, 2, &[-3.0, 2.0 * x[1], 1.0, -1.0 - 2.0 * x[1]])),
    )
}

fn kaps_exact(t: f64) -> Vec<f64> {
    vec![(-2.0 * t).exp(), (-t).exp()]
}

#[test]
fn order_four_on_nonlinear_kaps() {
    let e = global_errors(&kaps, &[1.0, 1.0], &kaps_exact(1.0), 1.0, 8, 5);
    assert_order("Kaps", &e, 3.7, 4.3);
}

/// One step of size h from y0: (the embedded estimate |k_6| as RMS, the local error of y₁).
fn one_step(p: &mut Dense, y0: &[f64], h: f64, exact: &dyn Fn(f64) -> Vec<f64>) -> (f64, f64) {
    // rtol 0, atol 1: err is the RMS of k_6 itself
    let opts =
        Rodas4Options { initial_step: h, ..Rodas4Options::from(Tolerances { rtol: 0.0, atol: 1.0, max_step: h }) };
    let mut r = Rodas4::new(p, opts);
    let mut x = y0.to_vec();
    let mut t = 0.0;
    r.begin_segment(p, &x);
    assert_eq!(r.attempt(p, &mut t, h, &mut x, &mut |_, _, _, _, _, _| {}).unwrap(), Attempt::Accepted);
    (r.err, dist(&x, &exact(h)))
}

/// The embedded solution has order 3: its local error, the estimate k_6, falls as h⁴, while
/// the local error of the order-4 solution falls as h⁵.
#[test]
fn embedded_estimate_is_order_three() {
    type Case = (&'static str, fn() -> Dense, &'static [f64], fn(f64) -> Vec<f64>);
    let cases: [Case; 2] = [
        ("y' = -y", || Dense::linear(DMatrix::from_element(1, 1, -1.0)), &[1.0], |t| vec![(-t).exp()]),
        ("Kaps", kaps, &[1.0, 1.0], kaps_exact),
    ];
    for (name, mk, y0, exact) in cases {
        let (mut est, mut loc) = (vec![], vec![]);
        // h = 1/40, 1/80, 1/160: the local error of y' = -y is 7e-15 at the last, still
        // above rounding
        for j in 0..3 {
            let h = 0.025 / f64::from(1 << j);
            let (e, l) = one_step(&mut mk(), y0, h, &exact);
            est.push(e);
            loc.push(l);
        }
        assert_order(&format!("{name}: estimate"), &est, 3.7, 4.3);
        assert_order(&format!("{name}: local error"), &loc, 4.7, 5.3);
        // the estimate measures the order-3 solution's error, so it exceeds the order-4 one's
        for (e, l) in est.iter().zip(&loc) {
            assert!(e > l, "{name}: estimate {e:e} below the local error {l:e}");
        }
    }
}

/// The stiff 2×2 system ẏ = A y, A = V diag(−1, −1e4) V⁻¹: in the eigenvector coordinates
/// c = V⁻¹ y the method acts on each component as one step of ẏ = λy, c ← R(hλ) c.
fn stiff() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let v = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 2.0]);
    let vi = v.clone().try_inverse().unwrap();
    let a = &v * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1.0, -1e4])) * &vi;
    (a, v, vi)
}

fn stiff_exact(v: &DMatrix<f64>, c0: &[f64], t: f64) -> Vec<f64> {
    let c = nalgebra::DVector::from_vec(vec![c0[0] * (-t).exp(), c0[1] * (-1e4 * t).exp()]);
    (v * c).as_slice().to_vec()
}

/// L-stability: the stability function R(z) of one step of ẏ = λy, z = hλ, goes to 0 as
/// z → −∞. For Rodas4 R(z) = P(z)/(1 − γz)⁶ with deg P ≤ 5 (stiffly accurate), so
/// R(z) ≈ c/z far out: |R| falls tenfold per tenfold |z|. And 0 < R(z) < 1: a stiff
/// component is damped in one step whatever h, without changing sign. An A-stable method
/// that is not L-stable (the trapezoidal rule: R → −1) would keep it alive, flipping its
/// sign every step.
#[test]
fn stability_function_vanishes_at_infinity() {
    let mut rz = vec![];
    for k in 2..=8 {
        let z = -(10f64.powi(k));
        let mut p = Dense::linear(DMatrix::from_element(1, 1, z));
        let y = fixed_run(&mut p, &[1.0], 1.0, 1);
        rz.push((z, y[0]));
    }
    eprintln!("R(z) at z = -1e2 … -1e8: {}", sci(&rz.iter().map(|p| p.1).collect::<Vec<_>>()));
    assert!(rz.iter().all(|&(_, r)| 0.0 < r && r < 1.0));
    // from |z| = 1e4 on, the next term of R, O(1/z²), is below 1 % of c/z
    for w in rz[2..].windows(2) {
        let ((z0, r0), (z1, r1)) = (w[0], w[1]);
        let q = r1 / r0;
        assert!((0.099..=0.101).contains(&q), "R({z1:e}) / R({z0:e}) = {q}, not 1/10");
    }
}

/// Steps far beyond the stiff time scale (h|λ₂| = 250 … 1000) stay stable: the stiff
/// component is damped by |R(hλ₂)| < 1 in every step, and the smooth component keeps order 4.
#[test]
fn stiff_system_large_steps() {
    let (a, v, vi) = stiff();
    let c0 = [1.0, 1.0];
    let y0 = (&v * nalgebra::DVector::from_row_slice(&c0)).as_slice().to_vec();
    let mut e = vec![];
    for j in 0..3 {
        let n = 10 << j;
        let h = 1.0 / n as f64;
        let mut p = Dense::linear(a.clone());
        let mut r = Rodas4::new(&p, fixed(h));
        let mut x = y0.clone();
        let mut t = 0.0;
        let mut stiff_c = vec![c0[1]];
        r.run(
            &mut p,
            &mut t,
            1.0,
            &mut x,
            |_, _, _, _, x1, _| {
                let c = &vi * nalgebra::DVector::from_column_slice(x1);
                stiff_c.push(c[1]);
            },
            None,
        )
        .unwrap();
        assert_eq!((r.stats.steps, r.stats.rejected), (n, 0));
        // one step of ẏ = λ₂ y: R(hλ₂), to compare with the ratio of the stiff components
        let rh = fixed_run(&mut Dense::linear(DMatrix::from_element(1, 1, -1e4)), &[1.0], h, 1)[0];
        eprintln!("h = {h}: h|λ2| = {}, R(hλ2) = {rh:.3e}, stiff component {}", h * 1e4, sci(&stiff_c[..4]));
        assert!(rh.abs() < 1.0);
        for w in stiff_c.windows(2) {
            // c ← R c, to the rounding of the 2×2 solves at |y| ≈ 1
            assert!((w[1] - rh * w[0]).abs() <= 1e-12, "stiff component {} → {}, R = {rh:e}", w[0], w[1]);
        }
        e.push(dist(&x, &stiff_exact(&v, &c0, 1.0)));
    }
    assert_order("stiff 2x2, h|λ2| = 1000, 500, 250", &e, 3.7, 4.3);
}

/// The adaptive run on the stiff system, from an initial state with the stiff transient,
/// meets its tolerance against the exact solution at every accepted step: the control keeps
/// the local error of the order-3 solution near the tolerance, the run goes on with the
/// order-4 one (smaller by a factor O(h)), and both modes decay, so the errors
/// committed are damped rather than summed up.
#[test]
fn stiff_system_adaptive_meets_tolerance() {
    let (a, v, _) = stiff();
    let c0 = [1.0, 1.0];
    let y0 = (&v * nalgebra::DVector::from_row_slice(&c0)).as_slice().to_vec();
    for (rtol, atol) in [(1e-4, 1e-7), (1e-6, 1e-9), (1e-8, 1e-11)] {
        let mut p = Dense::linear(a.clone());
        let mut r = Rodas4::new(&p, Rodas4Options::from(Tolerances { rtol, atol, max_step: 10.0 }));
        let mut x = y0.clone();
        let mut t = 0.0;
        let mut worst = 0.0f64;
        r.run(
            &mut p,
            &mut t,
            10.0,
            &mut x,
            |_, _, _, t1, x1, _| {
                let ex = stiff_exact(&v, &c0, t1);
                for (xi, ei) in x1.iter().zip(&ex) {
                    worst = worst.max((xi - ei).abs() / (atol + rtol * ei.abs()));
                }
            },
            None,
        )
        .unwrap();
        eprintln!(
            "rtol {rtol:e}: {} steps, {} rejected, largest error / tolerance {worst:.3}",
            r.stats.steps, r.stats.rejected
        );
        assert!(worst <= 1.0, "rtol {rtol:e}: error {worst} × the tolerance");
        assert_eq!(p.rhs_calls, r.stats.rhs_evals);
    }
}

/// The limits, as [`Rodas4Options::from`] a [`Tolerances`] sets them.
#[test]
fn options_from_tolerances() {
    let o = Rodas4Options::from(Tolerances { rtol: 1e-6, atol: 1e-7, max_step: 0.01 });
    assert_eq!((o.rtol, o.atol, o.initial_step, o.max_step), (1e-6, 1e-7, 1e-3, 0.01));
    assert_eq!((o.grow_max, o.shrink_min, o.shrink_max, o.safety, o.singular_shrink), (5.0, 0.1, 0.5, 0.9, 0.25));
    assert_eq!((o.land, o.cancel_every, o.max_steps, o.min_step), (1e-12, 64, 20_000_000, 1e-12));
    assert_eq!(Rodas4Options::from(Tolerances { rtol: 1e-6, atol: 1e-7, max_step: 1e-4 }).initial_step, 1e-4);
}

/// Runs the one-dimensional `p` from x(0) = `x0` to `t_end` with `opts`: the stepper after
/// the run (its counters and next step) and the outcome of the run.
fn run_1d(
    mut p: impl OdeProblem,
    opts: Rodas4Options,
    x0: f64,
    t_end: f64,
    cancel: Option<&dyn Fn() -> bool>,
) -> (Rodas4, pfclab::Result<Option<Divergence>>) {
    let mut r = Rodas4::new(&p, opts);
    let (mut x, mut t) = (vec![x0], 0.0);
    let out = r.run(&mut p, &mut t, t_end, &mut x, |_, _, _, _, _, _| {}, cancel);
    (r, out)
}

/// The cancel request is asked every `cancel_every` accepted steps, and stops the run.
#[test]
fn cancel_interval_and_step_cap() {
    let decay = || Dense::linear(DMatrix::from_element(1, 1, -1.0));
    let asked = std::cell::Cell::new(0usize);
    let cancel = || {
        asked.set(asked.get() + 1);
        asked.get() == 3
    };
    let (r, out) = run_1d(decay(), Rodas4Options { cancel_every: 10, ..fixed(1e-3) }, 1.0, 1.0, Some(&cancel));
    assert!(matches!(out, Err(Error::Cancelled)), "{out:?}");
    assert_eq!((asked.get(), r.stats.steps), (3, 30));
    // the step cap
    let (r, out) = run_1d(decay(), Rodas4Options { max_steps: 100, ..fixed(1e-3) }, 1.0, 1.0, None);
    assert!(
        matches!(&out, Err(Error::Simulation { reason, .. }) if reason.starts_with("more than 1e2 steps")),
        "{out:?}"
    );
    assert_eq!(r.stats.steps, 101);
}

/// A singular iteration matrix shrinks the step by `singular_shrink` until it underflows.
#[test]
fn singular_matrix_underflows() {
    struct Singular;
    impl OdeProblem for Singular {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _: &[f64], f: &mut [f64]) {
            f[0] = 1.0;
        }
        fn prepare(&mut self, _: &[f64], _: f64) -> bool {
            false
        }
        fn solve(&mut self, _: &mut [f64]) {}
    }
    let opts = Rodas4Options {
        initial_step: 1.0,
        ..Rodas4Options::from(Tolerances { rtol: 1e-6, atol: 1e-6, max_step: 1.0 })
    };
    let (r, out) = run_1d(Singular, opts, 0.0, 10.0, None);
    assert!(
        matches!(&out, Err(Error::Simulation { reason, .. }) if reason.ends_with("the iteration matrix is singular")),
        "{out:?}"
    );
    // 1 · 0.25^j < 1e-12 first at j = 20
    assert_eq!(r.stats.rejected, 20);
    assert_eq!(r.h, 0.25f64.powi(20));
}
