//! The `pfclab` command line.

use clap::{CommandFactory, Parser, Subcommand};
use pfclab::scenario::{bundled, Linearize};
use pfclab::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "pfclab",
    version,
    about = "Friction-induced instabilities in drive systems: shaft model, linear analysis, PFC design, λ-tracking simulation"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Linear analysis: poles, zeros, crossings, reduced model, PFC design, ASPR, root-locus thresholds.
    Analyze {
        /// Scenario: a bundled name (`pfclab scenarios`) or a TOML file; default: the
        /// built-in nominal design of the paper (the `paper` scenario).
        scenario: Option<PathBuf>,
        /// Override the linearization slope k_fr [N m s].
        #[arg(long, allow_hyphen_values = true, conflicts_with = "speed")]
        kfr: Option<f64>,
        /// Linearize at the slope of (4) at this load speed [rad/s] instead.
        #[arg(long)]
        speed: Option<f64>,
        /// Override the number of grid intervals n.
        #[arg(long)]
        n: Option<usize>,
        /// Print one JSON object instead of the report.
        #[arg(long)]
        json: bool,
        /// Leave the wall times out (JSON `timing_ms`, the `timing:` line), so that the same
        /// inputs give byte-identical output.
        #[arg(long)]
        no_timing: bool,
        #[command(flatten)]
        rec: SinkArgs,
    },
    /// Nonlinear closed-loop simulation of a scenario (all its cases), with the measures.
    Run {
        /// Scenarios: bundled names (`pfclab scenarios`) or TOML files.
        scenario: Vec<PathBuf>,
        /// Run every scenario (the bundled ones and the files of ./scenarios/) and print one
        /// summary table.
        #[arg(long)]
        all: bool,
        /// Print one JSON object per scenario.
        #[arg(long)]
        json: bool,
        /// Write the sampled signals to this CSV file.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Leave the wall times out (JSON `wall_ms`, the text's `integration:` line), so that
        /// the same inputs give byte-identical output.
        #[arg(long)]
        no_timing: bool,
        #[command(flatten)]
        ov: OverrideArgs,
        #[command(flatten)]
        rec: SinkArgs,
    },
    /// Write Rerun recordings (.rrd) of analysis and run, one file per scenario (the CI
    /// snapshot), or read recordings back and check them (--verify).
    Record {
        /// Scenarios: bundled names or TOML files (with --verify: .rrd files).
        files: Vec<PathBuf>,
        /// Record every scenario (the bundled ones and the files of ./scenarios/).
        #[arg(long)]
        all: bool,
        /// Output folder (created if missing).
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
        /// Read the given .rrd files back and check them instead of recording.
        #[arg(long)]
        verify: bool,
        /// Leave out the analysis (k_fr sweep, root loci, Bode): signals, field, pole-zero map, report.
        #[arg(long)]
        no_analysis: bool,
        #[command(flatten)]
        ov: OverrideArgs,
    },
    /// Benchmarks: the analysis at several n (default), a simulation (--sim), the
    /// integration methods (--methods), the app (--gui), or the whole suite as a report
    /// (--report).
    Bench {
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
    },
    /// Robustness atlas: linear verdicts and the nonlinear run over a grid of one to six
    /// plant or design parameters, or a sampled design of any number (`pfclab atlas merge`
    /// joins shards).
    Atlas(Box<AtlasCmd>),
    /// Mesh study: poles, zeros, crossings, F(s), k* and the scenario's measures for several n.
    Converge {
        /// Scenario: a bundled name or a TOML file; default: the built-in `paper` scenario.
        scenario: Option<PathBuf>,
        /// Grid sizes.
        #[arg(long, value_delimiter = ',', default_value = "25,50,100,200,400")]
        n: Vec<usize>,
        /// Relative tolerance of the simulations (default: the scenario's).
        #[arg(long)]
        rtol: Option<f64>,
        /// Absolute tolerance [rad/s] (default: the scenario's).
        #[arg(long)]
        atol: Option<f64>,
        /// Print one JSON object instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// The paper's figures (2, 4, 5, 6, 8, 9, 11–16) as SVG and PNG, with captions giving
    /// pfclab's and the paper's numbers (and DIR/figures.md listing them).
    Figures {
        /// Scenarios (bundled names or files): the analysis figures come from the first, the
        /// run figures from each; default: paper, pi-kp405, pi-kp2e5, scenario1-tracking,
        /// scenario1-disturbance, scenario2-noise, scenario3-robustness.
        scenario: Vec<PathBuf>,
        /// Output folder (created if missing).
        #[arg(long, default_value = "figures")]
        out: PathBuf,
    },
    /// The interactive workbench (egui window): sliders, live recompute, all views.
    Gui {
        /// Scenario: a bundled name or a TOML file; default: scenario1-tracking.
        scenario: Option<PathBuf>,
        /// Open guided lesson N (1 … 7: friction, poles/zeros, PI, PFC, λ-tracking,
        /// robustness, spillover); it loads its own scenario.
        #[arg(long)]
        lesson: Option<usize>,
        /// Presenter mode: larger text, fewer and larger views, high contrast (F5 toggles).
        #[arg(long)]
        present: bool,
        /// Anti-aliased lines and shapes: on, off, or auto (on, except on a software OpenGL
        /// such as Mesa's llvmpipe, where every triangle is rasterized on the CPU).
        #[arg(long, value_enum, default_value_t = Antialias::Auto)]
        antialias: Antialias,
        /// Wait until every view is computed, save the window (1600 × 1000) as this PNG and
        /// quit: pictures for slides, the docs and CI (without a display: `xvfb-run -a -s
        /// "-screen 0 1600x1000x24" pfclab gui … --screenshot F.png`).
        #[arg(long, value_name = "FILE.png")]
        screenshot: Option<PathBuf>,
    },
    /// The scenarios on offer (bundled, plus the files of ./scenarios/) with their
    /// descriptions; `pfclab scenarios show NAME` prints one, to save and edit.
    Scenarios {
        #[command(subcommand)]
        sub: Option<ScenariosSub>,
    },
}

