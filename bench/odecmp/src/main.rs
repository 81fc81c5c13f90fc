//! Harness: pfclab's Rodas4 vs ode_solvers (Dopri5, Dop853) vs diffsol (BDF, TR-BDF2,
//! ESDIRK34; nalgebra dense matrices + LU) on scenario 1 (PFC + lambda-tracking, n = 100,
//! 208 states, 60 s). Every solver is restarted at every breakpoint of the signals, with the
//! inputs of that segment held constant, exactly as pfclab's own integrator does.
//!
//! Usage: odecmp [--reps N] [--cap SECONDS] [--rtol R]... SOLVER...
//!   SOLVER: rodas4 | dopri5 | dop853 | bdf | tr_bdf2 | esdirk34 | all
//!   atol = rtol / 10 for every run. One TSV line per (solver, rtol) on stdout.

use std::cell::Cell;
use std::path::Path;
use std::time::Instant;

use diffsol::{FaerSparseLU, FaerSparseMat, NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason};
use ode_solvers::{DVector, Dop853, Dopri5, OutputType, System};
use pfclab::model::friction::Friction;
use pfclab::model::shaft::Shaft;
use pfclab::scenario::Scenario;
use pfclab::sim::closed_loop::{ClosedLoop, JacParts};
use pfclab::sim::integrate::{integrate, Tolerances};
use pfclab::sim::signals::{Inputs, Signals};

const SCENARIO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/scenario1-tracking.toml");
const MAX_STEP: f64 = 0.05;

#[derive(Debug, Clone, Default)]
struct Run {
    steps: u64,
    rejected: u64,
    rhs: u64,
    jac: Option<u64>,
    jvp: Option<u64>,
    /// LU factorizations (linear solver setups).
    lu: Option<u64>,
    wall_ms: f64,
    /// Simulated time reached (60 unless capped or failed).
    t_reached: f64,
    x_end: Option<(f64, f64)>,
    /// Adaptive gain k at t_end.
    k_end: f64,
    note: String,
}

fn setup() -> (Scenario, ClosedLoop, Signals, Vec<f64>) {
    let mut sc = Scenario::from_file(Path::new(SCENARIO)).expect("scenario");
    // optional: another grid (the controller is then designed on that grid too)
    if let Ok(n) = std::env::var("ODECMP_N") {
        sc.plant.n = n.parse().expect("ODECMP_N");
    }
    let ctrl = pfclab::sim::controller_for(&sc).expect("controller");
    let cl = ClosedLoop::new(Shaft::new(&sc.plant), Friction::from(&sc.friction), ctrl);
    let sig = Signals::new(&sc, sc.sim.t_end);
    let x0 = cl.initial_state(sc.sim.initial_speed);
    (sc, cl, sig, x0)
}

// ---------------------------------------------------------------- pfclab Rodas4
fn run_rodas4(cl: &ClosedLoop, sig: &Signals, x0: &[f64], rtol: f64, atol: f64) -> Run {
    let mut x = x0.to_vec();
    let t0 = Instant::now();
    let (st, div) = integrate(cl, sig, &mut x, &Tolerances { rtol, atol, max_step: MAX_STEP }.into(), 1e3, &mut |_, _, _, t1, x1, _, _| {
        if debug() >= 1 && sig.breakpoints().iter().any(|b| (b - t1).abs() < 1e-12) {
            eprintln!("rodas4 seg end {t1}: w0 {} wL {} k {}", x1[0], x1[cl.idx_load()], x1[cl.gain_index().unwrap()]);
        }
    }, None)
        .expect("pfclab integrate");
    let wall_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t_end = *sig.breakpoints().last().unwrap();
    Run {
        steps: st.steps as u64,
        rejected: st.rejected as u64,
        rhs: st.rhs_evals as u64,
        jac: Some(st.jacobians as u64),
        jvp: None,
        lu: Some(st.jacobians as u64), // one W = I - gamma h J factorization per attempted step
        wall_ms,
        t_reached: div.as_ref().map_or(t_end, |d| d.t),
        x_end: Some((x[0], x[cl.idx_load()])),
        k_end: x[cl.gain_index().unwrap()],
        note: div.map_or(String::new(), |d| format!("diverged: {} at t={}", d.signal, d.t)),
    }
}

