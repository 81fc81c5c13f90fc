//! `pfclab bench --report`: runs a fixed set of `pfclab` commands (each a subprocess of the
//! running binary), and writes their output as one Markdown report with the date, the commit,
//! the machine (cores, CPU model, OS), and, for each row, the exact command, its wall time and
//! its CPU time. The guide's figures on speed point to this report, so every figure in it can
//! be made again with the command printed beside it.

use pfclab::error::{Error, Result};
use std::fmt::Write;
use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::time::Instant;

/// One row of the report: a title, the environment the command runs with, and its arguments.
struct Row {
    title: &'static str,
    /// What the row measures, one sentence.
    what: &'static str,
    env: &'static [(&'static str, &'static str)],
    args: &'static [&'static str],
    /// Points computed by the command (atlas rows), for the CPU time per point.
    points: Option<usize>,
}

/// One core for the rows that state a per-core figure.
const ONE_CORE: &[(&str, &str)] = &[("RAYON_NUM_THREADS", "1")];

/// The rows, in the order of the report. Each is a command a user can run as printed.
const ROWS: &[Row] = &[
    Row {
        title: "Analysis at several n",
        what: "median wall time of `pfclab analyze`'s analysis and of each stage (core, full-order ASPR, sweep, the root loci with their thresholds, the runs' frequency-response margins) on the paper's design, one core",
        env: ONE_CORE,
        args: &["bench", "--n", "100,400,2000", "--reps", "5"],
        points: None,
    },
    Row {
        title: "pfclab analyze at n = 400",
        what: "the whole command, the report included, one core",
        env: ONE_CORE,
        args: &["analyze", "--n", "400"],
        points: None,
    },
    Row {
        title: "pfclab analyze at n = 2000",
        what: "the whole command, the report included, one core",
        env: ONE_CORE,
        args: &["analyze", "--n", "2000"],
        points: None,
    },
    Row {
        title: "Simulation of scenario 1 (60 s) at several n",
        what: "wall time, steps and right-hand-side evaluations of the closed-loop simulation, one core",
        env: ONE_CORE,
        args: &["bench", "--sim", "scenario1-tracking", "--n", "50,100,200,400", "--reps", "3"],
        points: None,
    },
    Row {
        title: "Simulation of scenario 1 over 400 s",
        what: "the long run that shows spillover, one core",
        env: ONE_CORE,
        args: &["bench", "--sim", "scenario1-long", "--n", "100", "--reps", "3"],
        points: None,
    },
    Row {
        title: "Integration methods against a tight reference",
        what: "the modal integrator and Rodas4 on scenario 1: steps, evaluations, wall time and the largest error of φ̇₀ and φ̇_L",
        env: ONE_CORE,
        args: &["bench", "--methods", "scenario1-tracking", "--n", "100", "--reps", "1"],
        points: None,
    },
    Row {
        title: "The app: slider move to drawn plots (headless)",
        what: "a k_fr slider change → the analysis views and the time responses laid out, in a headless egui context",
        env: &[],
        args: &["bench", "--gui", "scenario1-tracking", "--n", "100", "--reps", "20"],
        points: None,
    },
    Row {
        title: "Recordings of every bundled scenario",
        what: "`pfclab record --all`: the analysis and the run of each scenario, written as Rerun recordings and read back",
        env: &[],
        args: &["record", "--all", "--out", "out/bench-recordings"],
        points: None,
    },
    Row {
        title: "Atlas pilot for sizing a study",
        what: "64 Sobol points over five plant parameters of scenario 1 at the scenario's tolerances, one worker: the CPU time per point is what sizes a Slurm array",
        env: ONE_CORE,
        args: &[
            "atlas", "scenario1-tracking", "--sample", "sobol:64", "--seed", "1",
            "--param", "tau_st=0.5:1.5", "--param", "tau_co=0.5:1.5", "--param", "beta=0.5:1.5",
            "--param", "J1=0.5:1.5", "--param", "J2=0.5:1.5", "--jobs", "1", "--quiet",
            "--out", "out/bench-pilot.jsonl",
        ],
        points: Some(64),
    },
    Row {
        title: "The 41 × 41 atlas of scenario 1 over the paper's box",
        what: "1681 points, all cores of the machine, the scenario's tolerances",
        env: &[],
        args: &[
            "atlas", "scenario1-tracking", "--grid", "tau_st=0.5:1.5:41", "--grid", "J2=0.5:1.5:41",
            "--quiet", "--out", "out/bench-atlas41.jsonl",
        ],
        points: Some(1681),
    },
];

/// CPU time (user + system) of all finished children of this process [s].
#[cfg(unix)]
fn children_cpu_s() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) } != 0 {
        return f64::NAN;
    }
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

#[cfg(not(unix))]
fn children_cpu_s() -> f64 {
    f64::NAN
}

