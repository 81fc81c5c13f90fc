//! One error type for the whole library. Every variant names the offending value so that
//! the CLI and the GUI can show the user what to change, and keeps the error that caused it
//! (if any) as its [`source`](std::error::Error::source). The message of a variant with a
//! source already contains the source's text, so a printer that walks the causes (the CLI's
//! `error: …` line) does not repeat it.
//!
//! Causes that are not `Clone` are held in an [`Arc`], so that `Error` stays `Clone` (the app
//! keeps and copies errors): match the variant to get the typed cause (`Error::Io { source,
//! .. }` gives the `std::io::Error`); through `source()` it is the `Arc`, whose own `source()`
//! is the cause's.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use thiserror::Error;

/// Errors of pfclab's numerics, scenario handling, files, recordings and app.
#[derive(Debug, Error, Clone)]
pub enum Error {
    /// The command line, the app or a caller of the library asked for something incomplete
    /// or inconsistent: no scenario, two sinks at once, `--shard` without `--out`, a lesson
    /// that does not exist, an export before anything was simulated, …. The text says what
    /// to give instead.
    #[error("{0}")]
    Usage(String),

    /// What was asked needs something this build or this machine does not have: a Cargo
    /// feature left out at build time (`rerun`, `gui`), or a display for the app.
    #[error("{0}")]
    Unavailable(String),

    /// Reading a file or listing a folder failed: a scenario file or the local scenario
    /// folder, an atlas file, the L_d file of `--compare-ld`, a recording.
    #[error("cannot read {what} {}: {source}", .path.display())]
    Io {
        /// What the file is ("scenario file", "the atlas file", …).
        what: String,
        path: PathBuf,
        #[source]
        source: Arc<std::io::Error>,
    },