// ---------------------------------------------------------------- ode_solvers
struct Sys<'a> {
    cl: &'a ClosedLoop,
    inp: Inputs,
    evals: &'a Cell<u64>,
    start: Instant,
    cap: f64,
    capped: &'a Cell<bool>,
    t_last: &'a Cell<f64>,
    accepted: &'a Cell<u64>,
}

impl System<f64, DVector<f64>> for Sys<'_> {
    fn system(&self, _t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        self.evals.set(self.evals.get() + 1);
        self.cl.rhs(&self.inp, y.as_slice(), dy.as_mut_slice());
    }
    fn solout(&mut self, t: f64, _y: &DVector<f64>, _dy: &DVector<f64>) -> bool {
        self.t_last.set(t);
        self.accepted.set(self.accepted.get() + 1);
        if debug() >= 2 && self.evals.get() < 3000 {
            let y = _y;
            eprintln!("t {t:.6e} w0 {} wL {} k {} evals {}", y[0], y[self.cl.idx_load()], y[self.cl.gain_index().unwrap()], self.evals.get());
        }
        if self.start.elapsed().as_secs_f64() > self.cap {
            self.capped.set(true);
            return true;
        }
        false
    }
}

/// Steps per solver object: ode_solvers keeps every accepted state in memory (Sparse output),
/// so a long segment is integrated in chunks of this many attempted steps; the next chunk
/// starts from the last accepted state with the last accepted step size (1 extra f per chunk).
/// Dense output cannot be used to get the end state: with dx = segment length the crate's
/// "ensure the last point" branch pushes an extrapolated value at x_end after the first step.
const CHUNK: u32 = 20_000;

