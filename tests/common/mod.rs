//! What the integration tests share: the pfclab binary run as a user runs it ([`Pfclab`]),
//! the bundled scenarios, scratch folders and bounded waits. Every test file includes this
//! module and uses a part of it.
#![allow(dead_code)]

#[cfg(feature = "gui")]
pub mod gui;

use pfclab::scenario::Scenario;
use pfclab::sim::CaseResult;
use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The repository: where the CLI tests run pfclab, and the parent of `scenarios/`.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The pfclab binary of this build.
pub const BIN: &str = env!("CARGO_BIN_EXE_pfclab");

/// The variables of a Slurm job array that `--shard auto` reads; cleared for every run, so a
/// test run inside a Slurm job sees only what the test sets.
const SLURM: [&str; 4] =
    ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX"];

/// A short run: scenario 1 for half a second on a shaft of ten intervals.
pub const SHORT_RUN: &str = "run scenarios/scenario1-tracking.toml --t-end 0.5 --n 10";

/// A 2 × 1 atlas of the paper's design at loose tolerances (the caller adds `--t-end`).
pub const SMALL_ATLAS: &str =
    "atlas scenarios/paper.toml --grid J2=0.9:1.1:2 --grid tau_st=1:1:1 --rtol 1e-3 --atol 1e-4";

/// `pfclab ARGS`, run in the repository unless [`Pfclab::dir`] says otherwise:
/// `Pfclab::new(["run", "paper"]).env("PATH", "/x").dir(d).run()`.
pub struct Pfclab {
    args: Vec<OsString>,
    dir: PathBuf,
    env: Vec<(OsString, OsString)>,
    file_blocks: Option<u32>,
}

impl Pfclab {
    /// `pfclab` with `args`.
    pub fn new<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> Self {
        Self { args: Vec::new(), dir: PathBuf::from(ROOT), env: Vec::new(), file_blocks: None }.args(args)
    }

    /// `pfclab` with the words of `line` (split at white space, no quoting) as its arguments.
    pub fn line(line: &str) -> Self {
        Self::new(line.split_whitespace())
    }

    /// The words of `line` (split at white space, no quoting) as more arguments.
    pub fn words(self, line: &str) -> Self {
        self.args(line.split_whitespace())
    }

    /// More arguments after those given so far.
    pub fn args<S: AsRef<OsStr>>(mut self, more: impl IntoIterator<Item = S>) -> Self {
        self.args.extend(more.into_iter().map(|a| a.as_ref().to_os_string()));
        self
    }

    /// One more argument (a path, say).
    pub fn arg(self, a: impl AsRef<OsStr>) -> Self {
        self.args([a])
    }

    /// An environment variable of the run (on top of the test's environment).
    pub fn env(mut self, key: &str, value: impl AsRef<OsStr>) -> Self {
        self.env.push((key.into(), value.as_ref().to_os_string()));
        self
    }

    /// The working folder of the run.
    pub fn dir(mut self, dir: impl AsRef<Path>) -> Self {
        self.dir = dir.as_ref().to_path_buf();
        self
    }

    /// Runs pfclab under `ulimit -f BLOCKS` of `sh` (512-byte blocks in a POSIX sh such as
    /// dash, 1024-byte ones in bash), with SIGXFSZ ignored: a write that would make a file
    /// larger than that fails with EFBIG ("File too large"), as a write to a full disk fails.
    pub fn file_size_limit(mut self, blocks: u32) -> Self {
        self.file_blocks = Some(blocks);
        self
    }

    /// The command that runs pfclab as set up (through `sh` for a file-size limit).
    fn command(&self) -> Command {
        let mut c = match self.file_blocks {
            None => Command::new(BIN),
            Some(n) => {
                let mut c = Command::new("sh");
                c.arg("-c").arg(format!("trap '' XFSZ; ulimit -f {n}; exec \"$0\" \"$@\"")).arg(BIN);
                c
            }
        };
        c.args(&self.args).current_dir(&self.dir);
        c.env_remove("RUST_LOG");
        for v in SLURM {
            c.env_remove(v);
        }
        c.envs(self.env.iter().map(|(k, v)| (k, v)));
        c
    }