/// The machine, as one Markdown list.
fn machine() -> String {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0);
    // the first line of a system file that starts with `key`, read by `value`
    let line = |path: &str, key: &str, value: &dyn Fn(&str) -> Option<String>| {
        std::fs::read_to_string(path).ok().and_then(|s| s.lines().find(|l| l.starts_with(key)).and_then(value))
    };
    let cpu = line("/proc/cpuinfo", "model name", &|l| l.split_once(':').map(|(_, v)| v.trim().to_string()))
        .unwrap_or_else(|| "unknown".into());
    let mem = line("/proc/meminfo", "MemTotal", &|l| {
        let kb = l.split_whitespace().nth(1)?.parse::<f64>().ok()?;
        Some(format!("{:.1} GiB", kb / 1048576.0))
    })
    .unwrap_or_else(|| "unknown".into());
    let os =
        line("/etc/os-release", "PRETTY_NAME=", &|l| Some(l["PRETTY_NAME=".len()..].trim_matches('"').to_string()))
            .unwrap_or_else(|| std::env::consts::OS.into());
    format!(
        "- cores: {cores} (available to this process)\n- CPU: {cpu}\n- memory: {mem}\n- OS: {os} ({})\n",
        std::env::consts::ARCH
    )
}

/// The commit the binary was run from (`git` in the working directory), with `-dirty` when
/// tracked files differ from it.
fn commit() -> String {
    let run = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "HEAD"]) {
        Some(h) => {
            let dirty = run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            format!("{h}{}", if dirty { "-dirty" } else { "" })
        }
        None => "unknown (not a git checkout)".into(),
    }
}

/// Today's date and time in UTC, from the system clock (`YYYY-MM-DD HH:MM UTC`).
fn utc_now() -> String {
    let secs =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // civil date from days since 1970-01-01 (H. Hinnant's algorithm)
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rem / 3600, (rem % 3600) / 60)
}

/// The command of a row as a user types it.
fn shown(row: &Row) -> String {
    let mut s = String::new();
    for (k, v) in row.env {
        let _ = write!(s, "{k}={v} ");
    }
    s.push_str("pfclab");
    for a in row.args {
        s.push(' ');
        s.push_str(a);
    }
    s
}

/// Runs every row with the binary `exe` and writes the report to `path` (atomically: the file
/// is either the complete new report or the old one). `only`: run just the rows whose title
/// contains this text (case-insensitive). Progress goes to stderr.
pub fn write_report(exe: &Path, path: &Path, only: Option<&str>) -> Result<()> {
    // the app's row needs the `gui` feature; a build without it leaves the row out
    let rows: Vec<&Row> = ROWS
        .iter()
        .filter(|r| cfg!(feature = "gui") || !r.args.contains(&"--gui"))
        .filter(|r| only.is_none_or(|o| r.title.to_lowercase().contains(&o.to_lowercase())))
        .collect();
    if rows.is_empty() {
        let titles: Vec<&str> = ROWS.iter().map(|r| r.title).collect();
        return Err(Error::Usage(format!(
            "bench --report --only: no row matches; the rows are: {}",
            titles.join("; ")
        )));
    }
    pfclab::fsio::require_folder(
        "the benchmark report",
        path,
        "(run from the repository root, or give --report FILE.md)",
    )?;
    std::fs::create_dir_all("out").map_err(|e| pfclab::fsio::write_error("folder", Path::new("out"), e))?;
    let mut md = String::new();
    let _ = writeln!(md, "# pfclab benchmark report\n");
    let _ = writeln!(md, "Generated by `pfclab bench --report` (do not edit by hand: run it again).\n");
    let _ = writeln!(md, "- date: {}", utc_now());
    let _ = writeln!(md, "- commit: {}", commit());
    let _ = writeln!(
        md,
        "- pfclab: {} ({})",
        env!("CARGO_PKG_VERSION"),
        if cfg!(debug_assertions) { "debug build" } else { "release build" }
    );
    md.push_str(&machine());
    let _ = writeln!(
        md,
        "\nEach row gives the command that produced it; wall and CPU time are those of the whole command."
    );
    let _ =
        writeln!(md, "`RAYON_NUM_THREADS=1` rows use one core. Other processes on the machine affect wall times.\n");
    for row in rows {
        eprintln!("bench --report: {}", shown(row));
        let cpu0 = children_cpu_s();
        let t = Instant::now();
        let mut cmd = Command::new(exe);
        cmd.args(row.args);
        // a row runs with exactly the environment it shows
        cmd.env_remove("RAYON_NUM_THREADS");
        for (k, v) in row.env {
            cmd.env(k, v);
        }
        let out = cmd.output().map_err(|e| Error::Process {
            what: format!("bench --report: cannot run {}", exe.display()),
            source: Arc::new(e),
        })?;
        let wall = t.elapsed().as_secs_f64();
        let cpu = children_cpu_s() - cpu0;
        let text = String::from_utf8_lossy(&out.stdout);
        if !out.status.success() {
            return Err(Error::CommandFailed {
                command: shown(row),
                stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
            });
        }
        let _ = writeln!(md, "## {}\n\n{}.\n\n```sh\n{}\n```\n", row.title, row.what, shown(row));
        let _ = write!(md, "wall time {wall:.1} s, CPU time {cpu:.1} s");
        if let Some(p) = row.points {
            let _ = write!(
                md,
                ", {p} points: {:.3} CPU s per point ({:.1} points per CPU second)",
                cpu / p as f64,
                p as f64 / cpu
            );
        }
        let _ = writeln!(md, "\n\n```text\n{}\n```\n", text.trim_end());
    }
    pfclab::fsio::write_atomic(path, md.as_bytes(), "benchmark report")
}