fn run_ode_solvers(cl: &ClosedLoop, sig: &Signals, x0: &[f64], rtol: f64, atol: f64, dop853: bool, cap: f64) -> Run {
    let evals = Cell::new(0u64);
    let capped = Cell::new(false);
    let t_last = Cell::new(0.0);
    let accepted = Cell::new(0u64);
    let mut crate_stats = (0u64, 0u64); // accepted, rejected as returned by the crate (complete chunks only)
    let mut segments = 0u64;
    let mut run = Run::default();
    let mut x = DVector::from_column_slice(x0);
    let mut t = 0.0;
    let start = Instant::now();
    let mut chunks = 0u64;
    'segments: for &te in sig.breakpoints() {
        let inp = sig.at(t);
        let mut h = 0.0; // automatic initial step at each segment start
        segments += 1;
        while t < te {
            let sys = Sys { cl, inp, evals: &evals, start, cap, capped: &capped, t_last: &t_last, accepted: &accepted };
            // Crate defaults (safety 0.9, beta 0.04 / 0.0, fac_min 0.2 / 0.333, fac_max 10 / 6),
            // h_max = 0.05 like pfclab, stiffness test off (n_stiff = u32::MAX: with the default
            // 1000, Dop853 aborts with StiffnessDetected at t = 28..44 s; Dopri5 passes), Sparse
            // output (see CHUNK).
            macro_rules! go {
                ($s:expr) => {{
                    let mut s = $s;
                    let r = s.integrate();
                    let xs = s.x_out();
                    let hl = if xs.len() >= 2 { xs[xs.len() - 1] - xs[xs.len() - 2] } else { 0.0 };
                    (r, *xs.last().unwrap(), s.y_out().last().unwrap().clone(), hl)
                }};
            }
            let (res, tx, y, hl) = if dop853 {
                go!(Dop853::from_param(sys, t, te, te - t, x.clone(), rtol, atol, 0.9, 0.0, 0.333, 6.0, MAX_STEP, h, CHUNK, n_stiff(), OutputType::Sparse))
            } else {
                go!(Dopri5::from_param(sys, t, te, te - t, x.clone(), rtol, atol, 0.9, 0.04, 0.2, 10.0, MAX_STEP, h, CHUNK, n_stiff(), OutputType::Sparse))
            };
            chunks += 1;
            let more = match res {
                Ok(st) => {
                    if debug() >= 1 { eprintln!("chunk to {te}: crate {st:?}; own evals {} accepted {}", evals.get(), accepted.get()); }
                    crate_stats.0 += st.accepted_steps as u64;
                    crate_stats.1 += st.rejected_steps as u64;
                    false
                }
                Err(ode_solvers::dop_shared::IntegrationError::MaxNumStepReached { .. }) => {
                    // stats of the chunk are not returned with the error: count the stored states
                    true
                }
                Err(e) => {
                    run.note = format!("error: {e}");
                    run.t_reached = t_last.get();
                    break 'segments;
                }
            };
            x = y;
            t = tx;
            run.t_reached = t;
            if hl > 0.0 {
                h = hl;
            }
            if capped.get() {
                run.note = format!("capped at {cap} s wall, reached t = {:.3} s", t);
                break 'segments;
            }
            if !more {
                assert!((tx - te).abs() < 1e-9, "ended at {tx}, not {te}");
                t = te;
            }
        }
    }
    run.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    run.rhs = evals.get();
    run.steps = accepted.get();
    // f evaluations: 2 per segment (initial step guess), 1 per chunk (first stage),
    // Dopri5 6 per attempted step (FSAL), Dop853 11 per attempted step + 1 per accepted one
    let body = run.rhs - 2 * segments - chunks;
    let attempts = if dop853 { (body - run.steps) / 11 } else { body / 6 };
    run.rejected = attempts - run.steps;
    if chunks == segments && run.note.is_empty() {
        // the crate does not count rejections before the first accepted step of a run
        assert!(crate_stats.0 == run.steps && crate_stats.1 <= run.rejected, "own counters disagree with the crate's: {crate_stats:?}");
    }
    if debug() >= 1 {
        eprintln!("ode_solvers chunks: {chunks}, segments {segments}, crate stats (complete chunks) {crate_stats:?}");
    }
    if run.note.is_empty() {
        run.x_end = Some((x[0], x[cl.idx_load()]));
        run.k_end = x[cl.gain_index().unwrap()];
    }
    run
}

