//! `pfclab serve FILE.rrd …`: recordings served to web browsers (Rerun's web viewer), until
//! Ctrl+C or SIGTERM; and the server of `--serve` (`run`, `analyze`, `record`), started
//! before the work and kept serving after it.

use super::common::{self, ServerArgs};
use pfclab::Result;
use std::path::PathBuf;

/// The arguments of `pfclab serve`.
#[derive(clap::Args)]
pub struct Args {
    /// Recordings (.rrd files) to serve, e.g. those of `pfclab record` or `--save`.
    #[arg(required = true, value_name = "FILE.rrd")]
    files: Vec<PathBuf>,
    #[command(flatten)]
    server: ServerArgs,
}

/// The server of `--serve`, when it was asked for (nothing otherwise).
pub struct Served {
    #[cfg(feature = "web")]
    server: Option<std::sync::Arc<pfclab::record::serve::Server>>,
}

impl Served {
    /// Starts the server if `--serve` was given, and says where browsers find it. A port in
    /// use or an address that is not this machine's is an error here, before any work.
    pub fn start(args: &common::ServeArgs) -> Result<Served> {
        args.check()?;
        #[cfg(feature = "web")]
        {
            if !args.serve {
                return Ok(Served { server: None });
            }
            let server = pfclab::record::serve::Server::start(args.server.options())?;
            announce(&server);
            Ok(Served { server: Some(server) })
        }
        #[cfg(not(feature = "web"))]
        Ok(Served {})
    }

    /// The server, if any.
    #[cfg(feature = "web")]
    pub fn server(&self) -> Option<&std::sync::Arc<pfclab::record::serve::Server>> {
        self.server.as_ref()
    }

    /// After the work: keeps serving until Ctrl+C or SIGTERM (at once when nothing is served).
    pub fn keep_serving(self) -> Result<()> {
        #[cfg(feature = "web")]
        if let Some(server) = self.server {
            catch_stop_signals();
            eprintln!("done; still serving to web browsers at {} until Ctrl+C (or SIGTERM)", server.urls()[0]);
            until_stopped();
            stop(server);
        }
        Ok(())
    }
}

/// Serves the files until Ctrl+C or SIGTERM.
#[cfg(feature = "web")]
pub fn run(a: Args) -> Result<()> {
    use pfclab::record::serve::Server;
    // every file must be there before anything listens
    for f in &a.files {
        if !f.is_file() {
            let why = if f.exists() { "is not a file" } else { "no such file" };
            return Err(pfclab::Error::Io {
                what: "the recording".into(),
                path: f.clone(),
                source: std::sync::Arc::new(std::io::Error::other(why)),
            });
        }
    }
    let opts = a.server.options();
    let server = Server::start(opts)?;
    catch_stop_signals();
    let mut bytes = 0;
    for f in &a.files {
        let sent = server.send_file(f)?;
        bytes += sent.bytes;
    }
    server.flush(std::time::Duration::from_secs(60))?;
    announce(&server);
    if bytes > opts.memory_limit {
        eprintln!(
            "warning: the recordings ({}) are larger than the server's memory limit ({}): browsers see only \
             their latest part; raise it with --memory-limit",
            size(bytes),
            size(opts.memory_limit)
        );
    }
    let n = a.files.len();
    eprintln!("serving {n} recording{} ({}) until Ctrl+C (or SIGTERM)", if n == 1 { "" } else { "s" }, size(bytes));
    until_stopped();
    stop(server);
    Ok(())
}

/// A build without the `web` feature cannot serve.
#[cfg(not(feature = "web"))]
pub fn run(_: Args) -> Result<()> {
    common::unavailable_without_web("serve")
}

/// Says where browsers find the server, and what it exposes when other machines reach it.
#[cfg(feature = "web")]
fn announce(server: &pfclab::record::serve::Server) {
    let urls = server.urls();
    let o = server.options();
    if !server.exposed() {
        eprintln!("serving to web browsers on this machine; open\n  {}", urls[0]);
        eprintln!(
            "(only this machine can connect; --bind 0.0.0.0 serves every network of this machine, e.g. a lecture hall's)"
        );
        return;
    }
    eprintln!("serving to web browsers at {} (--bind); open", o.bind);
    for (i, u) in urls.iter().enumerate() {
        let on_this = i == 0 && o.bind.is_unspecified();
        eprintln!("  {u}{}", if on_this { "   (on this machine)" } else { "" });
    }
    let whom = if o.bind.is_unspecified() { "this one".to_string() } else { o.bind.to_string() };
    eprintln!(
        "exposed to every machine that can reach {whom}: port {} (the web viewer's page) and port {} (the \
         recordings' stream). Browsers get read-only views of the recordings and no control of pfclab; like any \
         Rerun server, the stream's port also takes data sent to it, so serve on a network you trust.",
        o.web_port, o.grpc_port
    );
}

/// Bytes in kB, MB or GB (powers of 1000).
#[cfg(feature = "web")]
fn size(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", (b / 1e3).ceil())
    }
}

/// Stops the server: what it was sent is taken, then both ports close.
#[cfg(feature = "web")]
fn stop(server: std::sync::Arc<pfclab::record::serve::Server>) {
    drop(server);
    eprintln!("stopped serving");
}

#[cfg(all(unix, feature = "web"))]
static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(all(unix, feature = "web"))]
extern "C" fn on_stop_signal(_: libc::c_int) {
    // only an atomic store: async-signal-safe
    STOP.store(true, std::sync::atomic::Ordering::SeqCst);
}

/// From now on the first Ctrl+C (SIGINT) or SIGTERM is caught (for [`until_stopped`]); a
/// second one ends the process at once, as usual.
#[cfg(all(unix, feature = "web"))]
fn catch_stop_signals() {
    // SAFETY: sigaction with a zeroed structure, an empty mask and a handler that only
    // stores to an atomic; SA_RESETHAND restores the default for a second signal.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_stop_signal as *const () as libc::sighandler_t;
        sa.sa_flags = libc::SA_RESETHAND;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
        libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
    }
}

/// Returns once Ctrl+C or SIGTERM has come since [`catch_stop_signals`].
#[cfg(all(unix, feature = "web"))]
fn until_stopped() {
    while !STOP.load(std::sync::atomic::Ordering::SeqCst) {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

/// Ctrl+C ends the process (nothing to catch on this platform).
#[cfg(all(not(unix), feature = "web"))]
fn catch_stop_signals() {}

/// Waits until the process is ended (Ctrl+C).
#[cfg(all(not(unix), feature = "web"))]
fn until_stopped() {
    loop {
        std::thread::park();
    }
}
