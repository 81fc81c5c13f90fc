//! Faults are reported, nothing is left half-done: a failed write names the
//! operation and the path and leaves no file that looks complete; a viewer that goes away
//! is reported.

mod common;

use common::{files_below, Pfclab, TempDir, SHORT_RUN, SMALL_ATLAS};
#[test]
fn write_into_a_missing_folder_names_operation_and_path() {
    Pfclab::line(SHORT_RUN)
        .words("--csv /nonexistent-pfclab/s1.csv")
        .fails(&["cannot write the CSV file /nonexistent-pfclab/s1.csv"]);
    Pfclab::line(SMALL_ATLAS)
        .words("--t-end 0.5 --n 6 --out /nonexistent-pfclab/a.jsonl")
        .fails(&["cannot write the atlas file /nonexistent-pfclab/a.jsonl"]);
}

/// An output whose write is made to fail: the command, its output option and the path given
/// to it (in the case's folder), the start of the path the error names, the words before that
/// path, and the reason the error gives, if it is the operating system's.
struct Write<'a> {
    what: &'a str,
    command: &'a str,
    option: &'a str,
    given: &'a str,
    names: &'a str,
    says: &'a str,
    reason: Option<&'a str>,
}

/// Each output of pfclab written by a process whose files may not grow past one block of
/// `ulimit -f` (512 bytes; 1024 where `sh` is bash), with SIGXFSZ ignored: the write that
/// crosses the limit fails with EFBIG, as a write to a full disk fails with ENOSPC. Every
/// output here is larger than 1024 bytes. The command fails without a panic, names the
/// operation and the file, and leaves neither the file nor its temporary `.NAME.tmp-PID`.
#[test]
#[cfg_attr(not(unix), ignore = "needs a POSIX sh for ulimit -f")]
fn a_write_that_cannot_complete_leaves_no_partial_file() {
    let atlas = format!("{SMALL_ATLAS} --t-end 0.5 --n 6");
    let record = "record pi-kp405 --t-end 2 --n 10 --no-analysis";
    let efbig = Some("File too large");
    let file =
        |what, command, option, given, says| Write { what, command, option, given, names: given, says, reason: efbig };
    let mut cases = vec![
        file("run-csv", SHORT_RUN, "--csv", "s1.csv", "cannot write the CSV file"),
        // the journal of the finished points is the first file an atlas writes to --out's folder
        Write {
            names: "a.jsonl.journal",
            ..file("atlas-out", &atlas, "--out", "a.jsonl", "cannot write the atlas journal")
        },
        file("atlas-csv", &atlas, "--csv", "a.csv", "cannot write the atlas CSV file"),
        Write { names: "fig/fig02-", ..file("figures", "figures paper", "--out", "fig", "cannot write the figure") },
    ];
    if cfg!(feature = "rerun") {
        // the reason of a failed recording is the one Rerun's file writer gives
        cases.extend([
            Write { reason: None, ..file("run-save", SHORT_RUN, "--save", "s1.rrd", "cannot write recording") },
            Write { reason: None, ..file("atlas-save", &atlas, "--save", "a.rrd", "cannot write recording") },
            Write {
                names: "rec/pi-kp405.rrd",
                reason: None,
                ..file("record", record, "--out", "rec", "cannot write recording")
            },
        ]);
    }
    for c in cases {
        let dir = TempDir::new(c.what);
        let e = Pfclab::line(c.command)
            .arg(c.option)
            .arg(dir.join(c.given))
            .file_size_limit(1)
            .fails(&[&format!("{} {}", c.says, dir.file(c.names)), c.reason.unwrap_or("")]);
        assert!(!e.contains("cannot read"), "{}: {e}", c.what);
        assert_eq!(files_below(&dir), Vec::<String>::new(), "{}: a failed write leaves nothing", c.what);
    }
}

/// A viewer that takes the connection and goes away: exit 1 with "the Rerun viewer did not
/// take the data".
#[cfg(feature = "rerun")]
#[test]
fn viewer_that_goes_away_is_reported() {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for c in l.incoming() {
            drop(c); // accept, then hang up
        }
    });
    let url = format!("--connect=rerun+http://127.0.0.1:{port}/proxy");
    Pfclab::new(["analyze", "--n", "10", &url]).fails(&["the Rerun viewer did not take the data"]);
}
