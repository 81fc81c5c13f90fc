//! The journal of an atlas being computed (`pfclab atlas … --out FILE`): the finished points
//! go to `FILE.journal` as they come, so that a run killed at any moment (SIGKILL, a
//! preempted or requeued Slurm task, a power cut) loses only the points in flight, and the
//! same command with `--resume` computes only those.
//!
//! Format: line 1 `pfclab atlas journal 1`, lines 2 and 3 the header and shard lines of the
//! atlas file ([`super::io`]) verbatim, then one line per finished point: the CRC-32 of the
//! point line in 8 hex digits, a space, and the point line exactly as the atlas file holds
//! it. Lines are appended in batches, each followed by an fsync (at most
//! [`BATCH_SECONDS`] of work or [`BATCH_LINES`] points are lost at a crash).
//!
//! Reading it back, the header and shard lines must equal the ones this study would write
//! (else the journal belongs to another study: a named error); a damaged line at the end (a
//! write cut short) is dropped and its point computed again; a damaged line followed by
//! good ones cannot come from an interrupted append and is an error. The finished atlas file
//! is the header, the shard line and the point lines in (design, index) order, the journal's
//! verbatim: byte for byte what an uninterrupted run writes. The journal is removed once the
//! file is written.

use super::io::{check_point_line, head_lines_of, parse_head, ParsedHead};
use super::{Atlas, Point};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// The first line of a journal.
const MARKER: &str = "pfclab atlas journal 1";
/// The pending points are written and synced at least this often \[s\]…
pub const BATCH_SECONDS: f64 = 1.0;
/// … or when this many are pending.
pub const BATCH_LINES: usize = 256;

/// The journal of the study that will be written to `out`.
pub fn path_for(out: &Path) -> PathBuf {
    let mut name = out.file_name().map(|s| s.to_os_string()).unwrap_or_else(|| "atlas".into());
    name.push(".journal");
    out.with_file_name(name)
}

fn journal_err(path: &Path, reason: impl Into<String>) -> Error {
    Error::AtlasJournal { path: path.to_path_buf(), reason: reason.into() }
}

fn write_err(path: &Path, e: std::io::Error) -> Error {
    crate::fsio::write_error("the atlas journal", path, e)
}

/// `crc line`.
fn journal_line(line: &str) -> String {
    format!("{:08x} {line}", crc32fast::hash(line.as_bytes()))
}

/// The point line of a journal line, if its checksum is right.
fn point_line(jl: &str) -> Option<&str> {
    let (crc, line) = jl.split_once(' ')?;
    (crc.len() == 8 && u32::from_str_radix(crc, 16).ok()? == crc32fast::hash(line.as_bytes())).then_some(line)
}

struct Writer {
    file: std::fs::File,
    pending: String,
    count: usize,
    last_sync: Instant,
}

/// An open journal: the points finished so far (by earlier runs and this one) and the file
/// the new ones are appended to.
pub struct Journal {
    path: PathBuf,
    /// The header and shard lines, each with its newline.
    head: String,
    /// Point lines verbatim, by (design, index).
    lines: Mutex<BTreeMap<(usize, usize), String>>,
    /// The points an earlier run finished.
    earlier: BTreeMap<(usize, usize), Point>,
    writer: Mutex<Writer>,
}

impl Journal {
    /// Opens the journal of the study `empty` (the atlas without points: its header and shard
    /// line) that goes to `out`. Without `resume`, an existing journal is an error (an
    /// interrupted run left it). With `resume`, the journal's finished points are taken, or,
    /// if there is none, those of a complete `out` of the same study.
    pub fn open(out: &Path, empty: &Atlas, resume: bool) -> Result<Journal> {
        let path = path_for(out);
        let head = head_lines_of(empty)?;
        let mut finished: BTreeMap<(usize, usize), (String, Point)> = BTreeMap::new();
        if path.exists() {
            if !resume {
                return Err(journal_err(
                    &path,
                    format!(
                        "an interrupted run of a study to {} left it: add --resume to finish that run, or remove the journal to start again",
                        out.display()
                    ),
                ));
            }
            finished = read_journal(&path, &head, &parse_head(&path, &head)?)?;
        } else if resume && out.exists() {
            finished = read_finished_file(out, &head, &parse_head(out, &head)?)?;
        }
        // the journal anew: the header and the good lines (a damaged tail is gone), synced
        let mut text = format!("{MARKER}\n{head}");
        for (l, _) in finished.values() {
            text += &journal_line(l);
            text.push('\n');
        }
        crate::fsio::write_atomic(&path, text.as_bytes(), "the atlas journal")?;
        let file = std::fs::OpenOptions::new().append(true).open(&path).map_err(|e| write_err(&path, e))?;
        let (lines, earlier) = finished.into_iter().map(|(k, (l, p))| ((k, l), (k, p))).unzip();
        Ok(Journal {
            path,
            head,
            lines: Mutex::new(lines),
            earlier,
            writer: Mutex::new(Writer { file, pending: String::new(), count: 0, last_sync: Instant::now() }),
        })
    }

