//! The atlas file (JSON Lines), reading it back and merging shards.
//!
//! Format (so that a merge never re-formats a number and an atlas can be streamed): line 1
//! the header (scenario, sampling, axes, designs without points), line 2 `{"shard": …}`,
//! then one `{"design": d, "point": {…}}` per line, ordered by (design, index). A merge checks
//! that the headers are byte-identical and copies the point lines verbatim, so the merged
//! file equals the unsharded one bit for bit, whatever the float formatting of the pfclab
//! version that wrote the parts. (Numbers are read back exactly: serde_json's
//! `float_roundtrip` parser.)

use super::spec::{check_design, grid_indices};
use super::{Atlas, Axis, DesignAtlas, LdChoice, Point, Sampling, Shard};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    scenario: String,
    sampling: Sampling,
    axes: Vec<Axis>,
    total_points: usize,
    scenario_toml: String,
    designs: Vec<LdChoice>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShardLine {
    shard: Option<Shard>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PointLine<P> {
    design: usize,
    point: P,
}

fn json<T: Serialize>(v: &T) -> Result<String> {
    serde_json::to_string(v).map_err(|e| Error::Serialize { what: "the atlas".into(), source: Arc::new(e) })
}

/// The header and shard lines of an atlas file (each with its newline): what the study is,
/// without its points.
pub(crate) fn head_lines_of(a: &Atlas) -> Result<String> {
    let header = Header {
        scenario: a.scenario.clone(),
        sampling: a.sampling,
        axes: a.axes.clone(),
        total_points: a.total_points,
        scenario_toml: a.scenario_toml.clone(),
        designs: a.designs.iter().map(|d| LdChoice { name: d.name.clone(), factors: d.ld_factors.clone() }).collect(),
    };
    Ok(json(&header)? + "\n" + &json(&ShardLine { shard: a.shard })? + "\n")
}

/// The line of point `p` of design `design` (without its newline).
pub(crate) fn point_line_json(design: usize, p: &Point) -> Result<String> {
    json(&PointLine { design, point: p })
}

/// The atlas as JSON Lines text (the same content always gives the same bytes).
pub fn to_jsonl(a: &Atlas) -> Result<String> {
    let mut out = head_lines_of(a)?;
    for (k, d) in a.designs.iter().enumerate() {
        for p in &d.points {
            out += &point_line_json(k, p)?;
            out.push('\n');
        }
    }
    Ok(out)
}

/// The header of an atlas file, parsed and checked, for checking point lines against it.
pub(crate) struct ParsedHead(Header);

/// Parses the header and shard lines `head` ([`head_lines_of`]) of `path`.
pub(crate) fn parse_head(path: &Path, head: &str) -> Result<ParsedHead> {
    let mut it = lines(head);
    Ok(ParsedHead(self::head(path, &mut it)?.0))
}

/// Parses and checks point line `line` (line number `ln` of `path`) against the header:
/// ((design, index), point).
pub(crate) fn check_point_line(path: &Path, ln: usize, h: &ParsedHead, line: &str) -> Result<((usize, usize), Point)> {
    let pl: PointLine<Point> = serde_json::from_str(line).map_err(|e| parse_err(path, ln, e))?;
    check_point(path, ln, &h.0, pl.design, &pl.point)?;
    Ok(((pl.design, pl.point.index), pl.point))
}

fn parse_err(path: &Path, line: usize, e: serde_json::Error) -> Error {
    Error::AtlasSyntax { path: path.to_path_buf(), line, source: Arc::new(e) }
}

fn line_err(path: &Path, line: usize, reason: String) -> Error {
    Error::AtlasLine { path: path.to_path_buf(), line, reason }
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| crate::error::read_error("the atlas file", path, e))
}

/// Checks a header read from a file: a valid design, its point count, a design list.
fn check_header(path: &Path, h: &Header) -> Result<()> {
    let bad = |reason: String| Error::AtlasHeader { path: path.to_path_buf(), reason };
    let total = check_design(&h.sampling, &h.axes)
        .map_err(|e| Error::AtlasDesign { path: path.to_path_buf(), source: Box::new(e) })?;
    if h.total_points != total {
        return Err(bad(format!("{} points for a design of {total}", h.total_points)));
    }
    if h.designs.is_empty() {
        return Err(bad("no design".into()));
    }
    Ok(())
}