#[derive(Subcommand)]
enum ScenariosSub {
    /// Print a scenario's TOML (`pfclab scenarios show NAME > my.toml`, edit, `pfclab run my.toml`).
    Show {
        /// A scenario name (or file).
        name: PathBuf,
    },
}

/// `pfclab gui --antialias`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Antialias {
    Auto,
    On,
    Off,
}

impl Antialias {
    #[cfg_attr(not(feature = "gui"), allow(dead_code))]
    fn forced(self) -> Option<bool> {
        match self {
            Antialias::Auto => None,
            Antialias::On => Some(true),
            Antialias::Off => Some(false),
        }
    }
}

#[cfg(feature = "gui")]
fn gui(
    path: Option<&std::path::Path>,
    lesson: Option<usize>,
    present: bool,
    antialias: Antialias,
    shot: Option<&std::path::Path>,
) -> Result<()> {
    pfclab::app::run_with(path, lesson, present, antialias.forced(), shot)
}

#[cfg(not(feature = "gui"))]
fn gui(
    _path: Option<&std::path::Path>,
    _lesson: Option<usize>,
    _present: bool,
    _antialias: Antialias,
    _shot: Option<&std::path::Path>,
) -> Result<()> {
    Err(pfclab::Error::Other(
        "this pfclab was built without the `gui` feature; rebuild with the default features (`cargo build --release`)"
            .into(),
    ))
}

#[cfg(feature = "gui")]
fn gui_bench(
    path: &std::path::Path,
    n: &[usize],
    reps: usize,
    rtol: Option<f64>,
    atol: Option<f64>,
    antialias: Antialias,
) -> Result<String> {
    pfclab::app::bench::gui_latency(path, n, reps, rtol, atol, antialias.forced().unwrap_or(true))
}

