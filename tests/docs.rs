//! The documentation is checked like code:
//!
//! - every `console` block of README.md and docs/src/*.md is run by trycmd and its output
//!   compared (`...` elides lines, `[..]` text within a line);
//! - every `pfclab …` line of an `sh` block (commands that need a display, a shell or a
//!   cluster) is accepted by the command line's parser;
//! - every relative link and anchor resolves, and SUMMARY.md lists every page;
//! - README, guide, `--help` texts and code comments speak of the product as it is, not of its
//!   development history.
//!
//! The other commands the docs show (`cargo build`, `cargo test`, `sbatch`, `xvfb-run … pfclab
//! gui … --screenshot`) are run by `.ci/run` itself.

mod common;

use common::Pfclab;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(common::ROOT)
}

/// README.md and every page of the guide.
fn pages() -> Vec<PathBuf> {
    let mut v = vec![root().join("README.md")];
    let dir = root().join("docs/src");
    let mut docs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    v.extend(docs);
    v
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A fenced code block: its info string, first line number and lines.
struct Block {
    info: String,
    line: usize,
    body: Vec<String>,
}

/// The fenced code blocks of a Markdown text, and the text outside them (blocks blanked).
fn split_blocks(text: &str) -> (Vec<Block>, String) {
    let mut blocks = Vec::new();
    let mut prose = String::new();
    let mut lines = text.lines().enumerate();
    while let Some((i, l)) = lines.next() {
        let ticks = l.chars().take_while(|&c| c == '`').count();
        if ticks >= 3 {
            let fence = &l[..ticks];
            let mut b = Block { info: l[ticks..].trim().to_string(), line: i + 1, body: Vec::new() };
            for (_, l) in lines.by_ref() {
                if l.starts_with(fence) {
                    break;
                }
                b.body.push(l.to_string());
            }
            prose.push('\n');
            blocks.push(b);
        } else {
            prose.push_str(l);
            prose.push('\n');
        }
    }
    (blocks, prose)
}

#[test]
fn every_code_block_has_a_language() {
    // trycmd runs an untagged block as commands: a block meant as plain text must say `text`
    let mut bad = Vec::new();
    for p in pages() {
        for b in split_blocks(&read(&p)).0 {
            if b.info.is_empty() {
                bad.push(format!("{}:{}", p.display(), b.line));
            }
        }
    }
    assert!(bad.is_empty(), "code blocks without a language: {bad:?}");
}

#[test]
fn the_console_blocks_run_and_print_what_they_show() {
    std::fs::create_dir_all(root().join("out")).expect("out/");
    let t = trycmd::TestCases::new();
    t.register_bin("pfclab", Path::new(common::BIN));
    t.timeout(std::time::Duration::from_secs(300));
    t.env("NO_COLOR", "1");
    // the outputs shown are those without diagnostics, whatever the caller's RUST_LOG (a
    // default of trycmd's would override the blocks that set RUST_LOG themselves; std
    // serializes this with the environment reads of the other tests' spawns)
    std::env::remove_var("RUST_LOG");
    for p in pages() {
        t.case(p);
    }
    t.run();
}

/// The `pfclab` invocations of the `sh` blocks, as argument lists (comments, redirections
/// and what follows `|`, `&&` or `;` left out; `\` continuations joined).
fn sh_commands(text: &str) -> Vec<(usize, Vec<String>)> {
    let mut out = Vec::new();
    for b in split_blocks(text).0 {
        if b.info.split(',').next() != Some("sh") {
            continue;
        }
        let mut joined: Vec<(usize, String)> = Vec::new();
        let mut cont = false;
        for (k, l) in b.body.iter().enumerate() {
            let line = l.split(" #").next().unwrap_or("").trim_end();
            let line = if line.trim_start().starts_with('#') { "" } else { line };
            let (line, more) = match line.strip_suffix('\\') {
                Some(s) => (s, true),
                None => (line, false),
            };
            if cont {
                if let Some(last) = joined.last_mut() {
                    last.1.push(' ');
                    last.1.push_str(line);
                }
            } else {
                joined.push((b.line + 1 + k, line.to_string()));
            }
            cont = more;
        }
        for (line_no, l) in joined {
            let Some(words) = shlex::split(&l) else { panic!("line {line_no}: unbalanced quotes in {l:?}") };
            let Some(start) = words.iter().position(|w| w == "pfclab") else { continue };
            let args: Vec<String> = words[start + 1..]
                .iter()
                .take_while(|w| !matches!(w.as_str(), ">" | "|" | "&&" | ";" | "2>" | ">>" | "&"))
                .cloned()
                .collect();
            out.push((line_no, args));
        }
    }
    out
}

#[test]
fn the_sh_blocks_name_real_commands_and_options() {
    let mut checked = 0;
    for p in pages() {
        for (line, args) in sh_commands(&read(&p)) {
            // `--help` after the arguments: clap parses everything before it (an unknown option
            // or a bad value is an error) and then prints the help instead of running
            let out = Pfclab::new(&args).arg("--help").run();
            assert!(
                out.status.success(),
                "{}:{line}: `pfclab {}` is not a valid command: {}",
                p.display(),
                args.join(" "),
                String::from_utf8_lossy(&out.stderr)
            );
            checked += 1;
        }
    }
    assert!(checked > 0, "no `pfclab` line in any sh block: the parser above did not see them");
}

/// GitHub's (and mdBook's) anchor of a heading: lowercase, spaces to `-`, punctuation other
/// than `-` and `_` dropped.
fn slug(heading: &str) -> String {
    let mut s = String::new();
    for c in heading.trim().chars() {
        if c.is_alphanumeric() || c == '-' || c == '_' {
            s.extend(c.to_lowercase());
        } else if c == ' ' {
            s.push('-');
        }
    }
    s
}

/// The anchors of a Markdown file's headings (repeated headings get `-1`, `-2`, …).
fn anchors(text: &str) -> BTreeSet<String> {
    let (_, prose) = split_blocks(text);
    let mut seen = BTreeSet::new();
    for l in prose.lines() {
        let hashes = l.chars().take_while(|&c| c == '#').count();
        if (1..=6).contains(&hashes) && l[hashes..].starts_with(' ') {
            let base = slug(&l[hashes..].replace('`', ""));
            let mut a = base.clone();
            let mut k = 1;
            while seen.contains(&a) {
                a = format!("{base}-{k}");
                k += 1;
            }
            seen.insert(a);
        }
    }
    seen
}

/// The targets of the inline links and images of a Markdown text (outside code).
fn links(text: &str) -> Vec<String> {
    let (_, prose) = split_blocks(text);
    let mut out = Vec::new();
    for line in prose.lines() {
        // inline code spans are not links
        let mut clean = String::new();
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            } else if !in_code {
                clean.push(c);
            }
        }
        let mut rest = clean.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let mut depth = 0;
            let mut end = None;
            for (j, c) in after.char_indices() {
                match c {
                    '(' => depth += 1,
                    ')' if depth == 0 => {
                        end = Some(j);
                        break;
                    }
                    ')' => depth -= 1,
                    _ => {}
                }
            }
            let Some(end) = end else { break };
            let target = after[..end].split_whitespace().next().unwrap_or("").to_string();
            out.push(target);
            rest = &after[end..];
        }
    }
    out
}

