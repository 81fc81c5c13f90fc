//! Serving to web browsers (`pfclab serve`, `--serve`): the page and the stream come up at
//! the printed URL, stop cleanly on SIGTERM with a `--save` file complete, and every way
//! of asking for a server that cannot be had is a named error before any work: a port in
//! use, an address that is not this machine's or no address at all, server options without
//! `--serve`, and a build without the `web` feature. (The page drawn in a real browser is
//! tests/web/browser.sh.)

mod common;

use common::{Pfclab, TempDir, SHORT_RUN};
use std::net::TcpListener;

/// A port that this test holds: nobody else can listen there while the listener lives.
fn held_port() -> (TcpListener, u16) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    (l, port)
}

/// A file to serve that exists (its contents matter only once the server is up).
fn some_file(dir: &TempDir) -> String {
    let f = dir.file("some.rrd");
    std::fs::write(&f, b"not yet read").unwrap();
    f
}

#[cfg(feature = "web")]
mod with_the_web_feature {
    use super::*;
    use std::io::{BufRead, BufReader, Read, Write};
    use std::process::{Child, Command, Stdio};
    use std::time::{Duration, Instant};

    #[test]
    fn a_port_in_use_is_named_before_any_work() {
        let d = TempDir::new("port");
        let f = some_file(&d);
        let (_held, port) = held_port();
        let p = port.to_string();
        let e = Pfclab::new(["serve", &f, "--web-port", "0", "--grpc-port", &p]).fails(&[
            "--grpc-port",
            &format!("127.0.0.1:{port} is in use by another program"),
            "(0: any free port)",
        ]);
        assert!(!e.contains("serving"), "{e}");
        Pfclab::new(["serve", &f, "--grpc-port", "0", "--web-port", &p])
            .fails(&["--web-port", &format!("127.0.0.1:{port} is in use")]);
        // `run --serve` fails before it simulates, so without a report
        let out = Pfclab::line(SHORT_RUN).args(["--serve", "--web-port", "0", "--grpc-port", &p]).run();
        common::failed_with(&out, &["--grpc-port", "is in use"]);
        assert!(out.stdout.is_empty(), "{}", String::from_utf8_lossy(&out.stdout));
        // the same port for the page and the stream
        Pfclab::new(["serve", &f, "--web-port", "5123", "--grpc-port", "5123"])
            .fails(&["--web-port and --grpc-port are both 5123"]);
    }

    #[test]
    fn an_address_that_is_not_this_machines_is_named() {
        let d = TempDir::new("bind");
        let f = some_file(&d);
        // TEST-NET-1 (RFC 5737): never a machine's own address
        Pfclab::new(["serve", &f, "--bind", "192.0.2.1", "--web-port", "0", "--grpc-port", "0"])
            .fails(&["--bind 192.0.2.1: not an address of this machine", "0.0.0.0 (every network)"]);
        // not an address at all: the argument parser's error, with the option's name
        Pfclab::new(["serve", &f, "--bind", "lecture-hall"])
            .fails(&["invalid value 'lecture-hall' for '--bind <ADDR>'", "invalid IP address syntax"]);
        Pfclab::new(["serve", &f, "--memory-limit", "lots"]).fails(&["--memory-limit <SIZE>", "500MB"]);
    }

    #[test]
    fn server_options_need_serve_and_serve_goes_with_save_only() {
        Pfclab::line(SHORT_RUN).args(["--bind", "0.0.0.0"]).fails(&["--bind: give --serve"]);
        Pfclab::line(SHORT_RUN).args(["--web-port", "0"]).fails(&["--web-port: give --serve"]);
        Pfclab::new(["analyze", "paper", "--memory-limit", "1GB"]).fails(&["--memory-limit: give --serve"]);
        Pfclab::line(SHORT_RUN).args(["--serve", "--spawn"]).fails(&["--serve goes with --save, not with --spawn"]);
        Pfclab::new(["record", "--verify", "x.rrd", "--serve"]).fails(&["serve the files with `pfclab serve"]);
        Pfclab::new(["serve"]).fails(&["<FILE.rrd>"]);
        Pfclab::new(["serve", "no-such-file.rrd", "--web-port", "0", "--grpc-port", "0"])
            .fails(&["cannot read the recording no-such-file.rrd: no such file"]);
    }

    /// pfclab started with its standard error read line by line on a thread.
    struct Running {
        child: Child,
        lines: std::sync::mpsc::Receiver<String>,
        seen: Vec<String>,
    }

