//! `pfclab gui`: the interactive workbench.

use super::common::{Antialias, ServeArgs};
use pfclab::Result;
use std::path::PathBuf;

/// The arguments of `pfclab gui`.
#[derive(clap::Args)]
#[command(mut_arg("serve", |a| a.help(
    "Stream the session (every recompute) to web browsers from the start (Rerun's web viewer: nothing to \
     install); the URL is printed and shown with its QR code in the Rerun group; serving stops when the \
     window closes"
)))]
pub struct Args {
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
    #[command(flatten)]
    serve: ServeArgs,
}

impl Args {
    /// The app with its defaults (`pfclab` without a subcommand).
    pub fn app_defaults() -> Args {
        Args {
            scenario: None,
            lesson: None,
            present: false,
            antialias: Antialias::Auto,
            screenshot: None,
            serve: ServeArgs::default(),
        }
    }
}

/// Opens the window, if there is a display.
#[cfg(feature = "gui")]
pub fn run(a: Args) -> Result<()> {
    use pfclab::app;
    a.serve.check()?;
    // a lesson that does not exist, before anything else
    app::Options { lesson: a.lesson, ..Default::default() }.validate()?;
    if !super::common::display_available() {
        return Err(pfclab::Error::Unavailable(app::HEADLESS_HINT.into()));
    }
    // the server before the window: a port in use is an error of the command
    let served = super::serve::Served::start(&a.serve)?;
    let opts = app::Options {
        lesson: a.lesson,
        present: a.present,
        antialias: a.antialias.forced(),
        screenshot: a.screenshot,
        #[cfg(feature = "web")]
        serve: served.server().cloned(),
    };
    let _ = &served;
    app::run(a.scenario.as_deref(), opts)
}

/// A build without the app says how to get it.
#[cfg(not(feature = "gui"))]
pub fn run(a: Args) -> Result<()> {
    a.serve.check()?;
    Err(pfclab::Error::Unavailable(
        "this pfclab was built without the `gui` feature; rebuild with the default features (`cargo build --release`)"
            .into(),
    ))
}