#[test]
fn every_link_and_anchor_resolves() {
    let mut files = pages();
    for extra in ["CHANGELOG.md", "bench/REPORT.md"] {
        if root().join(extra).exists() {
            files.push(root().join(extra));
        }
    }
    let mut bad = Vec::new();
    let mut checked = 0;
    for p in &files {
        let text = read(p);
        for target in links(&text) {
            if target.starts_with("http://") || target.starts_with("https://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (path, anchor) = match target.split_once('#') {
                Some((a, b)) => (a, Some(b)),
                None => (target.as_str(), None),
            };
            let file = if path.is_empty() { p.clone() } else { p.parent().expect("parent").join(path) };
            if !file.exists() {
                bad.push(format!("{}: {target}: no such file", p.display()));
                continue;
            }
            if let Some(a) = anchor {
                if file.extension().is_some_and(|x| x == "md") && !anchors(&read(&file)).contains(a) {
                    bad.push(format!("{}: {target}: no heading with anchor #{a} in {}", p.display(), file.display()));
                }
            }
        }
    }
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
    assert!(checked > 20, "only {checked} links found: the link parser is broken");
}

#[test]
fn the_summary_lists_every_page_of_the_guide() {
    let summary = read(&root().join("docs/src/SUMMARY.md"));
    let listed: BTreeSet<String> =
        links(&summary).into_iter().map(|l| l.split('#').next().unwrap_or("").to_string()).collect();
    let on_disk: BTreeSet<String> = pages()
        .iter()
        .filter(|p| p.parent().is_some_and(|d| d.ends_with("docs/src")))
        .filter_map(|p| p.file_name().map(|f| f.to_string_lossy().into_owned()))
        .filter(|f| f != "SUMMARY.md")
        .collect();
    assert_eq!(listed, on_disk, "SUMMARY.md and the pages in docs/src differ");
    let book = read(&root().join("docs/book.toml"));
    assert!(book.contains("src = \"src\""), "docs/book.toml must point mdBook at docs/src");
}