    /// The journal's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How many points earlier runs finished.
    pub fn resumed(&self) -> usize {
        self.earlier.len()
    }

    /// The point `index` of design `design` if an earlier run finished it.
    pub fn finished(&self, design: usize, index: usize) -> Option<Point> {
        self.earlier.get(&(design, index)).cloned()
    }

    /// Records a point just computed (written with the next batch).
    pub fn record(&self, design: usize, p: &Point) -> Result<()> {
        let line = super::io::point_line_json(design, p)?;
        let mut w = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        w.pending += &journal_line(&line);
        w.pending.push('\n');
        w.count += 1;
        self.lines.lock().unwrap_or_else(|e| e.into_inner()).insert((design, p.index), line);
        if w.count >= BATCH_LINES || w.last_sync.elapsed().as_secs_f64() >= BATCH_SECONDS {
            flush(&self.path, &mut w)?;
        }
        Ok(())
    }

    /// Writes the pending points and syncs them now.
    pub fn sync(&self) -> Result<()> {
        flush(&self.path, &mut self.writer.lock().unwrap_or_else(|e| e.into_inner()))
    }

    /// Writes the finished atlas to `out` (atomically: complete or not at all) from the
    /// journal's lines, and removes the journal.
    pub fn finish(self, out: &Path) -> Result<()> {
        let mut w = self.writer.into_inner().unwrap_or_else(|e| e.into_inner());
        flush(&self.path, &mut w)?;
        let lines = self.lines.into_inner().unwrap_or_else(|e| e.into_inner());
        let mut text = self.head;
        for l in lines.values() {
            text += l;
            text.push('\n');
        }
        crate::fsio::write_atomic(out, text.as_bytes(), "the atlas file").map_err(|e| {
            journal_err(
                &self.path,
                format!(
                    "{e}; the finished points stay in the journal: run the same command with --resume once {} can be written",
                    out.display()
                ),
            )
        })?;
        drop(w);
        std::fs::remove_file(&self.path).map_err(|e| write_err(&self.path, e))
    }
}

/// Appends the pending lines and syncs them to the disk.
fn flush(path: &Path, w: &mut Writer) -> Result<()> {
    if !w.pending.is_empty() {
        let pending = std::mem::take(&mut w.pending);
        w.file.write_all(pending.as_bytes()).map_err(|e| write_err(path, e))?;
        w.file.sync_data().map_err(|e| write_err(path, e))?;
    }
    w.count = 0;
    w.last_sync = Instant::now();
    Ok(())
}

/// The finished points of a journal of the study with header and shard lines `head`.
fn read_journal(path: &Path, head: &str, parsed: &ParsedHead) -> Result<BTreeMap<(usize, usize), (String, Point)>> {
    let bytes = std::fs::read(path).map_err(|e| crate::error::read_error("the atlas journal", path, e))?;
    // a write cut short may leave any bytes at the end: decode line by line
    let text = String::from_utf8_lossy(&bytes);
    let mut it = text.split_inclusive('\n');
    if it.next().map(str::trim_end) != Some(MARKER) {
        return Err(journal_err(path, "not an atlas journal (its first line is not `pfclab atlas journal 1`)"));
    }
    let file_head: String = it.by_ref().take(2).collect();
    if file_head != head {
        return Err(journal_err(
            path,
            "it was written for another study (scenario, design, axes, L_d list or shard) than this command's: \
             remove it, or give another --out",
        ));
    }
    let mut out = BTreeMap::new();
    let mut damaged: Option<usize> = None;
    for (i, raw) in it.enumerate() {
        let ln = i + 4;
        let good = raw
            .strip_suffix('\n')
            .and_then(point_line)
            .and_then(|l| check_point_line(path, ln, parsed, l).ok().map(|(k, p)| (k, l.to_string(), p)));
        match (good, damaged) {
            (Some(_), Some(bad)) => {
                return Err(journal_err(
                    path,
                    format!("line {bad} is damaged and good lines follow it: not a journal that pfclab appended to"),
                ))
            }
            (Some((k, l, p)), None) => {
                out.insert(k, (l, p));
            }
            (None, _) => damaged = damaged.or(Some(ln)),
        }
    }
    if let Some(bad) = damaged {
        tracing::info!(target: "pfclab::atlas", "{}: the last lines from {bad} on were cut short and are computed again", path.display());
    }
    Ok(out)
}

