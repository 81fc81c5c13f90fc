//! Faults are reported, nothing is left half-done: a failed write names the
//! operation and the path and leaves no file that looks complete; a viewer that goes away
//! is reported.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn pfclab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfclab")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn failed_with(o: &Output, needles: &[&str]) -> String {
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "should fail: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "'{n}' missing in: {e}");
    }
    e
}

fn entries(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn write_into_a_missing_folder_names_operation_and_path() {
    let out = pfclab(&[
        "run",
        "scenarios/scenario1-tracking.toml",
        "--t-end",
        "0.5",
        "--n",
        "10",
        "--csv",
        "/nonexistent-pfclab/s1.csv",
    ]);
    failed_with(&out, &["cannot write the CSV file /nonexistent-pfclab/s1.csv"]);
    let out = pfclab(&[
        "atlas",
        "scenarios/paper.toml",
        "--grid",
        "J2=0.9:1.1:2",
        "--grid",
        "tau_st=1:1:1",
        "--t-end",
        "0.5",
        "--n",
        "6",
        "--rtol",
        "1e-3",
        "--atol",
        "1e-4",
        "--out",
        "/nonexistent-pfclab/a.jsonl",
    ]);
    failed_with(&out, &["cannot write the atlas file /nonexistent-pfclab/a.jsonl"]);
}

/// A 1 MB tmpfs (needs root to mount; skipped with a message otherwise): the recording,
/// the CSV and the atlas do not fit, each write fails with the words of the operation and
/// leaves nothing behind.
#[test]
fn full_disk_leaves_no_partial_file() {
    let dir = std::env::temp_dir().join(format!("pfclab-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&dir)
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a tmpfs at {} (not root?)", dir.display());
        return;
    }
    let d = |f: &str| -> PathBuf { dir.join(f) };
    let res = std::panic::catch_unwind(|| {
        #[cfg(feature = "rerun")]
        {
            let rrd = d("s3.rrd");
            let out = pfclab(&[
                "run",
                "scenarios/scenario3-robustness.toml",
                "--t-end",
                "20",
                "--save",
                rrd.to_str().unwrap(),
            ]);
            let e = failed_with(&out, &["cannot write recording", rrd.to_str().unwrap()]);
            assert!(!e.contains("cannot read"), "{e}");
            assert_eq!(entries(&dir), Vec::<String>::new(), "a failed recording leaves nothing");
        }
        let csv = d("s3.csv");
        let out = pfclab(&[
            "run",
            "scenarios/scenario3-robustness.toml",
            "--t-end",
            "20",
            "--rtol",
            "1e-3",
            "--atol",
            "1e-4",
            "--csv",
            csv.to_str().unwrap(),
        ]);
        failed_with(&out, &["cannot write the CSV file", csv.to_str().unwrap(), "No space left on device"]);
        assert_eq!(entries(&dir), Vec::<String>::new(), "a failed CSV leaves nothing");
        // fill the disk, then even a small atlas does not fit
        let _ = std::fs::write(d("filler"), vec![0u8; 2 << 20]);
        let out_p = d("a.jsonl");
        let out = pfclab(&[
            "atlas",
            "scenarios/paper.toml",
            "--grid",
            "J2=0.9:1.1:2",
            "--grid",
            "tau_st=1:1:1",
            "--t-end",
            "0.5",
            "--n",
            "6",
            "--rtol",
            "1e-3",
            "--atol",
            "1e-4",
            "--out",
            out_p.to_str().unwrap(),
        ]);
        failed_with(&out, &["cannot write the atlas file", out_p.to_str().unwrap()]);
        assert_eq!(entries(&dir), vec!["filler".to_string()], "a failed atlas leaves nothing");
    });
    let _ = Command::new("umount").arg(&dir).status();
    let _ = std::fs::remove_dir(&dir);
    if let Err(e) = res {
        std::panic::resume_unwind(e);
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
    let out = pfclab(&["analyze", "--n", "10", &url]);
    failed_with(&out, &["the Rerun viewer did not take the data"]);
}