#[cfg(not(feature = "gui"))]
fn gui_bench(
    _path: &std::path::Path,
    _n: &[usize],
    _reps: usize,
    _rtol: Option<f64>,
    _atol: Option<f64>,
    _antialias: Antialias,
) -> Result<String> {
    Err(pfclab::Error::Other("bench --gui needs the `gui` feature".into()))
}

/// Overrides of the scenario's numerics (`run`, `record`, `atlas`).
#[derive(clap::Args, Debug, Default, Clone)]
struct OverrideArgs {
    /// Relative tolerance of the simulation (default: the scenario's).
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance of the simulation [rad/s] (default: the scenario's).
    #[arg(long)]
    atol: Option<f64>,
    /// Number of grid intervals n of the shaft (default: the scenario's).
    #[arg(long)]
    n: Option<usize>,
    /// End time [s] (default: the scenario's).
    #[arg(long = "t-end")]
    t_end: Option<f64>,
}

impl OverrideArgs {
    fn overrides(&self) -> pfclab::runner::Overrides {
        pfclab::runner::Overrides { rtol: self.rtol, atol: self.atol, n: self.n, t_end: self.t_end }
    }
}

/// Where a Rerun recording goes (needs the `rerun` feature).
#[derive(clap::Args, Debug, Default, Clone)]
struct SinkArgs {
    /// Write a Rerun recording to this .rrd file (headless, no viewer needed); with several
    /// scenarios FILE-<scenario>.rrd each.
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
    /// Start a Rerun viewer (`rerun` from PATH) and stream the recording to it.
    #[arg(long)]
    spawn: bool,
    /// Stream the recording to a running Rerun viewer: `--connect` (rerun+http://127.0.0.1:9876/proxy)
    /// or `--connect=URL`.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "", require_equals = true)]
    connect: Option<String>,
}

impl SinkArgs {
    fn given(&self) -> usize {
        self.save.is_some() as usize + self.spawn as usize + self.connect.is_some() as usize
    }
}

#[cfg(feature = "rerun")]
fn sink_of(a: &SinkArgs) -> Result<Option<pfclab::record::Sink>> {
    use pfclab::record::Sink;
    if a.given() > 1 {
        return Err(pfclab::Error::Other("give only one of --save, --spawn, --connect".into()));
    }
    Ok(if let Some(p) = &a.save {
        Some(Sink::Save(p.clone()))
    } else if a.spawn {
        Some(Sink::Spawn)
    } else {
        a.connect.as_ref().map(|u| Sink::Connect(if u.is_empty() { None } else { Some(u.clone()) }))
    })
}

#[cfg(not(feature = "rerun"))]
fn no_rerun(a: &SinkArgs) -> Result<()> {
    if a.given() > 0 {
        return Err(pfclab::Error::Other("--save/--spawn/--connect: this pfclab was built without the rerun feature (rebuild with the default features)".into()));
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    let Some(cmd) = cli.cmd else {
        // no subcommand: the app when a display is there, else the help and how to go headless
        if cfg!(feature = "gui") && pfclab::cli::display_available() {
            return gui(None, None, false, Antialias::Auto, None);
        }
        let _ = Cli::command().print_help();
        let why = if cfg!(feature = "gui") {
            "no display found (DISPLAY / WAYLAND_DISPLAY unset)"
        } else {
            "this pfclab was built without the `gui` feature"
        };
        println!(
            "\n{why}: run headless with `pfclab analyze [SCENARIO]` or `pfclab run SCENARIO`, or open the app \
             on a virtual display with `xvfb-run -a -s \"-screen 0 1600x1000x24\" pfclab gui [SCENARIO]` (default features)."
        );
        return Ok(());
    };
    match cmd {
        Cmd::Atlas(a) => atlas_cmd(*a),
        Cmd::Converge { scenario, n, rtol, atol, json } => {
            let mut sc = pfclab::cli::load(&scenario)?;
            pfclab::runner::Overrides { rtol, atol, n: None, t_end: None }.apply(&mut sc);
            let rows = pfclab::converge::study(&sc, &n)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&pfclab::converge::to_json(&sc, &rows)).unwrap_or_default()
                );
            } else {
                print!("{}", pfclab::converge::text(&sc, &rows));
            }
            Ok(())
        }
        Cmd::Scenarios { sub: None } => {
            print!("{}", bundled::list_text(&bundled::catalogue(std::path::Path::new(bundled::LOCAL_DIR))?));
            Ok(())
        }
        Cmd::Scenarios { sub: Some(ScenariosSub::Show { name }) } => {
            let o = bundled::resolve_origin(&name, std::path::Path::new(bundled::LOCAL_DIR))?;
            if let bundled::Origin::File(p) = &o {
                eprintln!("(from {})", p.display());
            }
            print!("{}", o.text()?);
            Ok(())
        }
        Cmd::Figures { scenario, out } => {
            let files: Vec<PathBuf> = if scenario.is_empty() {
                pfclab::figures::PAPER_SET.iter().map(PathBuf::from).collect()
            } else {
                scenario
            };
            let mut scs = Vec::new();
            for f in &files {
                scs.push((bundled::resolve(f)?.0, f.display().to_string()));
            }
            for p in pfclab::figures::write_all(&scs, &out)? {
                println!("{}", p.display());
            }
            Ok(())
        }
        Cmd::Gui { scenario, lesson, present, antialias, screenshot } => {
            gui(scenario.as_deref(), lesson, present, antialias, screenshot.as_deref())
        }
        Cmd::Analyze { scenario, kfr, speed, n, json, no_timing, rec } => {
            #[cfg(feature = "rerun")]
            let sink = sink_of(&rec)?;
            #[cfg(not(feature = "rerun"))]
            no_rerun(&rec)?;
            let mut sc = pfclab::cli::load(&scenario)?;
            if let Some(k) = kfr {
                sc.design.design_slope = k;
                sc.design.linearize = Linearize::DesignSlope;
            }
            if let Some(w) = speed {
                sc.design.operating_speed = w;
                sc.design.linearize = Linearize::OperatingSpeed;
            }
            if let Some(n) = n {
                sc.plant.n = n;
            }
            sc.validate()?;
            let a = pfclab::analysis::analyze(&sc)?;
            if json {
                let mut v = pfclab::report::analysis_json(&sc, &a);
                if no_timing {
                    pfclab::report::strip_timing(&mut v);
                }
                println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
            } else {
                let text = pfclab::report::analysis_text(&sc, &a);
                print!("{}", if no_timing { pfclab::report::drop_timing_lines(&text) } else { text });
            }
            #[cfg(feature = "rerun")]
            if let Some(s) = sink {
                pfclab::record::record_analysis(&s, &sc, &a)?;
                if let pfclab::record::Sink::Save(p) = &s {
                    eprintln!("recording written to {}", p.display());
                }
            }
            // what did work is printed above; a failed design is still a failure
            if let Err(e) = &a.core.design {
                return Err(pfclab::Error::Other(format!("the PFC design failed: {e}")));
            }
            Ok(())
        }
        Cmd::Run { scenario, all, json, csv, no_timing, ov, rec } => {
            #[cfg(feature = "rerun")]
            let sink = sink_of(&rec)?;
            #[cfg(not(feature = "rerun"))]
            no_rerun(&rec)?;
            let files = pfclab::cli::origins(&scenario, all)?;
            if files.is_empty() {
                return Err(pfclab::Error::Other(
                    "give a scenario (a name from `pfclab scenarios`, or a file) or --all".into(),
                ));
            }
            let ov = ov.overrides();
            let mut runs = Vec::new();
            for f in &files {
                let mut sc = f.load()?;
                ov.apply(&mut sc);
                sc.validate()?;
                let cases = pfclab::sim::run_scenario(&sc)?;
                if json {
                    let mut v = pfclab::report::run_json(&sc, &cases);
                    if no_timing {
                        pfclab::report::strip_timing(&mut v);
                    }
                    println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
                } else if !all {
                    let text = pfclab::report::run_text(&sc, &cases);
                    print!("{}", if no_timing { pfclab::report::drop_timing_lines(&text) } else { text });
                }
                #[cfg(feature = "rerun")]
                if let Some(s) = &sink {
                    let s = s.for_scenario(&sc.name, files.len() > 1);
                    pfclab::record::record_run(&s, &sc, &cases)?;
                    if let pfclab::record::Sink::Save(p) = &s {
                        eprintln!("recording written to {}", p.display());
                    }
                }
                runs.push((sc, cases));
            }
            if let Some(path) = csv {
                pfclab::report::write_csv(&path, &runs)?;
            }
            if all && !json {
                print!("{}", pfclab::report::summary_text(&runs, !no_timing));
            }
            Ok(())
        }
        Cmd::Record { files, all, out, verify, no_analysis, ov } => {
            let ov = ov.overrides();
            record_cmd(files, all, &out, verify, no_analysis, &ov)
        }
        Cmd::Bench { n, reps, sim, rtol, atol, gui, antialias, methods, t_end, export, report, only } => {
            if let Some(p) = report {
                let exe = std::env::current_exe()
                    .map_err(|e| pfclab::Error::Other(format!("bench --report: cannot find this binary: {e}")))?;
                pfclab::bench::report::write_report(&exe, &p, only.as_deref())?;
                println!("wrote {}", p.display());
                return Ok(());
            }
            if let Some(p) = export {
                println!("{}", pfclab::bench::export_model(&p, n.first().copied().unwrap_or(100), t_end)?);
                return Ok(());
            }
            if let Some(p) = methods {
                print!("{}", pfclab::bench::methods_bench(&p, &n, reps.max(1), t_end)?);
                return Ok(());
            }
            if let Some(p) = gui {
                print!("{}", gui_bench(&p, &n, reps.max(1), rtol, atol, antialias)?);
                return Ok(());
            }
            match sim {
                Some(p) => {
                    let ov = pfclab::runner::Overrides { rtol, atol, n: None, t_end: None };
                    print!("{}", pfclab::bench::sim_bench(&p, &n, reps.max(1), &ov)?)
                }
                None => print!("{}", pfclab::bench::analysis_bench(&n, reps.max(1))?),
            }
            Ok(())
        }
    }
}