/// The points of a finished atlas file of the same study (a run that completed before it was
/// asked to resume, e.g. a requeued task that had finished).
fn read_finished_file(
    out: &Path,
    head: &str,
    parsed: &ParsedHead,
) -> Result<BTreeMap<(usize, usize), (String, Point)>> {
    let text = std::fs::read_to_string(out).map_err(|e| crate::error::read_error("the atlas file", out, e))?;
    let mut lines = text.split_inclusive('\n');
    let file_head: String = lines.by_ref().take(2).collect();
    if file_head != head {
        return Err(journal_err(
            out,
            "--resume: this atlas file holds another study (scenario, design, axes, L_d list or shard) than this command's",
        ));
    }
    let mut finished = BTreeMap::new();
    for (i, l) in lines.enumerate() {
        let l = l.trim_end_matches('\n');
        if l.is_empty() {
            continue;
        }
        let (k, p) = check_point_line(out, i + 3, parsed, l)?;
        finished.insert(k, (l.to_string(), p));
    }
    Ok(finished)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atlas::{self, AtlasSpec, Axis};
    use crate::scenario::Scenario;

    fn study(grid: &str) -> (Scenario, AtlasSpec) {
        let mut sc = Scenario::paper();
        (sc.sim.rtol, sc.sim.atol, sc.sim.t_end, sc.plant.n) = (1e-3, 1e-4, 2.0, 20);
        let spec = AtlasSpec::grid(vec![Axis::parse(grid, &sc).unwrap()]);
        (sc, spec)
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("pfclab-journal-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_cut_journal_resumes_to_the_file_of_an_uninterrupted_run() {
        let (sc, spec) = study("J2=0.8:1.2:4");
        let whole = atlas::compute(&sc, &spec).unwrap();
        let d = scratch("cut");
        let out = d.join("a.jsonl");
        let empty = atlas::empty_atlas(&sc, &spec).unwrap();
        let j = Journal::open(&out, &empty, false).unwrap();
        for p in &whole.designs[0].points[..2] {
            j.record(0, p).unwrap();
        }
        j.sync().unwrap();
        drop(j); // killed: no finish
                 // a write cut short at the end
        let mut f = std::fs::OpenOptions::new().append(true).open(path_for(&out)).unwrap();
        f.write_all(b"0123abcd {\"design\":0,\"point\":{\"ind").unwrap();
        drop(f);
        let j = Journal::open(&out, &empty, true).unwrap();
        assert_eq!(j.resumed(), 2);
        let again = atlas::compute_journaled(&sc, &spec, &|| {}, &j).unwrap();
        assert_eq!(atlas::to_jsonl(&again).unwrap(), atlas::to_jsonl(&whole).unwrap());
        j.finish(&out).unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), atlas::to_jsonl(&whole).unwrap());
        assert!(!path_for(&out).exists());
        // --resume of a finished file: nothing to compute, the same file
        let j = Journal::open(&out, &empty, true).unwrap();
        assert_eq!(j.resumed(), 4);
        atlas::compute_journaled(&sc, &spec, &|| {}, &j).unwrap();
        j.finish(&out).unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), atlas::to_jsonl(&whole).unwrap());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn journals_that_cannot_be_resumed_are_named_errors() {
        let (sc, spec) = study("J2=0.8:1.2:3");
        let whole = atlas::compute(&sc, &spec).unwrap();
        let d = scratch("refuse");
        let out = d.join("a.jsonl");
        let empty = atlas::empty_atlas(&sc, &spec).unwrap();
        let j = Journal::open(&out, &empty, false).unwrap();
        for p in &whole.designs[0].points {
            j.record(0, p).unwrap();
        }
        j.sync().unwrap();
        drop(j);
        let msg = |r: Result<Journal>| r.err().map(|e| e.to_string()).unwrap_or_default();
        // an interrupted run's journal, without --resume
        assert!(msg(Journal::open(&out, &empty, false)).contains("add --resume"));
        // the journal of another study (another grid)
        let (sc2, spec2) = study("J2=0.7:1.3:3");
        let other = atlas::empty_atlas(&sc2, &spec2).unwrap();
        assert!(msg(Journal::open(&out, &other, true)).contains("another study"));
        // a damaged line that good lines follow
        let jp = path_for(&out);
        let text = std::fs::read_to_string(&jp).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        lines[3] = lines[3].replacen("\"index\":0", "\"index\":9", 1);
        std::fs::write(&jp, lines.join("\n") + "\n").unwrap();
        let e = msg(Journal::open(&out, &empty, true));
        assert!(e.contains("line 4 is damaged and good lines follow"), "{e}");
        // not a journal
        std::fs::write(&jp, "{}\n").unwrap();
        assert!(msg(Journal::open(&out, &empty, true)).contains("not an atlas journal"));
        let _ = std::fs::remove_dir_all(&d);
    }
}
