//! `pfclab bench`: the measurements (wall time, median of repetitions; one thread), and the
//! whole suite as a report ([`report`]).

use super::common::{Antialias, Overrides};
use pfclab::analysis;
use pfclab::error::{Error, Result};
use pfclab::scenario::Scenario;
use std::fmt::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// The arguments of `pfclab bench`.
#[derive(clap::Args)]
#[command(mut_arg("serve", |a| a.help(
    "With --gui: the app streams its session (every recompute) to web browsers while it is timed, as \
     `pfclab gui --serve` does (bench/serve-load.sh adds the browsers)"
)))]
pub struct Args {
    /// Grid sizes.
    #[arg(long, value_delimiter = ',', default_value = "50,100,200,400")]
    n: Vec<usize>,
    /// Repetitions per size (the median is reported).
    #[arg(long, default_value_t = 15)]
    reps: usize,
    /// Time this scenario's simulation instead of the analysis.
    #[arg(long)]
    sim: Option<PathBuf>,
    /// Relative tolerance of the simulation (default: the scenario's).
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance of the simulation [rad/s] (default: the scenario's).
    #[arg(long)]
    atol: Option<f64>,
    /// Time the app instead: k_fr slider change → updated plots (headless, live tolerances,
    /// which --rtol/--atol set), on this scenario (name or file; default scenario1-tracking);
    /// --reps = slider moves.
    #[arg(long, num_args = 0..=1, default_missing_value = "scenario1-tracking")]
    gui: Option<PathBuf>,
    /// With --gui: anti-aliased lines and shapes on (as on a GPU, the default; auto is on
    /// too, as there is no window) or off (as `pfclab gui` draws on a software OpenGL);
    /// the tris column counts what that gives.
    #[arg(long, value_enum, default_value_t = Antialias::On)]
    antialias: Antialias,
    /// Compare the integration methods (modal, rodas4) on this scenario against a tight
    /// Rodas4 reference: steps, evaluations, wall time and the largest error of φ̇₀, φ̇_L.
    #[arg(long, num_args = 0..=1, default_missing_value = "scenario1-tracking")]
    methods: Option<PathBuf>,
    /// Simulated time for --methods and --export [s] (default: the scenario's).
    #[arg(long)]
    t_end: Option<f64>,
    /// Print this scenario's closed loop (at the first --n) as JSON for an outside solver
    /// (bench/scipy/reference.py).
    #[arg(long)]
    export: Option<PathBuf>,
    /// Run the benchmark suite (analysis, simulation, methods, app, atlas pilot and 41 × 41
    /// atlas) and write it as Markdown with the date, commit, machine and each row's
    /// command (default bench/REPORT.md; run from the repository root).
    #[arg(long, value_name = "FILE.md", num_args = 0..=1, default_missing_value = "bench/REPORT.md")]
    report: Option<PathBuf>,
    /// With --report: only the rows whose title contains this text.
    #[arg(long, requires = "report")]
    only: Option<String>,
    #[command(flatten)]
    serve: super::common::ServeArgs,
}

/// Runs the benchmark asked for and prints it (or writes the report).
pub fn run(a: Args) -> Result<()> {
    let reps = a.reps.max(1);
    if a.serve.serve && a.gui.is_none() {
        return Err(Error::Usage("bench --serve: give --gui (the app streams its session while it is timed)".into()));
    }
    a.serve.check()?;
    if let Some(p) = a.report {
        let exe = std::env::current_exe().map_err(|e| Error::Process {
            what: "bench --report: cannot find this binary".into(),
            source: Arc::new(e),
        })?;
        report::write_report(&exe, &p, a.only.as_deref())?;
        println!("wrote {}", p.display());
    } else if let Some(p) = a.export {
        println!("{}", export_model(&p, a.n.first().copied().unwrap_or(100), a.t_end)?);
    } else if let Some(p) = a.methods {
        print!("{}", methods_bench(&p, &a.n, reps, a.t_end)?);
    } else if let Some(p) = a.gui {
        let served = super::serve::Served::start(&a.serve)?;
        print!("{}", gui_bench(&p, &a.n, reps, a.rtol, a.atol, a.antialias, &served)?);
    } else if let Some(p) = a.sim {
        print!("{}", sim_bench(&p, &a.n, reps, &Overrides::tolerances(a.rtol, a.atol))?);
    } else {
        print!("{}", analysis_bench(&a.n, reps)?);
    }
    Ok(())
}

/// The app's latency benchmark ([`pfclab::app::bench::gui_latency`]).
#[cfg(feature = "gui")]
fn gui_bench(
    path: &std::path::Path,
    n: &[usize],
    reps: usize,
    rtol: Option<f64>,
    atol: Option<f64>,
    antialias: Antialias,
    served: &super::serve::Served,
) -> Result<String> {
    let aa = antialias.forced().unwrap_or(true);
    #[cfg(feature = "web")]
    if let Some(server) = served.server() {
        let stream = |app: &mut pfclab::app::App| {
            app.serving.adopt(server.clone());
            let target = pfclab::app::session::Target::Serve(server.clone());
            app.session.start(&target)?;
            app.rerun_target = target;
            Ok(())
        };
        let table = pfclab::app::bench::gui_latency_with(path, n, reps, rtol, atol, aa, &stream)?;
        return Ok(format!("{table}(each recompute streamed to web browsers: --serve)\n"));
    }
    let _ = served;
    pfclab::app::bench::gui_latency(path, n, reps, rtol, atol, aa)
}

/// A build without the app cannot time it.
#[cfg(not(feature = "gui"))]
fn gui_bench(
    _: &std::path::Path,
    _: &[usize],
    _: usize,
    _: Option<f64>,
    _: Option<f64>,
    _: Antialias,
    _: &super::serve::Served,
) -> Result<String> {
    Err(Error::Unavailable("bench --gui needs the `gui` feature".into()))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times the whole analysis of `pfclab analyze` (`analyze`) and its stages on the paper's
/// design for each n: the per-change core (linearize, poles, zeros, reduction, PFC, reduced
/// ASPR), the full-order ASPR check, the k_fr sweep, the root loci with their thresholds
/// together (`loci+thr`: the PI locus and k_P intervals, the reduced and the full-order P̃ loci,
/// k*_red and k*_full) and each of the three (`PI`, `red`, `full`), the frequency-response
/// margins the runs' verdicts use (`nyq_PI`, `nyq_full`: [`analysis::pi_margins`],
/// [`analysis::pfc_margins`]), and how many spectra fell back to a dense eigenvalue problem.
pub fn analysis_bench(ns: &[usize], reps: usize) -> Result<String> {
    let mut s = String::new();
    let _ = writeln!(s, "analysis time per n (median of {reps} runs, ms, one thread; dense = stages that fell back to dense eigenvalue problems)");
    let _ = writeln!(
        s,
        "{:>6} {:>9} {:>8} {:>9} {:>8} {:>9} {:>8} {:>7} {:>8} {:>8} {:>9} {:>6}",
        "n", "analyze", "core", "aspr_full", "sweep", "loci+thr", "PI", "red", "full", "nyq_PI", "nyq_full", "dense"
    );
    for &n in ns {
        let mut sc = Scenario::paper();
        sc.plant.n = n;
        sc.validate()?;
        let mut t_ = [(); 10].map(|_| Vec::with_capacity(reps));
        let mut dense = 0;
        for _ in 0..reps {
            let t = Instant::now();
            let a = analysis::analyze(&sc)?;
            t_[0].push(t.elapsed().as_secs_f64() * 1e3);
            dense = a.dense_fallbacks().len();
            let t = Instant::now();
            let c = analysis::core(&sc)?;
            t_[1].push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            if let Ok(d) = &c.design {
                let _ = analysis::aspr_full(&c, &d.pfc)?;
            }
            t_[2].push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let _ = analysis::sweep(&sc)?;
            t_[3].push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let (_, th) = analysis::loci_and_thresholds(&sc, &c)?;
            t_[4].push(t.elapsed().as_secs_f64() * 1e3);
            t_[5].push(th.wall_ms_pi);
            t_[6].push(th.wall_ms_reduced);
            t_[7].push(th.wall_ms_full);
            let t = Instant::now();
            let _ = analysis::pi_margins(&c.plant, &c.poles, &c.zeros, sc.controller.ti)?;
            t_[8].push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            if let Ok(d) = &c.design {
                let _ = analysis::pfc_margins(&c.plant, &c.poles, &c.zeros, &d.pfc, d.aspr_reduced.feedback_sign())?;
            }
            t_[9].push(t.elapsed().as_secs_f64() * 1e3);
        }
        let [an, core, full, sw, lt, pi, red, fu, npi, nfu] = t_.map(median);
        let _ = writeln!(
            s,
            "{n:>6} {an:>9.1} {core:>8.2} {full:>9.2} {sw:>8.1} {lt:>9.1} {pi:>8.1} {red:>7.1} {fu:>8.1} {npi:>8.2} {nfu:>9.2} {dense:>6}"
        );
    }
    Ok(s)
}

/// Times scenario 1 (60 s simulated) for each n: wall time, steps, rhs evaluations.
pub fn sim_bench(
    scenario: &std::path::Path,
    ns: &[usize],
    reps: usize,
    ov: &super::common::Overrides,
) -> Result<String> {
    let mut s = String::new();
    let mut base = pfclab::scenario::bundled::resolve(scenario)?.0;
    ov.apply(&mut base);
    let _ = writeln!(
        s,
        "simulation of '{}' ({} s simulated, rtol {:e}, atol {:e}), median of {reps} runs",
        base.name, base.sim.t_end, base.sim.rtol, base.sim.atol
    );
    let _ = writeln!(
        s,
        "(design = linearization, modal reduction, PFC design and ASPR check; sim = integration and output sampling)"
    );
    let _ = writeln!(
        s,
        "{:>6} {:>10} {:>10} {:>10} {:>8} {:>10} {:>10}",
        "n", "total_ms", "design_ms", "sim_ms", "steps", "rhs_evals", "us/step"
    );
    for &n in ns {
        let mut sc = base.clone();
        sc.plant.n = n;
        sc.validate()?;
        let (mut walls, mut sims) = (Vec::new(), Vec::new());
        let mut last = None;
        for _ in 0..reps {
            let t = Instant::now();
            let r = pfclab::sim::run_scenario(&sc)?;
            walls.push(t.elapsed().as_secs_f64() * 1e3);
            sims.push(r.iter().map(|c| c.wall_ms).sum::<f64>());
            last = Some(r);
        }
        let r = last.unwrap_or_default();
        let steps: usize = r.iter().map(|c| c.stats.steps).sum();
        let evals: usize = r.iter().map(|c| c.stats.rhs_evals).sum();
        let (w, sm) = (median(walls), median(sims));
        let _ = writeln!(
            s,
            "{:>6} {:>10.1} {:>10.1} {:>10.1} {:>8} {:>10} {:>10.2}",
            n,
            w,
            w - sm,
            sm,
            steps,
            evals,
            sm * 1e3 / steps.max(1) as f64
        );
    }
    Ok(s)
}

/// One run's accuracy against a reference run on the same output grid.
fn max_errors(r: &pfclab::sim::CaseResult, reference: &pfclab::sim::CaseResult) -> (f64, f64) {
    let m = r.trace.t.len().min(reference.trace.t.len());
    let e = |a: &[f64], b: &[f64]| a[..m].iter().zip(&b[..m]).fold(0.0f64, |acc, (x, y)| acc.max((x - y).abs()));
    (e(&r.trace.omega0, &reference.trace.omega0), e(&r.trace.omega_l, &reference.trace.omega_l))
}

/// The integration methods side by side on one scenario for each n: steps, rhs evaluations,
/// modal steps and decompositions, wall time (median of `reps`) and the largest error of φ̇₀
/// and φ̇_L over the whole run against a tight Rodas4 reference (rtol 1e-10, atol 1e-11).
pub fn methods_bench(scenario: &std::path::Path, ns: &[usize], reps: usize, t_end: Option<f64>) -> Result<String> {
    use pfclab::scenario::Method;
    let mut s = String::new();
    let mut base = pfclab::scenario::bundled::resolve(scenario)?.0;
    if let Some(t) = t_end {
        base.sim.t_end = t;
    }
    let _ = writeln!(
        s,
        "integration methods on '{}' ({} s simulated); error = max over the {} s output grid of |φ̇ − φ̇_ref|,\nreference: rodas4 at rtol 1e-10, atol 1e-11; wall: median of {reps} runs (integration and sampling only)",
        base.name, base.sim.t_end, base.sim.output_dt
    );
    let _ = writeln!(
        s,
        "{:>5} {:>7} {:>7} {:>9} {:>8} {:>9} {:>8} {:>7} {:>10} {:>10} {:>10}",
        "n", "method", "rtol", "steps", "rejected", "rhs_evals", "modal", "decomp", "wall_ms", "err_w0", "err_wL"
    );
    for &n in ns {
        let mut sc = base.clone();
        sc.plant.n = n;
        sc.validate()?;
        let ctrl = pfclab::sim::controller_for(&sc)?;
        let mut rsc = sc.clone();
        rsc.sim.method = Method::Rodas4;
        rsc.sim.rtol = 1e-10;
        rsc.sim.atol = 1e-11;
        let reference = pfclab::sim::simulate(&rsc, ctrl.clone(), "reference")?;
        let _ = writeln!(
            s,
            "{:>5} {:>7} {:>7.0e} {:>9} {:>8} {:>9} {:>8} {:>7} {:>10.1} {:>10} {:>10}",
            n,
            "rodas4",
            1e-10,
            reference.stats.steps,
            reference.stats.rejected,
            reference.stats.rhs_evals,
            0,
            0,
            reference.wall_ms,
            "ref",
            "ref"
        );
        for method in [Method::Rodas4, Method::Modal] {
            for rtol in [1e-3, 1e-4, 1e-6, 1e-8] {
                let mut c = sc.clone();
                c.sim.method = method;
                c.sim.rtol = rtol;
                c.sim.atol = rtol * 0.1;
                let mut walls = Vec::new();
                let mut last = None;
                for _ in 0..reps {
                    let r = pfclab::sim::simulate(&c, ctrl.clone(), "bench")?;
                    walls.push(r.wall_ms);
                    last = Some(r);
                }
                let Some(r) = last else { continue };
                let (e0, el) = max_errors(&r, &reference);
                let _ = writeln!(
                    s,
                    "{:>5} {:>7} {:>7.0e} {:>9} {:>8} {:>9} {:>8} {:>7} {:>10.1} {:>10.1e} {:>10.1e}",
                    n,
                    method.name(),
                    rtol,
                    r.stats.steps,
                    r.stats.rejected,
                    r.stats.rhs_evals,
                    r.stats.modal_steps,
                    r.stats.decompositions,
                    median(walls),
                    e0,
                    el
                );
            }
        }
    }
    Ok(s)
}

/// Writes the closed loop of a scenario (at n) as JSON for an outside solver
/// (`bench/scipy/reference.py`): the plant's tridiagonal matrix (friction excluded), b₀, b_L,
/// the friction (4), the controller (F in its state space, sign, λ, ξ, k0; or PI), the
/// initial state and the reference. Only scenarios without noise and disturbances.
pub fn export_model(scenario: &std::path::Path, n: usize, t_end: Option<f64>) -> Result<String> {
    use pfclab::sim::closed_loop::{ClosedLoop, Controller};
    let mut sc = pfclab::scenario::bundled::resolve(scenario)?.0;
    sc.plant.n = n;
    if let Some(t) = t_end {
        sc.sim.t_end = t;
    }
    sc.validate()?;
    if sc.noise.variance > 0.0 || !sc.disturbances.is_empty() || !sc.cases.is_empty() {
        return Err(pfclab::Error::Usage(
            "bench --export: only scenarios without noise, disturbances and cases".into(),
        ));
    }
    let ctrl = pfclab::sim::controller_for(&sc)?;
    let cl = ClosedLoop::new(
        pfclab::model::shaft::Shaft::new(&sc.plant),
        pfclab::model::friction::Friction::from(&sc.friction),
        ctrl,
    );
    let x0 = cl.initial_state(sc.sim.initial_speed);
    let f = &cl.friction;
    let controller = match &cl.controller {
        Controller::Pfc { f: fs, sign, lambda, xi, k0, .. } => serde_json::json!({
            "kind": "pfc",
            "a": (0..fs.order()).map(|i| (0..fs.order()).map(|j| fs.a[(i, j)]).collect::<Vec<f64>>()).collect::<Vec<_>>(),
            "b": fs.b.iter().copied().collect::<Vec<f64>>(),
            "c": fs.c.iter().copied().collect::<Vec<f64>>(),
            "d": fs.d, "sign": sign, "lambda": lambda, "xi": xi, "k0": k0,
        }),
        Controller::Pi { kp, ti } => serde_json::json!({"kind": "pi", "kp": kp, "ti": ti}),
        Controller::None => serde_json::json!({"kind": "none"}),
    };
    let v = serde_json::json!({
        "scenario": sc.name,
        "n": n,
        "plant": {"lower": cl.plant.lower, "diag": cl.plant.diag, "upper": cl.plant.upper},
        "bu0": cl.shaft.bu0,
        "bl": cl.shaft.bl,
        "idx_load": cl.idx_load(),
        "friction": {"tau_co": f.tau_co, "tau_vi": f.tau_vi, "tau_st": f.tau_st, "b_sb": f.b_sb, "steepness": f.steepness},
        "controller": controller,
        "x0": x0,
        "t_end": sc.sim.t_end,
        "output_dt": sc.sim.output_dt,
        "steps": sc.reference.steps,
        "tp": sc.reference.tp,
    });
    Ok(serde_json::to_string(&v).unwrap_or_default())
}

pub mod report;