    impl Running {
        fn start(args: &[&str]) -> Running {
            let mut child = Command::new(common::BIN)
                .args(args)
                .current_dir(common::ROOT)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let err = child.stderr.take().unwrap();
            let (tx, lines) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                for l in BufReader::new(err).lines().map_while(Result::ok) {
                    let _ = tx.send(l);
                }
            });
            Running { child, lines, seen: Vec::new() }
        }

        /// Waits (at most a minute) for a line of standard error containing `what`.
        fn line_with(&mut self, what: &str) -> String {
            let t = Instant::now();
            loop {
                let left = Duration::from_secs(60).saturating_sub(t.elapsed());
                match self.lines.recv_timeout(left) {
                    Ok(l) => {
                        self.seen.push(l.clone());
                        if l.contains(what) {
                            return l;
                        }
                    }
                    Err(_) => panic!("no line with {what:?} within a minute; so far: {:#?}", self.seen),
                }
            }
        }

        /// SIGTERM, then the exit status (at most half a minute later).
        fn terminate(mut self) -> (std::process::ExitStatus, Vec<String>) {
            // SAFETY: kill(2) on the pid of a child this test started and has not reaped
            assert_eq!(unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) }, 0);
            let t = Instant::now();
            let status = loop {
                if let Some(s) = self.child.try_wait().unwrap() {
                    break s;
                }
                if t.elapsed() > Duration::from_secs(30) {
                    let _ = self.child.kill();
                    panic!("still running 30 s after SIGTERM: {:#?}", self.seen);
                }
                std::thread::sleep(Duration::from_millis(20));
            };
            self.seen.extend(self.lines.try_iter());
            (status, self.seen)
        }
    }

    /// `host:port` and path of an `http://host:port/path` URL.
    fn split(url: &str) -> (String, String) {
        let rest = url.strip_prefix("http://").unwrap();
        let (hp, path) = rest.split_once('/').unwrap();
        (hp.to_string(), format!("/{path}"))
    }

    /// The status line and body of GET `path` at `hp`.
    fn get(hp: &str, path: &str) -> (String, Vec<u8>) {
        let mut s = std::net::TcpStream::connect(hp).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        write!(s, "GET {path} HTTP/1.1\r\nHost: {hp}\r\nConnection: close\r\n\r\n").unwrap();
        let mut all = Vec::new();
        s.read_to_end(&mut all).unwrap();
        let head_end = all.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
        let head = String::from_utf8_lossy(&all[..head_end]).to_string();
        (head.lines().next().unwrap().to_string(), all[head_end + 4..].to_vec())
    }

    #[test]
    fn serve_prints_the_url_serves_the_page_and_stops_on_sigterm() {
        let d = TempDir::new("serve");
        let rrd = d.file("run.rrd");
        Pfclab::line(SHORT_RUN).args(["--save", &rrd]).ok();
        let mut p = Running::start(&["serve", &rrd, "--web-port", "0", "--grpc-port", "0", "--memory-limit", "1kB"]);
        let url = p.line_with("http://").trim().to_string();
        assert!(
            url.starts_with("http://127.0.0.1:") && url.contains("/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"),
            "{url}"
        );
        p.line_with("larger than the server's memory limit (1 kB)");
        p.line_with("serving 1 recording");
        let (hp, path) = split(&url);
        let (status, body) = get(&hp, &path);
        assert!(status.contains("200"), "{status}");
        assert!(String::from_utf8_lossy(&body).contains("re_viewer"), "not the web viewer's page");
        // the stream's port listens too
        let grpc = url.rsplit("%3A").next().unwrap().trim_end_matches("%2Fproxy");
        std::net::TcpStream::connect(format!("127.0.0.1:{grpc}")).unwrap();
        let (status, seen) = p.terminate();
        assert!(status.success(), "{status:?}: {seen:#?}");
        assert!(seen.iter().any(|l| l == "stopped serving"), "{seen:#?}");
        // both ports are free again
        TcpListener::bind(&hp).unwrap();
    }

    #[test]
    fn run_serve_with_save_writes_the_whole_file_and_keeps_serving_until_sigterm() {
        let d = TempDir::new("run-serve");
        let rrd = d.file("both.rrd");
        let mut p = Running::start(&[
            "run",
            "scenarios/scenario1-tracking.toml",
            "--t-end",
            "0.5",
            "--n",
            "10",
            "--serve",
            "--save",
            &rrd,
            "--web-port",
            "0",
            "--grpc-port",
            "0",
        ]);
        let url = p.line_with("http://").trim().to_string();
        p.line_with("recording written to");
        p.line_with("still serving to web browsers at");
        // the file is complete while the server still runs
        let verified = Pfclab::new(["record", "--verify", &rrd]).ok();
        assert!(verified.contains(": ok,"), "{verified}");
        let (hp, path) = split(&url);
        assert!(get(&hp, &path).0.contains("200"));
        let (status, seen) = p.terminate();
        assert!(status.success(), "{status:?}: {seen:#?}");
        assert!(Pfclab::new(["record", "--verify", &rrd]).ok().contains(": ok,"));
        assert_eq!(common::entries(&d), ["both.rrd"], "no temporary file is left");
    }
}

/// A build without the `web` feature refuses every way of serving, before any work.
#[cfg(not(feature = "web"))]
#[test]
fn serving_is_refused_without_the_web_feature() {
    let d = TempDir::new("no-web");
    let f = some_file(&d);
    let (_held, port) = held_port();
    let p = port.to_string();
    let msg = "this pfclab was built without the web feature (rebuild with the default features)";
    Pfclab::new(["serve", &f]).fails(&["serve: ", msg]);
    let out = Pfclab::line(SHORT_RUN).args(["--serve", "--grpc-port", &p]).run();
    common::failed_with(&out, &["--serve: ", msg]);
    assert!(out.stdout.is_empty(), "refused before the run");
    Pfclab::new(["analyze", "paper", "--serve"]).fails(&["--serve: ", msg]);
    Pfclab::new(["record", "paper", "--serve", "--out"]).arg(&*d).fails(&["--serve: ", msg]);
}
