//! `pfclab atlas`: a grid or sampled robustness study, or `merge` of the shards of one.

use super::common::{self, Overrides, SinkArgs};
use pfclab::atlas;
use pfclab::{Error, Result};
use std::path::{Path, PathBuf};

/// The arguments of `pfclab atlas`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    sub: Option<Sub>,
    #[command(flatten)]
    args: StudyArgs,
}

#[derive(clap::Subcommand)]
enum Sub {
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
struct StudyArgs {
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
    /// `{K}` and `{N}` in the name are replaced by the shard's numbers. The points finished so
    /// far are kept in OUT.journal while it runs (synced every second), removed at the end.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Finish the run that the journal of --out is from (killed, preempted, requeued):
    /// only the points that were in flight are computed again, and the file is the one an
    /// uninterrupted run writes. Without a journal, a complete --out of the same study is
    /// taken as it is; with neither, the run starts from the beginning.
    #[arg(long, requires = "out")]
    resume: bool,
    /// Write one CSV row per design and point.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// No progress on stderr (it is shown only when stderr is a terminal anyway).
    #[arg(long, short)]
    quiet: bool,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    ov: Overrides,
    #[command(flatten)]
    rec: SinkArgs,
}

/// Where the atlas file goes: written from the atlas, or from the journal that holds its
/// points (the journal is removed then).
enum Out<'a> {
    None,
    File(&'a Path),
    Journal(&'a Path, atlas::journal::Journal),
}

/// Writes the atlas and the CSV, then shows the view and records it.
fn outputs(a: &atlas::Atlas, out: Out<'_>, csv: Option<&Path>, view: &ViewArgs, rec: &SinkArgs) -> Result<()> {
    // the atlas and the CSV first: a view or a recording that cannot be made must not cost the
    // result (`pfclab atlas merge FILE --out … --view …` shows it again)
    let written = match out {
        Out::None => None,
        Out::File(p) => atlas::write(p, a).map(|()| p)?.into(),
        Out::Journal(p, j) => j.finish(p).map(|()| p)?.into(),
    };
    if let Some(p) = written {
        eprintln!("atlas written to {}", p.display());
    }
    if let Some(p) = csv {
        pfclab::fsio::write_atomic(p, atlas::csv(a).as_bytes(), "the atlas CSV file")?;
    }
    let v = atlas::View::parse(a, view.view.as_deref(), view.view_as.as_deref(), view.bins)?;
    #[cfg(feature = "rerun")]
    if let Some(s) = rec.sink()? {
        pfclab::record::atlas::record_atlas(&s, a, &v)?;
        common::written(&s);
    }
    #[cfg(not(feature = "rerun"))]
    let _ = rec; // refused before computing by `preflight` if any sink was given
    print!("{}", atlas::summary_with_view(a, &v));
    Ok(())
}

/// The output options of an atlas, checked before any point is computed: a build without
/// Rerun refuses `--save`/`--spawn`/`--connect`, two sinks at once are refused, and every
/// output file must go into an existing folder.
fn preflight(out: Option<&Path>, csv: Option<&Path>, rec: &SinkArgs) -> Result<()> {
    rec.check()?;
    for (what, p) in [("the atlas file", out), ("the atlas CSV file", csv), ("the recording", rec.save.as_deref())] {
        if let Some(p) = p {
            pfclab::fsio::require_folder(what, p, "(checked before computing)")?;
        }
    }
    Ok(())
}

/// The design of the study: a grid of 1 to [`atlas::MAX_AXES`] axes or a sampled design.
fn design(a: &StudyArgs, sc: &pfclab::scenario::Scenario) -> Result<(atlas::Sampling, Vec<atlas::Axis>)> {
    match &a.sample {
        None => {
            if a.grid.is_empty() || a.grid.len() > atlas::MAX_AXES {
                return Err(Error::Usage(format!(
                    "atlas: give 1 to {} --grid NAME=FROM:TO:COUNT axes (got {}), or a sampled design: --sample sobol:N|lhs:N --param NAME=FROM:TO …",
                    atlas::MAX_AXES,
                    a.grid.len()
                )));
            }
            Ok((atlas::Sampling::Grid, a.grid.iter().map(|g| atlas::Axis::parse(g, sc)).collect::<Result<Vec<_>>>()?))
        }
        Some(s) => {
            if a.param.is_empty() {
                return Err(Error::Usage(
                    "atlas --sample: give the ranges with --param NAME=FROM:TO (once per parameter)".into(),
                ));
            }
            Ok((
                atlas::Sampling::parse(s, a.seed)?,
                a.param.iter().map(|g| atlas::Axis::parse_range(g, sc)).collect::<Result<Vec<_>>>()?,
            ))
        }
    }
}

/// `--shard K/N` or `auto` (from this process's Slurm array variables).
fn shard(arg: Option<&str>) -> Result<Option<atlas::Shard>> {
    match arg.map(str::trim) {
        None => Ok(None),
        Some("auto") => atlas::Shard::from_slurm(|v| std::env::var(v).ok()).map(Some),
        Some(s) => atlas::Shard::parse(s).map(Some),
    }
}

/// Runs the study (or the merge), writes and shows it.
pub fn run(a: Args) -> Result<()> {
    use std::io::IsTerminal as _;
    if let Some(Sub::Merge { parts, out, csv, view, rec }) = a.sub {
        preflight(Some(&out), csv.as_deref(), &rec)?;
        let merged = atlas::merge_files(&parts, &out)?;
        eprintln!("atlas written to {}", out.display());
        return outputs(&merged, Out::None, csv.as_deref(), &view, &rec);
    }
    let a = a.args;
    let Some(path) = &a.scenario else {
        return Err(Error::Usage(
            "atlas: give a scenario, a name or a file (or `pfclab atlas merge PARTS… --out FILE`)".into(),
        ));
    };
    let mut sc = pfclab::scenario::bundled::resolve(path)?.0;
    a.ov.apply(&mut sc);
    sc.validate()?;
    let (sampling, axes) = design(&a, &sc)?;
    let shard = shard(a.shard.as_deref())?;
    let out = match (shard, &a.out) {
        (Some(_), None) => return Err(Error::Usage("atlas --shard: give --out PART.jsonl for the part".into())),
        (Some(s), Some(p)) => {
            Some(PathBuf::from(p.to_string_lossy().replace("{K}", &s.k.to_string()).replace("{N}", &s.n.to_string())))
        }
        (None, p) => p.clone(),
    };
    let compare = match &a.compare_ld {
        Some(p) => atlas::read_ld_file(p)?,
        None => vec![],
    };
    preflight(out.as_deref(), a.csv.as_deref(), &a.rec)?;
    let spec = atlas::AtlasSpec { sampling, axes, shard, compare, jobs: a.jobs };
    let total = atlas::check_design(&spec.sampling, &spec.axes)?;
    let owned = shard.map_or(total, |s| (0..total).filter(|&i| s.owns(i)).count());
    let show = !a.quiet && std::io::stderr().is_terminal();
    let journal = match &out {
        Some(p) => Some(atlas::journal::Journal::open(p, &atlas::empty_atlas(&sc, &spec)?, a.resume)?),
        None => None,
    };
    if let Some(j) = journal.as_ref().filter(|j| j.resumed() > 0) {
        eprintln!(
            "resuming: {} of {} points were finished ({})",
            j.resumed(),
            owned * (1 + spec.compare.len()),
            j.path().display()
        );
    }
    let progress = common::Progress::new(owned * (1 + spec.compare.len()));
    let tick = || {
        if show {
            progress.tick()
        }
    };
    let t = std::time::Instant::now();
    let at = match &journal {
        Some(j) => atlas::compute_journaled(&sc, &spec, &tick, j)?,
        None => atlas::compute_with_progress(&sc, &spec, &tick)?,
    };
    if show {
        eprintln!();
    }
    let wall = t.elapsed().as_secs_f64();
    let npts: usize = at.designs.iter().map(|d| d.points.len()).sum();
    let target = match (out.as_deref(), journal) {
        (Some(p), Some(j)) => Out::Journal(p, j),
        (Some(p), None) => Out::File(p),
        (None, _) => Out::None,
    };
    outputs(&at, target, a.csv.as_deref(), &a.view, &a.rec)?;
    // the size of the pool the points ran on (`--jobs`, else RAYON_NUM_THREADS, else one per core)
    let threads = a.jobs.unwrap_or_else(rayon::current_num_threads);
    println!(
        "{npts} points in {wall:.1} s on {threads} threads ({:.1} ms per point per thread)",
        wall * 1e3 * threads as f64 / npts.max(1) as f64
    );
    Ok(())
}