/// Checks a point against the header: its design exists, its index is in the design, it has
/// one factor and value per axis, and (grid) its grid indices fit the axes and the index.
fn check_point(path: &Path, line: usize, h: &Header, design: usize, p: &Point) -> Result<()> {
    // the file's `stable` column is a copy of the verdict: a line where they disagree is not
    // one pfclab wrote
    if let Some(s) = p.sim.as_ref().filter(|s| s.stable != s.verdict.is_stable()) {
        return Err(line_err(
            path,
            line,
            format!("point {}: stable = {} contradicts verdict = {}", p.index, s.stable, s.verdict),
        ));
    }
    let d = h.axes.len();
    let fits_grid = match h.sampling {
        Sampling::Grid => {
            let counts: Vec<usize> = h.axes.iter().map(|a| a.count.unwrap_or(1)).collect();
            p.grid.len() == d && p.grid == grid_indices(&counts, p.index)
        }
        _ => p.grid.is_empty(),
    };
    // (a grid's last factor from + (to − from) may round 1 ulp past `to`)
    let tol = |x: f64| 1e-9 * x.abs();
    let in_box = p
        .factors
        .iter()
        .zip(&h.axes)
        .all(|(f, a)| f.is_finite() && *f >= a.from - tol(a.from) && *f <= a.to + tol(a.to));
    if design < h.designs.len()
        && p.index < h.total_points
        && p.factors.len() == d
        && p.values.len() == d
        && fits_grid
        && in_box
    {
        Ok(())
    } else {
        Err(line_err(
            path,
            line,
            format!(
                "point {} (design {design}) does not fit the design of the header ({} of {} points over {d} axes)",
                p.index,
                h.sampling.describe(),
                h.total_points
            ),
        ))
    }
}

/// The non-empty lines with their 1-based numbers.
fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().map(|(i, l)| (i + 1, l)).filter(|(_, l)| !l.trim().is_empty())
}

/// The header and shard lines of an atlas text: (header, its line verbatim, shard).
fn head<'a>(path: &Path, it: &mut impl Iterator<Item = (usize, &'a str)>) -> Result<(Header, &'a str, Option<Shard>)> {
    let (l1, t1) = it.next().unwrap_or((1, ""));
    let h: Header = serde_json::from_str(t1).map_err(|e| parse_err(path, l1, e))?;
    check_header(path, &h)?;
    let (l2, t2) = it.next().unwrap_or((2, ""));
    let sh: ShardLine = serde_json::from_str(t2).map_err(|e| parse_err(path, l2, e))?;
    if let Some(s) = sh.shard {
        if s.n == 0 || s.k == 0 || s.k > s.n {
            return Err(line_err(path, l2, format!("shard {}/{} needs 1 <= K <= N", s.k, s.n)));
        }
    }
    Ok((h, t1, sh.shard))
}

/// Parses atlas text (as [`to_jsonl`] writes it); `path` names it in errors.
pub fn parse_jsonl(path: &Path, text: &str) -> Result<Atlas> {
    let mut it = lines(text);
    let (h, _, shard) = head(path, &mut it)?;
    let mut designs: Vec<DesignAtlas> = h
        .designs
        .iter()
        .map(|d| DesignAtlas { name: d.name.clone(), ld_factors: d.factors.clone(), points: vec![] })
        .collect();
    for (ln, l) in it {
        let pl: PointLine<Point> = serde_json::from_str(l).map_err(|e| parse_err(path, ln, e))?;
        check_point(path, ln, &h, pl.design, &pl.point)?;
        designs[pl.design].points.push(pl.point);
    }
    Ok(Atlas {
        scenario: h.scenario,
        sampling: h.sampling,
        axes: h.axes,
        total_points: h.total_points,
        shard,
        scenario_toml: h.scenario_toml,
        designs,
    })
}

/// Reads an atlas file.
pub fn read(path: &Path) -> Result<Atlas> {
    parse_jsonl(path, &read_text(path)?)
}

/// Writes an atlas file atomically ([`crate::fsio::write_atomic`]: a temporary name in the
/// same folder, renamed when complete), so that a task killed while writing, or a full disk,
/// leaves no half file for a merge to trip on.
pub fn write(path: &Path, a: &Atlas) -> Result<()> {
    write_atomic(path, &to_jsonl(a)?)
}

fn write_atomic(path: &Path, text: &str) -> Result<()> {
    crate::fsio::write_atomic(path, text.as_bytes(), "the atlas file")
}

/// The shards of `n` (1-based) other than `complete`, as maximal ranges `(first, last)`.
/// O(|complete|) whatever `n` is (a part's shard line may say any N ≥ K).
fn other_shards(complete: &BTreeSet<usize>, n: usize) -> Vec<(usize, usize)> {
    let (mut out, mut next) = (Vec::new(), 1u128);
    for &s in complete.range(1..=n) {
        if s as u128 > next {
            out.push((next as usize, s - 1));
        }
        next = s as u128 + 1;
    }
    if next <= n as u128 {
        out.push((next as usize, n));
    }
    out
}