    /// A scenario argument is no file and no bundled scenario's name.
    #[error(
        "cannot read scenario file {name}: no such file, and not the name of a scenario (bundled: {}; \
         `pfclab scenarios` lists them)",
        .bundled.join(", ")
    )]
    UnknownScenario {
        /// The argument as given.
        name: String,
        /// The names of the bundled scenarios.
        bundled: Vec<String>,
    },

    /// A scenario argument names something that exists but is not a file (a folder).
    #[error("cannot read scenario file {}: is not a file", .path.display())]
    NotAFile { path: PathBuf },

    /// A TOML file (a scenario, the L_d file of `--compare-ld`) is not valid TOML or has an
    /// unknown key or a wrong type.
    #[error("scenario {path}: {source}")]
    Parse {
        /// The file, or where the text came from ("bundled NAME.toml").
        path: String,
        #[source]
        source: toml::de::Error,
    },

    /// Writing an output file failed (nothing is left under `path`: writers go through a
    /// temporary file in the same folder that is renamed at the end, see [`crate::fsio`]);
    /// also `bench --report`'s `out/` folder that could not be made.
    #[error("cannot write {what} {}: {source}", .path.display())]
    Write {
        /// What the file is ("the CSV file", "the atlas file", …).
        what: String,
        path: PathBuf,
        #[source]
        source: Arc<std::io::Error>,
    },

    /// A folder for outputs could not be created.
    #[error("cannot write {what} {}: cannot create it: {source}", .path.display())]
    CreateFolder {
        /// What the folder is for ("the output folder", …).
        what: String,
        path: PathBuf,
        #[source]
        source: Arc<std::io::Error>,
    },

    /// The folder of an output file does not exist; refused before any work that the failed
    /// write would lose ([`crate::fsio::require_folder`]).
    #[error(
        "cannot write {what} {}: the folder {} does not exist{}",
        .path.display(),
        .folder.display(),
        spaced(.hint)
    )]
    MissingFolder {
        what: String,
        path: PathBuf,
        /// The folder that is missing.
        folder: PathBuf,
        /// What to do about it ("" if nothing is said).
        hint: String,
    },

    /// A value could not be written as TOML or JSON (a scenario export, an atlas).
    #[error("cannot serialize {what}: {source}")]
    Serialize {
        /// What was serialized ("scenario", "the atlas").
        what: String,
        /// The serializer's error (`toml::ser::Error`, `serde_json::Error`).
        #[source]
        source: Arc<dyn std::error::Error + Send + Sync>,
    },

    /// A parameter has a non-physical or out-of-range value.
    #[error("{key} = {value}: {reason}")]
    Invalid { key: String, value: String, reason: String },

    /// A numerical computation met a degenerate case it cannot go past: a transfer function
    /// that is identically zero or improper, s at a pole, a singular or non-finite matrix, a
    /// breakdown of the tridiagonal form, a loop equation without a solution. The text says
    /// which and where.
    #[error("{0}")]
    Degenerate(String),

    /// The PFC design (20)-(21), or a compensator given as a rational function, cannot be
    /// made for this plant (a degree that does not fit, an improper result).
    #[error("{0}")]
    Design(String),

    /// The Sylvester matrix of the Diophantine equation (20) is singular.
    #[error(
        "PFC design: the Sylvester matrix of sD(s)A(s) + M(s)B(s) = L_d(s) is singular \
         (condition number {cond:.3e}): sD(s) and M(s) share a common factor, closest pair of \
         roots {root_d} (of sD) and {root_m} (of M)"
    )]
    SingularSylvester { cond: f64, root_d: String, root_m: String },

    /// The degree of L_d does not fit (21).
    #[error("PFC design: L_d has degree {got}, but (21) needs degree {expected} for a plant with d = {d}, m = {m}")]
    LdDegree { got: usize, expected: usize, d: usize, m: usize },

    /// Something that needs the PFC design (Fig. 9, the PFC controller, a design of an atlas,
    /// `pfclab analyze`'s exit status) found that the design failed; `what` names it.
    #[error("{what}: {source}")]
    NeedsDesign {
        what: String,
        #[source]
        source: Box<Error>,
    },

    /// A numerical algorithm did not converge.
    #[error("{what} did not converge: {detail}")]
    NoConvergence { what: String, detail: String },

    /// A simulation failed (step-size underflow, non-finite state, ...).
    #[error("simulation failed at t = {t:.6} s: {reason}")]
    Simulation { t: f64, reason: String },

    /// The caller asked to stop (e.g. the app superseded the request).
    #[error("cancelled")]
    Cancelled,

    /// The app dropped a slow computation because a newer request replaced it.
    #[error("superseded by a newer request")]
    Superseded,

    /// A computation of the app's workers panicked; `what` names the worker.
    #[error("internal error in the {what}: {message}")]
    Panic {
        what: String,
        /// The panic's message.
        message: String,
    },

    /// A scenario of a lesson could not be opened (`lesson` is 1-based).
    #[error("lesson {lesson}: {source}")]
    Lesson {
        lesson: usize,
        #[source]
        source: Box<Error>,
    },

    /// Drawing a figure failed (the plotting library's message).
    #[error("cannot draw the figure {}: {reason}", .path.display())]
    Figure { path: PathBuf, reason: String },

    /// Encoding a figure as PNG failed.
    #[error("cannot encode the figure {}: {source}", .path.display())]
    FigureEncode {
        path: PathBuf,
        #[source]
        source: Arc<image::ImageError>,
    },

    /// A line of an atlas file is not JSON of the atlas format (`line` is 1-based).
    #[error("{}, line {line}: not an atlas file written by `pfclab atlas --out` ({source})", .path.display())]
    AtlasSyntax {
        path: PathBuf,
        line: usize,
        #[source]
        source: Arc<serde_json::Error>,
    },

    /// A line of an atlas file reads but does not fit the file (a point outside the design
    /// of the header, a shard line without 1 <= K <= N).
    #[error("{}, line {line}: not an atlas file written by `pfclab atlas --out` ({reason})", .path.display())]
    AtlasLine { path: PathBuf, line: usize, reason: String },

    /// The header of an atlas file is not consistent (its point count, no design).
    #[error("{}: not a valid atlas file: {reason}", .path.display())]
    AtlasHeader { path: PathBuf, reason: String },

    /// The header of an atlas file describes a design that is not valid.
    #[error("{}: not a valid atlas file: {source}", .path.display())]
    AtlasDesign {
        path: PathBuf,
        #[source]
        source: Box<Error>,
    },

    /// The parts given to `atlas merge` do not make one atlas: a part from another study, a
    /// point in two parts, missing points or shards (the text says which and how to re-run
    /// them).
    #[error("atlas merge: {0}")]
    AtlasMerge(String),

    /// The journal of an atlas (`FILE.journal`) cannot be used: an interrupted run's journal
    /// without `--resume`, a journal of another study, a damaged line that is not the last.
    #[error("atlas journal {}: {reason}", .path.display())]
    AtlasJournal { path: PathBuf, reason: String },

    /// The thread pool of an atlas (`--jobs`) could not be started.
    #[error("cannot start the worker threads: {0}")]
    Threads(#[source] Arc<rayon::ThreadPoolBuildError>),

    /// `pfclab bench --report` could not find or start a program.
    #[error("{what}: {source}")]
    Process {
        /// What was tried ("bench --report: cannot run PATH", …).
        what: String,
        #[source]
        source: Arc<std::io::Error>,
    },

    /// A command that `pfclab bench --report` runs failed; `stderr` is what it printed.
    #[error("bench --report: `{command}` failed: {stderr}")]
    CommandFailed { command: String, stderr: String },

    /// The app's window could not be opened. The text is eframe's error: that error cannot
    /// go between threads, so it is kept as text.
    #[cfg(feature = "gui")]
    #[error("cannot open the window: {0}")]
    Window(String),

    /// `gui --screenshot` did not give a picture (the text says why).
    #[cfg(feature = "gui")]
    #[error("--screenshot: {0}")]
    Screenshot(String),

    /// The Rerun SDK refused data or a blueprint; `what` says what was being logged.
    #[cfg(feature = "rerun")]
    #[error("Rerun recording: {what}: {source}")]
    Recording {
        what: String,
        #[source]
        source: Arc<rerun::RecordingStreamError>,
    },

    /// What was to be logged to a recording is itself an error (the root loci of an
    /// analysis failed); `what` says what was being logged.
    #[cfg(feature = "rerun")]
    #[error("Rerun recording: {what}: {source}")]
    RecordingInput {
        what: String,
        #[source]
        source: Box<Error>,
    },

    /// The Rerun SDK could not create the recording file (`--save`, `pfclab record`).
    #[cfg(feature = "rerun")]
    #[error("cannot write recording {}: cannot create it: {source}", .path.display())]
    RecordingCreate {
        path: PathBuf,
        #[source]
        source: Arc<rerun::RecordingStreamError>,
    },

    /// The Rerun SDK could not write all of a recording file.
    #[cfg(feature = "rerun")]
    #[error("cannot write recording {}: {source}", .path.display())]
    RecordingFlush {
        path: PathBuf,
        #[source]
        source: Arc<rerun::sink::SinkFlushError>,
    },

    /// A file is not a Rerun recording this version can decode.
    #[cfg(feature = "rerun")]
    #[error("cannot read the recording {}: not a readable Rerun recording: {source}", .path.display())]
    NotARecording {
        path: PathBuf,
        #[source]
        source: Arc<re_log_encoding::DecodeError>,
    },

    /// A recording holds a chunk of data that does not decode.
    #[cfg(feature = "rerun")]
    #[error("cannot read the recording {}: bad chunk: {source}", .path.display())]
    BadChunk {
        path: PathBuf,
        #[source]
        source: Arc<rerun::log::ChunkError>,
    },

    /// A recording read back lacks a part every recording of pfclab has (`record --verify`).
    #[cfg(feature = "rerun")]
    #[error("the recording {} is not complete: {reason}", .path.display())]
    IncompleteRecording { path: PathBuf, reason: String },

    /// `--spawn` found no `rerun` executable in PATH.
    #[cfg(feature = "rerun")]
    #[error("--spawn: no `rerun` viewer found in PATH; {}", INSTALL_HINT)]
    NoViewer,

    /// `--spawn` found a `rerun` viewer but could not start it.
    #[cfg(feature = "rerun")]
    #[error("--spawn: cannot start the `rerun` viewer: {source}; {}", INSTALL_HINT)]
    ViewerSpawn {
        #[source]
        source: Arc<rerun::SpawnError>,
    },

    /// `--connect`: nothing listens at the viewer's address.
    #[cfg(feature = "rerun")]
    #[error(
        "--connect: no Rerun viewer listening at {url}; start one with `rerun` ({}), or use --spawn",
        INSTALL_HINT
    )]
    NoViewerAt { url: String },

    /// `--connect URL`: the Rerun SDK does not take the address.
    #[cfg(feature = "rerun")]
    #[error("--connect {url}: {source} (expected e.g. {})", rerun::DEFAULT_CONNECT_URL)]
    ViewerUrl {
        url: String,
        #[source]
        source: Arc<rerun::RecordingStreamError>,
    },

    /// `--serve`, `pfclab serve`: another program listens at the port asked for.
    #[cfg(feature = "web")]
    #[error("{flag}: {addr} is in use by another program; choose another port with {flag} PORT (0: any free port)")]
    PortInUse {
        /// The option that sets the port (`--web-port`, `--grpc-port`).
        flag: String,
        addr: std::net::SocketAddr,
        #[source]
        source: Arc<std::io::Error>,
    },

    /// `--bind ADDR`: the address is not one of this machine's.
    #[cfg(feature = "web")]
    #[error(
        "--bind {addr}: not an address of this machine ({source}); give 127.0.0.1 (this machine only), \
         0.0.0.0 (every network) or one of the machine's addresses"
    )]
    NotThisMachine {
        addr: std::net::IpAddr,
        #[source]
        source: Arc<std::io::Error>,
    },

    /// The web viewer or its gRPC server did not start.
    #[cfg(feature = "web")]
    #[error("{flag}: cannot serve at {addr}: {reason}")]
    ServerStart { flag: String, addr: std::net::SocketAddr, reason: String },

    /// The viewer of `--spawn` or `--connect` did not take all the data (it went away).
    #[cfg(feature = "rerun")]
    #[error("the Rerun viewer did not take the data ({source}); is it running? {}", INSTALL_HINT)]
    ViewerGone {
        #[source]
        source: Arc<rerun::sink::SinkFlushError>,
    },
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// `hint` with a space in front, or nothing.
fn spaced(hint: &str) -> String {
    if hint.is_empty() {
        String::new()
    } else {
        format!(" {hint}")
    }
}