// ---------------------------------------------------------------- diffsol
/// y = J v from the structured Jacobian (same entries as `ClosedLoop::jacobian_dense`).
fn jac_mul(cl: &ClosedLoop, jp: &JacParts, v: &[f64], y: &mut [f64]) {
    let np = cl.np();
    let m = cl.controller.dim();
    jp.tri.matvec(&v[..np], &mut y[..np]);
    let b0 = cl.shaft.bu0;
    for c in 0..m {
        y[0] += b0 * jp.u_c[c] * v[np + c];
        let mut s = jp.g_w0[c] * v[0];
        for d in 0..m {
            s += jp.g_c[(c, d)] * v[np + d];
        }
        y[np + c] = s;
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum DsMethod {
    Bdf,
    TrBdf2,
    Esdirk34,
}

macro_rules! diffsol_runner {
    ($name:ident, $M:ty, $LS:ty) => {
fn $name(cl: &ClosedLoop, sig: &Signals, x0: &[f64], rtol: f64, atol: f64, method: DsMethod, coloring: bool, cap: f64) -> Run {
    let n = x0.len();
    let nrhs = Cell::new(0u64);
    let njvp = Cell::new(0u64);
    let mut run = Run { jac: Some(0), lu: Some(0), ..Default::default() };
    let mut x = x0.to_vec();
    let mut t = 0.0;
    let start = Instant::now();
    'segments: for &te in sig.breakpoints() {
        let inp = sig.at(t);
        let xs = x.clone();
        let mut problem = OdeBuilder::<$M>::new()
            .t0(t)
            .rtol(rtol)
            .atol([atol])
            .use_coloring(coloring)
            .rhs_implicit(
                |x: &[f64], _p: &[f64], _t: f64, y: &mut [f64]| {
                    nrhs.set(nrhs.get() + 1);
                    cl.rhs(&inp, x, y);
                },
                |x: &[f64], _p: &[f64], _t: f64, v: &[f64], y: &mut [f64]| {
                    njvp.set(njvp.get() + 1);
                    let jp = cl.jacobian(&inp, x);
                    jac_mul(cl, &jp, v, y);
                },
            )
            .init(move |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&xs), n)
            .build()
            .expect("diffsol build");
        // default 5000 completed steps per solver; everything else stays at the crate's defaults
        // (diffsol has no maximum step size option)
        problem.ode_options.max_number_timesteps = usize::MAX;
        macro_rules! drive {
            ($solver:expr) => {{
                let mut s = match $solver {
                    Ok(s) => s,
                    Err(e) => {
                        run.note = format!("solver setup error at t={t}: {e}");
                        break 'segments;
                    }
                };
                s.set_stop_time(te).expect("set_stop_time");
                let mut fail = None;
                loop {
                    match s.step() {
                        Ok(OdeSolverStopReason::TstopReached) => break,
                        Ok(_) => {}
                        Err(e) => {
                            fail = Some(format!("error at t={:.4}: {e}", s.state().t));
                            break;
                        }
                    }
                    if start.elapsed().as_secs_f64() > cap {
                        fail = Some(format!("capped at {cap} s wall, reached t = {:.3} s", s.state().t));
                        break;
                    }
                }
                let stats = s.get_statistics().clone();
                if debug() >= 1 {
                    eprintln!("segment to {te}: order {} h {:.3e} {stats:?}", s.order(), s.state().h);
                }
                run.steps += stats.number_of_steps as u64;
                *run.lu.as_mut().unwrap() += stats.number_of_linear_solver_setups as u64;
                run.rejected += stats.number_of_error_test_failures as u64 + stats.number_of_nonlinear_solver_fails as u64;
                let st = s.state();
                run.t_reached = st.t;
                if let Some(f) = fail {
                    run.note = f;
                    break 'segments;
                }
                assert!((st.t - te).abs() < 1e-9 * (1.0 + te), "stopped at {} not {te}", st.t);
                { use diffsol::Vector; x.copy_from_slice(&st.y.clone_as_vec()); }
                drop(s);
            }};
        }
        match method {
            DsMethod::Bdf => drive!(problem.bdf::<$LS>()),
            DsMethod::TrBdf2 => drive!(problem.tr_bdf2::<$LS>()),
            DsMethod::Esdirk34 => drive!(problem.esdirk34::<$LS>()),
        }
        use diffsol::{OdeEquations, Op};
        let os = problem.eqn().rhs().statistics();
        *run.jac.as_mut().unwrap() += os.number_of_matrix_evals as u64;
        t = te;
    }
    run.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    run.rhs = nrhs.get();
    run.jvp = Some(njvp.get());
    if run.note.is_empty() {
        run.x_end = Some((x[0], x[cl.idx_load()]));
        run.k_end = x[cl.gain_index().unwrap()];
    }
    run
}

    };
}

// dense nalgebra matrices + dense LU (the Jacobian columns from J v, with --coloring grouped)
diffsol_runner!(run_diffsol, NalgebraMat<f64>, NalgebraLU<f64>);
// sparse faer matrices + sparse LU (diffsol always colours a sparse Jacobian)
diffsol_runner!(run_diffsol_sparse, FaerSparseMat<f64>, FaerSparseLU<f64>);

// ---------------------------------------------------------------- driver
fn reference(cl: &ClosedLoop, sig: &Signals, x0: &[f64]) -> (f64, f64) {
    let path = format!("{}/reference-n{}.txt", env!("CARGO_MANIFEST_DIR"), cl.shaft.n);
    let path = path.as_str();
    if let Ok(s) = std::fs::read_to_string(path) {
        let v: Vec<f64> = s.split_whitespace().take(2).map(|w| w.parse().unwrap()).collect();
        return (v[0], v[1]);
    }
    let r = run_rodas4(cl, sig, x0, 1e-9, 1e-10);
    let (w0, wl) = r.x_end.unwrap();
    std::fs::write(path, format!("{w0:.17e} {wl:.17e} {:.17e}\n# omega_0 omega_L k at t = 60 from pfclab Rodas4 rtol 1e-9 atol 1e-10: steps {} rhs {} jac {} wall {:.0} ms\n", r.k_end, r.steps, r.rhs, r.jac.unwrap(), r.wall_ms)).unwrap();
    eprintln!("reference: steps {} rhs {} wall {:.0} ms", r.steps, r.rhs, r.wall_ms);
    (w0, wl)
}