/// `pfclab record`: one .rrd per scenario (analysis and run), each read back and checked;
/// or, with --verify, only the check.
#[cfg(feature = "rerun")]
fn record_cmd(
    files: Vec<PathBuf>,
    all: bool,
    out: &std::path::Path,
    verify: bool,
    no_analysis: bool,
    ov: &pfclab::runner::Overrides,
) -> Result<()> {
    use pfclab::record;
    if verify {
        if files.is_empty() {
            return Err(pfclab::Error::Other("record --verify: give the .rrd files to check".into()));
        }
        for f in &files {
            println!("{}", record::read::verify(f)?);
        }
        return Ok(());
    }
    let files = pfclab::cli::origins(&files, all)?;
    if files.is_empty() {
        return Err(pfclab::Error::Other("record: give scenarios (names or files) or --all".into()));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| pfclab::fsio::write_error("the output folder", out, format!("cannot create it: {e}")))?;
    for f in &files {
        let mut sc = f.load()?;
        ov.apply(&mut sc);
        sc.validate()?;
        let path = out.join(format!("{}.rrd", record::slug(&sc.name)));
        let sink = record::Sink::Save(path.clone());
        let cases = pfclab::sim::run_scenario(&sc)?;
        if no_analysis {
            record::record_run(&sink, &sc, &cases)?;
        } else {
            let a = pfclab::analysis::analyze(&sc)?;
            record::record_full(&sink, &sc, &a, &cases)?;
        }
        println!("{}", record::read::verify(&path)?);
    }
    Ok(())
}