/// `1-3,7,9-10`.
fn ranges(v: &[(usize, usize)]) -> String {
    let out: Vec<String> = v.iter().map(|&(a, b)| if b > a { format!("{a}-{b}") } else { a.to_string() }).collect();
    out.join(",")
}

/// Joins the shard files into the full atlas file `out`: the parts must have the same header
/// (scenario, design, axes, L_d list) and together hold every point exactly once. A missing
/// or failed shard is an error that names the shard numbers and how to re-run them. Returns
/// the atlas.
pub fn merge_files(parts: &[PathBuf], out: &Path) -> Result<Atlas> {
    let mut header: Option<(String, Header)> = None;
    let mut rows: Vec<((usize, usize), String)> = Vec::new();
    let mut shards: Vec<Option<Shard>> = Vec::new();
    for path in parts {
        let text = read_text(path)?;
        let mut it = lines(&text);
        let (parsed, h, shard) = head(path, &mut it)?;
        match &header {
            Some((h0, _)) if h0 != h => {
                return Err(Error::AtlasMerge(format!(
                    "{} was computed from another scenario, design, axes or L_d list than {}",
                    path.display(),
                    parts[0].display()
                )))
            }
            Some(_) => {}
            None => header = Some((h.to_string(), parsed)),
        }
        shards.push(shard);
        let Some((_, first)) = &header else { continue };
        for (ln, l) in it {
            // parsed in full, so that a broken line is reported before anything is written
            let k: PointLine<Point> = serde_json::from_str(l).map_err(|e| parse_err(path, ln, e))?;
            check_point(path, ln, first, k.design, &k.point)?;
            rows.push(((k.design, k.point.index), l.to_string()));
        }
    }
    let Some((h, hd)) = header else {
        return Err(Error::Usage("atlas merge: no parts given".into()));
    };
    let (total, ndesigns) = (hd.total_points, hd.designs.len());
    rows.sort_by_key(|r| r.0);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Error::AtlasMerge(format!(
            "point {} (design '{}') is in more than one part",
            w[0].0 .1, hd.designs[w[0].0 .0].name
        )));
    }
    if rows.len() != total * ndesigns {
        // Work proportional to the rows and parts read, not to the header's point count or
        // shard count N (either may be up to 10⁷ or any number in a damaged file).
        let mut designs_at: BTreeMap<usize, usize> = BTreeMap::new();
        for r in &rows {
            *designs_at.entry(r.0 .1).or_default() += 1;
        }
        let complete = |i: &usize| designs_at.get(i) == Some(&ndesigns);
        // (lazy: the first five are among the first `complete points + 5` indices)
        let first: Vec<String> = (0..total).filter(|i| !complete(i)).take(5).map(|i| i.to_string()).collect();
        let ns: BTreeSet<usize> = shards.iter().flatten().map(|s| s.n).collect();
        let what = format!(
            "{} of {} points missing (first: {})",
            total * ndesigns - rows.len(),
            total * ndesigns,
            first.join(", ")
        );
        return Err(Error::AtlasMerge(match (ns.len(), ns.first()) {
            (1, Some(&n)) => {
                // a shard is complete when its part is present and holds every point it owns
                // (round robin: the indices i < total with i % n == k − 1)
                let mut done: BTreeMap<usize, usize> = BTreeMap::new();
                for i in designs_at.keys().filter(|i| complete(i)) {
                    *done.entry(i % n + 1).or_default() += 1;
                }
                let owned = |k: usize| if k <= total { (total - k) / n + 1 } else { 0 };
                let ok: BTreeSet<usize> = shards
                    .iter()
                    .flatten()
                    .map(|s| s.k)
                    .filter(|&k| done.get(&k).copied().unwrap_or(0) == owned(k))
                    .collect();
                let ms = other_shards(&ok, n);
                let list = ranges(&ms);
                format!(
                    "{} of {n} shards missing or incomplete: {list} ({what}). Re-run one alone with the same \
                     `pfclab atlas …` arguments and `--shard {k}/{n} --out PART` (Slurm, template deploy/slurm/atlas.sbatch: \
                     `sbatch --array={list} --export=ALL,PFCLAB_SHARDS={n} deploy/slurm/atlas.sbatch SAME ARGS`), then merge all parts again",
                    n - ok.len(),
                    k = ms.first().map_or(1, |r| r.0),
                )
            }
            (0, _) => {
                format!("{what}; the parts are not shards (no --shard), so nothing else can complete them")
            }
            _ => format!("{what}; the parts come from different shard counts N ({ns:?})"),
        }));
    }
    let mut text = h + "\n" + &json(&ShardLine { shard: None })? + "\n";
    for (_, l) in rows {
        text += &l;
        text.push('\n');
    }
    write_atomic(out, &text)?;
    read(out)
}