fn main() {
    let mut reps = 3usize;
    let mut cap = 120.0;
    let mut rtols: Vec<f64> = vec![];
    let mut solvers: Vec<String> = vec![];
    let mut coloring = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--reps" => reps = args.next().unwrap().parse().unwrap(),
            "--cap" => cap = args.next().unwrap().parse().unwrap(),
            "--rtol" => rtols.push(args.next().unwrap().parse().unwrap()),
            "--coloring" => coloring = true,
            "all" => solvers.extend(["rodas4", "dopri5", "dop853", "bdf", "tr_bdf2", "esdirk34"].map(String::from)),
            s => solvers.push(s.to_string()),
        }
    }
    if rtols.is_empty() {
        rtols = vec![1e-3, 1e-4, 1e-6];
    }
    let (_sc, cl, sig, x0) = setup();
    eprintln!("states {}, breakpoints {:?}", x0.len(), sig.breakpoints());
    // the structured J v agrees with jacobian_dense
    {
        let inp = sig.at(0.0);
        let mut xt = x0.clone();
        for (i, v) in xt.iter_mut().enumerate() {
            *v += 0.01 * ((i as f64) * 0.37).sin();
        }
        let jd = cl.jacobian_dense(&inp, &xt);
        let v: Vec<f64> = (0..xt.len()).map(|i| ((i as f64) * 1.3).cos()).collect();
        let want = &jd * nalgebra::DVector::from_column_slice(&v);
        let mut got = vec![0.0; xt.len()];
        jac_mul(&cl, &cl.jacobian(&inp, &xt), &v, &mut got);
        let err = got.iter().zip(want.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let scale = want.iter().map(|a| a.abs()).fold(0.0, f64::max);
        assert!(err <= 1e-12 * scale, "J v mismatch {err} (scale {scale})");
    }
    if solvers.iter().any(|s| s == "eig") {
        // spectrum of the closed-loop Jacobian along the reference trajectory, at a few times
        let mut x = x0.clone();
        let marks = [4.99, 9.99, 29.99, 59.99];
        let mut seen = vec![false; marks.len()];
        let _ = integrate(&cl, &sig, &mut x, &Tolerances { rtol: 1e-8, atol: 1e-9, max_step: MAX_STEP }.into(), 1e3, &mut |_, _, _, t1, x1, _, inp| {
            for (i, &m) in marks.iter().enumerate() {
                if !seen[i] && t1 >= m {
                    seen[i] = true;
                    let ev = pfclab::linear::tridiag::dense_eigenvalues(&cl.jacobian_dense(inp, x1)).unwrap();
                    let most_neg = ev.iter().map(|l| l.re).fold(f64::INFINITY, f64::min);
                    let max_im = ev.iter().map(|l| l.im.abs()).fold(0.0, f64::max);
                    let max_abs = ev.iter().map(|l| l.norm()).fold(0.0, f64::max);
                    let max_re = ev.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
                    // the eigenvalue of largest modulus and the least damped oscillatory one
                    let big = ev.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap();
                    println!("t={t1:.3} k={:.1}: min Re = {most_neg:.4e}, max Re = {max_re:.3e}, max |Im| = {max_im:.4e}, max |lambda| = {max_abs:.4e} (lambda = {:.4e}{:+.4e}i)", x1[cl.gain_index().unwrap()], big.re, big.im);
                }
            }
        }, None);
        return;
    }
    let (r0, rl) = reference(&cl, &sig, &x0);
    eprintln!("reference omega_0 = {r0:.12}, omega_L = {rl:.12}");
    println!("solver\trtol\tatol\tsteps\trejected\trhs\tjac\tjvp\tlu\twall_ms_median\twall_ms_all\tt_reached\terr_w0\terr_wL\tk_end\tnote");
    for s in &solvers {
        for &rtol in &rtols {
            let atol = rtol / 10.0;
            let mut runs = vec![];
            for rep in 0..reps {
                let r = match s.as_str() {
                    "rodas4" => run_rodas4(&cl, &sig, &x0, rtol, atol),
                    "dopri5" => run_ode_solvers(&cl, &sig, &x0, rtol, atol, false, cap),
                    "dop853" => run_ode_solvers(&cl, &sig, &x0, rtol, atol, true, cap),
                    "bdf" => run_diffsol(&cl, &sig, &x0, rtol, atol, DsMethod::Bdf, coloring, cap),
                    "tr_bdf2" => run_diffsol(&cl, &sig, &x0, rtol, atol, DsMethod::TrBdf2, coloring, cap),
                    "esdirk34" => run_diffsol(&cl, &sig, &x0, rtol, atol, DsMethod::Esdirk34, coloring, cap),
                    "bdf_sparse" => run_diffsol_sparse(&cl, &sig, &x0, rtol, atol, DsMethod::Bdf, true, cap),
                    "tr_bdf2_sparse" => run_diffsol_sparse(&cl, &sig, &x0, rtol, atol, DsMethod::TrBdf2, true, cap),
                    "esdirk34_sparse" => run_diffsol_sparse(&cl, &sig, &x0, rtol, atol, DsMethod::Esdirk34, true, cap),
                    other => panic!("unknown solver {other}"),
                };
                eprintln!("  {s} rtol {rtol:e} rep {rep}: steps {} rhs {} wall {:.0} ms {}", r.steps, r.rhs, r.wall_ms, r.note);
                let stop = !r.note.is_empty();
                runs.push(r);
                if stop {
                    break; // a capped or failed run is not repeated
                }
            }
            let mut walls: Vec<f64> = runs.iter().map(|r| r.wall_ms).collect();
            walls.sort_by(f64::total_cmp);
            let med = walls[walls.len() / 2];
            let r = &runs[0];
            for o in &runs[1..] {
                assert_eq!((o.steps, o.rhs), (r.steps, r.rhs), "counts must be deterministic");
            }
            let (e0, el) = r.x_end.map_or((f64::NAN, f64::NAN), |(a, b)| ((a - r0).abs(), (b - rl).abs()));
            let name = if coloring && matches!(s.as_str(), "bdf" | "tr_bdf2" | "esdirk34") { format!("{s}+coloring") } else { s.clone() };
            println!(
                "{name}\t{rtol:e}\t{atol:e}\t{}\t{}\t{}\t{}\t{}\t{}\t{med:.0}\t{}\t{:.3}\t{e0:.3e}\t{el:.3e}\t{:.6}\t{}",
                r.steps,
                r.rejected,
                r.rhs,
                r.jac.map_or("-".into(), |j| j.to_string()),
                r.jvp.map_or("-".into(), |j| j.to_string()),
                r.lu.map_or("-".into(), |j| j.to_string()),
                walls.iter().map(|w| format!("{w:.0}")).collect::<Vec<_>>().join(","),
                r.t_reached,
                r.k_end,
                r.note
            );
        }
    }
}

/// Stiffness test interval of ode_solvers: off (u32::MAX) unless ODECMP_NSTIFF is set
/// (the crate's default is 1000).
fn n_stiff() -> u32 {
    std::env::var("ODECMP_NSTIFF").map_or(u32::MAX, |v| v.parse().expect("ODECMP_NSTIFF"))
}

/// ODECMP_DEBUG=1 prints per-segment diagnostics, =2 also per-step ones (read once).
fn debug() -> u8 {
    static D: std::sync::OnceLock<u8> = std::sync::OnceLock::new();
    *D.get_or_init(|| std::env::var("ODECMP_DEBUG").map_or(0, |v| v.parse().unwrap_or(1)))
}