#[cfg(not(feature = "rerun"))]
fn record_cmd(
    _: Vec<PathBuf>,
    _: bool,
    _: &std::path::Path,
    _: bool,
    _: bool,
    _: &pfclab::runner::Overrides,
) -> Result<()> {
    Err(pfclab::Error::Other(
        "record: this pfclab was built without the rerun feature (rebuild with the default features)".into(),
    ))
}

/// `pfclab … | head`: once the reader of stdout has gone, the next `println!` panics with
/// "failed printing to stdout: Broken pipe". That one panic ends the process quietly with the
/// status a shell gives a process killed by SIGPIPE (128 + 13), as for other Unix tools;
/// every other panic is reported as usual. (SIGPIPE itself stays ignored, as Rust sets it:
/// the Rerun connection needs write errors on its sockets, not the signal.)
/// The library's `tracing` events on stderr when `RUST_LOG` asks for them (e.g.
/// `RUST_LOG=pfclab::sim::modal=debug`: the modal integrator's decompositions and handovers);
/// without `RUST_LOG` no subscriber is installed and the events cost nothing.
fn log_to_stderr_if_asked() {
    use std::io::IsTerminal;
    if std::env::var_os("RUST_LOG").is_none() {
        return;
    }
    let filter = match tracing_subscriber::EnvFilter::try_from_default_env() {
        Ok(filter) => filter,
        Err(e) => {
            eprintln!("warning: RUST_LOG is not a filter ({e}); no diagnostics");
            return;
        }
    };
    let ansi = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    // another subscriber already in place (none is, in this binary) keeps its own
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(ansi)
        .without_time()
        .try_init();
}

fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}

fn main() -> ExitCode {
    quiet_on_closed_stdout();
    log_to_stderr_if_asked();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // some causes (TOML's parse errors) end in a newline of their own
            eprintln!("error: {}", e.to_string().trim_end());
            ExitCode::FAILURE
        }
    }
}

/// `pfclab atlas`: a grid or sampled run, or `merge` of shards.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
struct AtlasCmd {
    #[command(subcommand)]
    sub: Option<AtlasSub>,
    #[command(flatten)]
    args: AtlasArgs,
}

#[derive(Subcommand)]
enum AtlasSub {
    /// Join the parts written with --shard K/N into one atlas (every point exactly once); a
    /// missing or failed shard is an error that names it and how to re-run it.
    Merge {
        /// The parts (files written by `pfclab atlas … --shard K/N --out PART`).
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// The merged atlas (JSON Lines).
        #[arg(long)]
        out: PathBuf,
        /// Also write the CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
        #[command(flatten)]
        view: ViewArgs,
        #[command(flatten)]
        rec: SinkArgs,
    },
}

/// Which pair of axes the map and the Rerun view show, and how.
#[derive(clap::Args, Debug, Default, Clone)]
struct ViewArgs {
    /// The axes of the map and the Rerun view, rows then columns (default: the first two).
    #[arg(long, value_name = "A,B")]
    view: Option<String>,
    /// `slice` (the other axes at their nominal grid value, factor 1, or the middle one) or
    /// `marginal` (each cell over all values of the other axes). Default: slice for a grid,
    /// marginal for a sampled design.
    #[arg(long, value_name = "slice|marginal")]
    view_as: Option<String>,
    /// Bins of the marginal tables and of a sampled parameter in the map (default 10).
    #[arg(long)]
    bins: Option<usize>,
}