/// Helper: an `Invalid` error for a key with a value and a reason.
pub(crate) fn invalid(key: &str, value: impl std::fmt::Display, reason: &str) -> Error {
    Error::Invalid { key: key.to_string(), value: value.to_string(), reason: reason.to_string() }
}

/// Helper: an [`Error::Io`] reading `what` at `path`.
pub(crate) fn read_error(what: &str, path: &Path, e: std::io::Error) -> Error {
    Error::Io { what: what.to_string(), path: path.to_path_buf(), source: Arc::new(e) }
}

// the app moves errors between threads and keeps copies
const _: fn() = || {
    fn send_sync_clone<T: Send + Sync + Clone + 'static>() {}
    send_sync_clone::<Error>();
};

/// How to get a Rerun viewer, in the errors that need one.
#[cfg(feature = "rerun")]
pub(crate) const INSTALL_HINT: &str = "install a viewer with `pip install rerun-sdk==0.36.3` or \
`cargo install rerun-cli --version 0.36.3 --locked`, or write a file with --save FILE.rrd";

/// The message of an error and its causes, as `: `-joined sentences (a cause whose text the
/// message already holds is left out): what the `pfclab` command prints after `error: `, and
/// the text of the Python module's exceptions.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string().trim_end().to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let t = c.to_string();
        let t = t.trim_end();
        if !s.contains(t) {
            s.push_str(": ");
            s.push_str(t);
        }
        cause = c.source();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    /// Every cause in the chain of `e`, outermost first.
    fn chain(e: &Error) -> Vec<String> {
        let mut out = Vec::new();
        let mut cause = e.source();
        while let Some(c) = cause {
            out.push(c.to_string());
            cause = c.source();
        }
        out
    }

    #[test]
    fn causes_are_kept_and_already_in_the_message() {
        let io = std::io::Error::from(std::io::ErrorKind::NotFound);
        let e = read_error("the atlas file", Path::new("a.jsonl"), io);
        assert_eq!(e.to_string(), "cannot read the atlas file a.jsonl: entity not found");
        assert!(matches!(&e, Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound));
        assert!(e.source().and_then(|c| c.downcast_ref::<Arc<std::io::Error>>()).is_some());
        let toml = toml::from_str::<toml::Table>("a = = 1").unwrap_err();
        let parse = Error::Parse { path: "x.toml".into(), source: toml.clone() };
        assert_eq!(parse.to_string(), format!("scenario x.toml: {toml}"));
        let design = Error::Design("PFC design: improper plant (deg M = 3 > deg D = 2)".into());
        let needs = Error::NeedsDesign { what: "the PFC design failed".into(), source: Box::new(design.clone()) };
        assert_eq!(needs.to_string(), format!("the PFC design failed: {design}"));
        for e in [e, parse, needs] {
            let causes = chain(&e);
            assert!(!causes.is_empty(), "{e}");
            // a printer of the causes (the CLI's `error:` line) adds nothing to the message
            assert!(causes.iter().all(|c| e.to_string().contains(c.trim_end())), "{e}: {causes:?}");
        }
    }

    #[test]
    fn a_missing_folder_says_the_hint_after_a_space() {
        let e = |hint: &str| Error::MissingFolder {
            what: "the CSV file".into(),
            path: "out/x/a.csv".into(),
            folder: "out/x".into(),
            hint: hint.into(),
        };
        assert_eq!(e("").to_string(), "cannot write the CSV file out/x/a.csv: the folder out/x does not exist");
        assert_eq!(
            e("(hint)").to_string(),
            "cannot write the CSV file out/x/a.csv: the folder out/x does not exist (hint)"
        );
    }
}