#[test]
fn the_readme_is_a_front_page() {
    let n = read(&root().join("README.md")).lines().count();
    assert!(n <= 250, "README.md has {n} lines; the depth belongs in the guide (docs/)");
}

/// Words of development history: sessions, releases compared, A/B diaries, machines of the
/// developers, issue numbers. `text` is lowercased.
fn diary_hits(text: &str) -> Vec<String> {
    const PHRASES: &[&str] = &[
        "this release",
        "previous release",
        "earlier release",
        "release before",
        "last release",
        "tried and not kept",
        "also tried",
        "a/b",
        "earlier version",
        "previous version",
        "vcpu",
        "design.md",
        "notes.md",
    ];
    let mut hits: Vec<String> = PHRASES.iter().filter(|p| text.contains(*p)).map(|p| p.to_string()).collect();
    let words: Vec<&str> =
        text.split(|c: char| !(c.is_alphanumeric() || c == '#' || c == '-')).filter(|w| !w.is_empty()).collect();
    for (i, w) in words.iter().enumerate() {
        let next = words.get(i + 1).copied().unwrap_or("");
        let numbered = |s: &str| s.trim_start_matches('#').chars().next().is_some_and(|c| c.is_ascii_digit());
        if (*w == "session" || *w == "sessions" || *w == "issue" || *w == "issues") && numbered(next) {
            hits.push(format!("{w} {next}"));
        }
        if (w.starts_with("session-") && numbered(&w["session-".len()..])) || *w == "vm" || *w == "vms" {
            hits.push(w.to_string());
        }
    }
    hits
}

#[test]
fn the_diary_check_finds_what_it_is_meant_to() {
    assert_eq!(diary_hits("the session-12 binary"), vec!["session-12"]);
    assert_eq!(diary_hits("as in session 9, on this vm"), vec!["session 9", "vm"]);
    assert_eq!(diary_hits("see issue #12; faster than the previous release"), vec!["previous release", "issue #12"]);
    assert!(diary_hits("save the session to .rrd; the issue is the gain").is_empty());
}

#[test]
fn docs_help_and_comments_speak_of_the_product_only() {
    let mut bad = Vec::new();
    for p in pages() {
        for h in diary_hits(&read(&p).to_lowercase()) {
            bad.push(format!("{}: {h}", p.display()));
        }
    }
    // `--help` of every subcommand
    let subcommands =
        ["analyze", "run", "record", "bench", "atlas", "converge", "figures", "gui", "scenarios", "serve"];
    for sub in std::iter::once("").chain(subcommands) {
        let args: Vec<&str> = if sub.is_empty() { vec!["--help"] } else { vec![sub, "--help"] };
        let out = Pfclab::new(&args).run();
        assert!(out.status.success(), "pfclab {} failed", args.join(" "));
        for h in diary_hits(&String::from_utf8_lossy(&out.stdout).to_lowercase()) {
            bad.push(format!("pfclab {}: {h}", args.join(" ")));
        }
    }
    // comments of the Rust sources (lines whose code part starts with //)
    let mut stack = vec![root().join("src"), root().join("tests"), root().join("examples")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                if !p.ends_with("target") && !p.ends_with("corpus") && !p.ends_with("seeds") {
                    stack.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "rs") && !p.ends_with("tests/docs.rs") {
                for (i, l) in read(&p).lines().enumerate() {
                    if let Some(c) = l.trim_start().strip_prefix("//") {
                        for h in diary_hits(&c.to_lowercase()) {
                            bad.push(format!("{}:{}: {h}", p.display(), i + 1));
                        }
                    }
                }
            }
        }
    }
    assert!(bad.is_empty(), "development history where the product should speak of itself:\n{}", bad.join("\n"));
}