    /// Starts pfclab (its output discarded) and returns at once: for a test that stops it.
    pub fn spawn(self) -> std::process::Child {
        use std::process::Stdio;
        self.command()
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start pfclab: {e}"))
    }

    /// Runs pfclab to its end; what it returned and printed.
    pub fn run(self) -> Output {
        self.command().output().unwrap_or_else(|e| panic!("cannot start pfclab: {e}"))
    }

    /// The standard output of a run that must succeed.
    #[track_caller]
    pub fn ok(self) -> String {
        succeeded(&self.run())
    }

    /// The standard output of a run that must succeed, as JSON.
    #[track_caller]
    pub fn json(self) -> serde_json::Value {
        let out = self.run();
        succeeded(&out);
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(&out)))
    }

    /// The standard error of a run that must fail, without a panic, saying each of `needles`.
    #[track_caller]
    pub fn fails(self, needles: &[&str]) -> String {
        failed_with(&self.run(), needles)
    }
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts that the run succeeded (else fails with its standard error); its standard output.
#[track_caller]
pub fn succeeded(o: &Output) -> String {
    assert!(o.status.success(), "{}", stderr(o));
    stdout(o)
}

/// Asserts that the run failed, did not panic and said each of `needles` on its standard
/// error; that standard error.
#[track_caller]
pub fn failed_with(o: &Output, needles: &[&str]) -> String {
    let e = stderr(o);
    assert!(!o.status.success(), "should fail: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "'{n}' missing in: {e}");
    }
    e
}

/// `scenarios/NAME` of the repository.
pub fn scenario_path(name: &str) -> PathBuf {
    Path::new(ROOT).join("scenarios").join(name)
}

/// The scenario file `scenarios/NAME` of the repository.
pub fn scenario(name: &str) -> Scenario {
    Scenario::from_file(&scenario_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The first case of a scenario's run.
pub fn run1(sc: &Scenario) -> CaseResult {
    pfclab::sim::run_scenario(sc).unwrap().remove(0)
}

/// The repository's scenario files: (stem, text), sorted.
pub fn repo_scenarios() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(Path::new(ROOT).join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| (p.file_stem().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&p).unwrap()))
        .collect();
    v.sort();
    v
}

/// A fresh, empty folder `pfclab-<test file>-<tag>-<pid>` in the system's temporary
/// folder, removed with what it holds when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    /// The folder for `tag` (unique among the tests of one file), emptied if it was there.
    pub fn new(tag: &str) -> Self {
        let d = std::env::temp_dir().join(format!("pfclab-{}-{tag}-{}", env!("CARGO_CRATE_NAME"), std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        Self(d)
    }

    /// `NAME` in the folder, as the text of a command-line argument.
    pub fn file(&self, name: &str) -> String {
        self.0.join(name).display().to_string()
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<OsStr> for TempDir {
    fn as_ref(&self) -> &OsStr {
        self.0.as_os_str()
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The names in folder `d`, sorted.
pub fn entries(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The files below folder `d` (in it and in its subfolders), as paths relative to `d`, sorted.
pub fn files_below(d: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut todo = vec![d.to_path_buf()];
    while let Some(dir) = todo.pop() {
        for e in std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()) {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.push(p.strip_prefix(d).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

/// Calls `step` until it returns true, a few milliseconds apart; fails with "no result within
/// LIMIT: WHAT" when `limit` passes first. A bound on a wait for a worker, not a measure of
/// its speed.
#[track_caller]
pub fn wait_until(what: &str, limit: Duration, mut step: impl FnMut() -> bool) {
    let t = Instant::now();
    while !step() {
        assert!(t.elapsed() < limit, "no result within {limit:?}: {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The result of `f`, run on a thread of its own; fails with "no result within LIMIT: WHAT"
/// when it has not returned by then (a computation that never returns fails the test
/// instead of hanging it).
pub fn within<T: Send + 'static>(what: &str, limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)));
    });
    match rx.recv_timeout(limit) {
        Ok(Ok(v)) => v,
        Ok(Err(panic)) => std::panic::resume_unwind(panic),
        Err(_) => panic!("no result within {limit:?}: {what}"),
    }
}