#[derive(clap::Args)]
struct AtlasArgs {
    /// Scenario: a bundled name or a TOML file.
    scenario: Option<PathBuf>,
    /// A grid axis NAME=FROM:TO:COUNT (factors on the scenario's value), 1 to 6 times for a
    /// full grid, e.g. --grid tau_st=0.5:1.5:41 --grid J2=0.5:1.5:41.
    #[arg(long = "grid", value_name = "NAME=FROM:TO:COUNT")]
    grid: Vec<String>,
    /// A sampled design instead of a grid: `sobol:N` or `lhs:N` points over the --param ranges.
    #[arg(long, value_name = "sobol:N|lhs:N", conflicts_with = "grid")]
    sample: Option<String>,
    /// A range NAME=FROM:TO (factors) of a sampled design, once per parameter.
    #[arg(long = "param", value_name = "NAME=FROM:TO", requires = "sample")]
    param: Vec<String>,
    /// Seed of the sampled design (the same seed gives the same points).
    #[arg(long, default_value_t = 0, requires = "sample")]
    seed: u64,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    jobs: Option<usize>,
    /// Compute only shard K of N (round robin over the points); needs --out. `auto`: K and N
    /// of this Slurm array task (SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN + 1,
    /// SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<String>,
    /// Evaluate the L_d of this TOML file ([[ld]] tables with name and factors) as well.
    #[arg(long, value_name = "FILE")]
    compare_ld: Option<PathBuf>,
    /// Write the atlas (or the shard) as JSON Lines (header, shard, one point per line);
    /// `{K}` and `{N}` in the name are replaced by the shard's numbers.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write one CSV row per design and point.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// No progress on stderr (it is shown only when stderr is a terminal anyway).
    #[arg(long, short)]
    quiet: bool,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    ov: OverrideArgs,
    #[command(flatten)]
    rec: SinkArgs,
}

fn atlas_outputs(
    a: &pfclab::atlas::Atlas,
    out: Option<&std::path::Path>,
    csv: Option<&std::path::Path>,
    view: &ViewArgs,
    rec: &SinkArgs,
) -> Result<()> {
    // the atlas and the CSV first: a view or a recording that cannot be made must not cost the
    // result (`pfclab atlas merge FILE --out … --view …` shows it again)
    if let Some(p) = out {
        pfclab::atlas::write(p, a)?;
        eprintln!("atlas written to {}", p.display());
    }
    if let Some(p) = csv {
        pfclab::fsio::write_atomic(p, pfclab::atlas::csv(a).as_bytes(), "the atlas CSV file")?;
    }
    let v = pfclab::atlas::View::parse(a, view.view.as_deref(), view.view_as.as_deref(), view.bins)?;
    #[cfg(feature = "rerun")]
    if let Some(s) = sink_of(rec)? {
        pfclab::record::atlas::record_atlas(&s, a, &v)?;
        if let pfclab::record::Sink::Save(p) = &s {
            eprintln!("recording written to {}", p.display());
        }
    }
    #[cfg(not(feature = "rerun"))]
    let _ = rec; // refused before computing by `atlas_preflight` if any sink was given
    print!("{}", pfclab::atlas::summary_with_view(a, &v));
    Ok(())
}

/// The output options of an atlas, checked before any point is computed: a build without
/// Rerun refuses `--save`/`--spawn`/`--connect`, two sinks at once are refused, and every
/// output file must go into an existing folder.
fn atlas_preflight(out: Option<&std::path::Path>, csv: Option<&std::path::Path>, rec: &SinkArgs) -> Result<()> {
    #[cfg(feature = "rerun")]
    sink_of(rec)?;
    #[cfg(not(feature = "rerun"))]
    no_rerun(rec)?;
    for (what, p) in [("the atlas file", out), ("the atlas CSV file", csv), ("the recording", rec.save.as_deref())] {
        if let Some(p) = p {
            pfclab::fsio::require_folder(what, p, "(checked before computing)")?;
        }
    }
    Ok(())
}

