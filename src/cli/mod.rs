//! The `pfclab` command line: the definition of its subcommands and their dispatch. Each
//! subcommand is one module with its arguments and what it runs; the numerics, reports,
//! figures and recordings are the library's.

mod analyze;
mod atlas;
mod bench;
mod common;
mod converge;
mod figures;
mod gui;
mod record;
mod run;
mod scenarios;
mod serve;

use clap::{CommandFactory, Parser, Subcommand};
use pfclab::Result;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "pfclab",
    version,
    about = "Friction-induced instabilities in drive systems: shaft model, linear analysis, PFC design, λ-tracking simulation"
)]
struct Cli {
    /// Diagnostics on stderr: -v the app's latencies, -vv also the numerics' fallbacks and the
    /// integrator's decisions (RUST_LOG, e.g. RUST_LOG=pfclab::sim=debug, chooses precisely).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Linear analysis: poles, zeros, crossings, reduced model, PFC design, ASPR, root-locus thresholds.
    Analyze(analyze::Args),
    /// Nonlinear closed-loop simulation of a scenario (all its cases), with the measures.
    Run(run::Args),
    /// Write Rerun recordings (.rrd) of analysis and run, one file per scenario (the CI
    /// snapshot), or read recordings back and check them (--verify).
    Record(record::Args),
    /// Benchmarks: the analysis at several n (default), a simulation (--sim), the
    /// integration methods (--methods), the app (--gui), or the whole suite as a report
    /// (--report).
    Bench(bench::Args),
    /// Robustness atlas: linear verdicts and the nonlinear run over a grid of one to six
    /// plant or design parameters, or a sampled design of any number (`pfclab atlas merge`
    /// joins shards).
    Atlas(Box<atlas::Args>),
    /// Mesh study: poles, zeros, crossings, F(s), k* and the scenario's measures for several n.
    Converge(converge::Args),
    /// The paper's figures (2, 4, 5, 6, 8, 9, 11–16) as SVG and PNG, with captions giving
    /// pfclab's and the paper's numbers (and DIR/figures.md listing them).
    Figures(figures::Args),
    /// The interactive workbench (egui window): sliders, live recompute, all views.
    Gui(gui::Args),
    /// The scenarios on offer (bundled, plus the files of ./scenarios/) with their
    /// descriptions; `pfclab scenarios show NAME` prints one, to save and edit.
    Scenarios(scenarios::Args),
    /// Serve recordings (.rrd) to web browsers with Rerun's web viewer: prints the URL to
    /// open, serves until Ctrl+C.
    Serve(serve::Args),
}

/// Without a subcommand: the app when a display is there, else the help and how to go headless.
fn no_subcommand() -> Result<()> {
    if cfg!(feature = "gui") && common::display_available() {
        return gui::run(gui::Args::app_defaults());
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
    Ok(())
}

fn dispatch(cmd: Option<Cmd>) -> Result<()> {
    match cmd {
        None => no_subcommand(),
        Some(Cmd::Analyze(a)) => analyze::run(a),
        Some(Cmd::Run(a)) => run::run(a),
        Some(Cmd::Record(a)) => record::run(a),
        Some(Cmd::Bench(a)) => bench::run(a),
        Some(Cmd::Atlas(a)) => atlas::run(*a),
        Some(Cmd::Converge(a)) => converge::run(a),
        Some(Cmd::Figures(a)) => figures::run(a),
        Some(Cmd::Gui(a)) => gui::run(a),
        Some(Cmd::Scenarios(a)) => scenarios::run(a),
        Some(Cmd::Serve(a)) => serve::run(a),
    }
}

/// The diagnostics of the library (`tracing` events) on stderr, when `-v` or RUST_LOG asks
/// for them (RUST_LOG wins when it is set and not empty; e.g. `RUST_LOG=pfclab::sim::modal=debug`: the
/// modal integrator's decompositions and handovers). Otherwise no subscriber is installed and
/// the events cost nothing.
fn diagnostics(verbose: u8) {
    use std::io::IsTerminal as _;
    use tracing_subscriber::EnvFilter;
    let filter = match (std::env::var_os("RUST_LOG").filter(|v| !v.is_empty()), verbose) {
        (None, 0) => return,
        (None, 1) => EnvFilter::new("pfclab=info"),
        (None, 2) => EnvFilter::new("pfclab=debug"),
        (None, _) => EnvFilter::new("pfclab=trace"),
        (Some(_), _) => match EnvFilter::try_from_default_env() {
            Ok(f) => f,
            Err(e) => {
                eprintln!("warning: RUST_LOG is not a filter ({e}); no diagnostics");
                return;
            }
        },
    };
    let ansi = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(ansi)
        .without_time()
        .try_init();
}

/// `pfclab … | head`: once the reader of stdout has gone, the next `println!` panics with
/// "failed printing to stdout: Broken pipe". That one panic ends the process quietly with the
/// status a shell gives a process killed by SIGPIPE (128 + 13), as for other Unix tools;
/// every other panic is reported as usual. (SIGPIPE itself stays ignored, as Rust sets it:
/// the Rerun connection needs write errors on its sockets, not the signal.)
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

/// Parses the command line, runs it, and reports an error as `error: …` with status 1.
pub fn main() -> ExitCode {
    quiet_on_closed_stdout();
    let cli = Cli::parse();
    diagnostics(cli.verbose);
    match dispatch(cli.cmd) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", pfclab::error::chain(&e));
            ExitCode::FAILURE
        }
    }
}