fn atlas_cmd(a: AtlasCmd) -> Result<()> {
    use pfclab::atlas;
    use std::io::IsTerminal as _;
    if let Some(AtlasSub::Merge { parts, out, csv, view, rec }) = a.sub {
        atlas_preflight(Some(&out), csv.as_deref(), &rec)?;
        let merged = atlas::merge_files(&parts, &out)?;
        eprintln!("atlas written to {}", out.display());
        return atlas_outputs(&merged, None, csv.as_deref(), &view, &rec);
    }
    let a = a.args;
    let Some(path) = &a.scenario else {
        return Err(pfclab::Error::Other(
            "atlas: give a scenario, a name or a file (or `pfclab atlas merge PARTS… --out FILE`)".into(),
        ));
    };
    let mut sc = bundled::resolve(path)?.0;
    a.ov.overrides().apply(&mut sc);
    sc.validate()?;
    let (sampling, axes) = match &a.sample {
        None => {
            if a.grid.is_empty() || a.grid.len() > atlas::MAX_AXES {
                return Err(pfclab::Error::Other(format!(
                    "atlas: give 1 to {} --grid NAME=FROM:TO:COUNT axes (got {}), or a sampled design: --sample sobol:N|lhs:N --param NAME=FROM:TO …",
                    atlas::MAX_AXES,
                    a.grid.len()
                )));
            }
            (atlas::Sampling::Grid, a.grid.iter().map(|g| atlas::Axis::parse(g, &sc)).collect::<Result<Vec<_>>>()?)
        }
        Some(s) => {
            if a.param.is_empty() {
                return Err(pfclab::Error::Other(
                    "atlas --sample: give the ranges with --param NAME=FROM:TO (once per parameter)".into(),
                ));
            }
            (
                atlas::Sampling::parse(s, a.seed)?,
                a.param.iter().map(|g| atlas::Axis::parse_range(g, &sc)).collect::<Result<Vec<_>>>()?,
            )
        }
    };
    let shard = a.shard.as_deref().map(atlas::Shard::parse_arg).transpose()?;
    let out = match (shard, &a.out) {
        (Some(_), None) => {
            return Err(pfclab::Error::Other("atlas --shard: give --out PART.jsonl for the part".into()))
        }
        (Some(s), Some(p)) => {
            Some(PathBuf::from(p.to_string_lossy().replace("{K}", &s.k.to_string()).replace("{N}", &s.n.to_string())))
        }
        (None, p) => p.clone(),
    };
    let compare = match &a.compare_ld {
        Some(p) => atlas::read_ld_file(p)?,
        None => vec![],
    };
    atlas_preflight(out.as_deref(), a.csv.as_deref(), &a.rec)?;
    let spec = atlas::AtlasSpec { sampling, axes, shard, compare, jobs: a.jobs };
    let total = atlas::check_design(&spec.sampling, &spec.axes)?;
    let owned = shard.map_or(total, |s| (0..total).filter(|&i| s.owns(i)).count());
    let show = !a.quiet && std::io::stderr().is_terminal();
    let progress = pfclab::cli::Progress::new(owned * (1 + spec.compare.len()));
    let t = std::time::Instant::now();
    let at =
        if show { atlas::compute_with_progress(&sc, &spec, &|| progress.tick())? } else { atlas::compute(&sc, &spec)? };
    if show {
        eprintln!();
    }
    let wall = t.elapsed().as_secs_f64();
    let npts: usize = at.designs.iter().map(|d| d.points.len()).sum();
    atlas_outputs(&at, out.as_deref(), a.csv.as_deref(), &a.view, &a.rec)?;
    // the size of the pool the points ran on (`--jobs`, else RAYON_NUM_THREADS, else one per core)
    let threads = a.jobs.unwrap_or_else(rayon::current_num_threads);
    println!(
        "{npts} points in {wall:.1} s on {threads} threads ({:.1} ms per point per thread)",
        wall * 1e3 * threads as f64 / npts.max(1) as f64
    );
    Ok(())
}
