//! Recordings served to web browsers: Rerun's web viewer (its page and its WebAssembly,
//! prebuilt and shipped inside the `rerun` crate, over HTTP) and a gRPC server that keeps the
//! recordings in memory and streams them to every browser that opens the page. A browser that
//! connects late gets what the server holds: the blueprints, the recordings' static data and
//! the time data, the oldest dropped first once the server's memory limit is reached.
//!
//! What a browser can do: look. The page is Rerun's viewer, the stream carries the recordings
//! and their blueprints (the layouts pfclab sends); nothing on either port
//! controls pfclab. One [`Server`] serves every recording of a command: each recording opened
//! on [`super::Sink::Serve`] is streamed to it, and `pfclab serve FILE.rrd` sends the messages
//! of files ([`Server::send_file`]).

use crate::error::{Error, Result};
use rerun::log::LogMsg;
use rerun::sink::LogSink as _;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The web page's default port (Rerun's own default for its web viewer).
pub const DEFAULT_WEB_PORT: u16 = 9090;
/// The gRPC server's default port: one above Rerun's 9876, so that a desktop viewer
/// listening there (`--spawn`, `--connect`) and a served lecture do not collide.
pub const DEFAULT_GRPC_PORT: u16 = 9877;
/// The default memory limit of the server's history \[bytes\]: 1 GiB, Rerun's default.
pub const DEFAULT_MEMORY_LIMIT: u64 = 1 << 30;

/// Where and how the server listens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// The address both servers listen at: 127.0.0.1 (this machine only) by default;
    /// 0.0.0.0 (or ::) for every network of this machine, or one of its addresses.
    pub bind: IpAddr,
    /// The web page's port (0: any free port).
    pub web_port: u16,
    /// The gRPC port the page streams the recordings from (0: any free port).
    pub grpc_port: u16,
    /// What the server keeps for browsers that connect later \[bytes\]; beyond it the oldest
    /// time data is dropped (blueprints and recording headers are always kept).
    pub memory_limit: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            web_port: DEFAULT_WEB_PORT,
            grpc_port: DEFAULT_GRPC_PORT,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// A running web viewer and gRPC server; both stop when it is dropped (the gRPC server after
/// it has taken what was sent to it).
pub struct Server {
    // the gRPC server first: it is dropped (flushed, stopped) before the page goes
    grpc: rerun::grpc_server::GrpcServerSink,
    _web: re_web_viewer_server::WebViewerServer,
    opts: Options,
    web: SocketAddr,
    grpc_addr: SocketAddr,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server").field("web", &self.web).field("grpc", &self.grpc_addr).finish()
    }
}

/// Servers compare by identity (the sinks of one command share one).
impl PartialEq for Server {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}
impl Eq for Server {}

/// What a file sent by [`Server::send_file`] held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sent {
    /// Messages sent.
    pub messages: usize,
    /// Size of the file \[bytes\].
    pub bytes: u64,
}

impl Server {
    /// Starts both servers at `opts.bind`. A port that another program holds, an address that
    /// is not this machine's, or the same port twice is an error that names it, before
    /// anything listens.
    pub fn start(opts: Options) -> Result<Arc<Server>> {
        if opts.web_port != 0 && opts.web_port == opts.grpc_port {
            return Err(Error::Usage(format!(
                "--web-port and --grpc-port are both {}: the page and the stream need a port each",
                opts.web_port
            )));
        }
        // The gRPC server binds on a thread of its own and only logs a failure there, so each
        // port is claimed here first: a port in use is the error of this call, not a silent
        // server that never listens. (Port 0 becomes the free port the system gives.)
        let grpc_addr = claim(SocketAddr::new(opts.bind, opts.grpc_port), "--grpc-port")?;
        let web = claim(SocketAddr::new(opts.bind, opts.web_port), "--web-port")?;
        let options = rerun::ServerOptions {
            memory_limit: rerun::MemoryLimit::from_bytes(opts.memory_limit),
            // the page's origin is this server's, on any of the machine's names and addresses
            cors_allowed_origins: vec![format!("http://*:{}", web.port())],
            ..Default::default()
        };
        let web_server = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
            bind_ip: opts.bind.to_string(),
            web_port: re_web_viewer_server::WebViewerServerPort(web.port()),
            open_browser: false,
            ..Default::default()
        })
        .map_err(|e| start_error("--web-port", web, &e.to_string()))?;
        // the gRPC sink writes "{ip}:{port}" and parses it: an IPv6 address goes in brackets
        let grpc_ip = match opts.bind {
            IpAddr::V6(a) => format!("[{a}]"),
            IpAddr::V4(a) => a.to_string(),
        };
        let grpc = rerun::grpc_server::GrpcServerSink::new(&grpc_ip, grpc_addr.port(), options)
            .map_err(|e| start_error("--bind", grpc_addr, &e.to_string()))?;
        let server = Server { grpc, _web: web_server, opts, web, grpc_addr };
        // the gRPC server listens once its thread has bound the port
        let probe = SocketAddr::new(reachable(opts.bind), grpc_addr.port());
        let t = Instant::now();
        while TcpStream::connect_timeout(&probe, Duration::from_millis(200)).is_err() {
            if t.elapsed() > Duration::from_secs(10) {
                return Err(start_error("--grpc-port", grpc_addr, "the gRPC server did not start listening"));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(Arc::new(server))
    }

    /// The options it was started with, the ports as bound (no 0).
    pub fn options(&self) -> Options {
        Options { web_port: self.web.port(), grpc_port: self.grpc_addr.port(), ..self.opts }
    }

    /// The page's URL for a browser that reaches this machine as `host`: the web viewer with
    /// the address of the stream in its `url` parameter.
    pub fn url_for(&self, host: IpAddr) -> String {
        let web = SocketAddr::new(host, self.web.port());
        let grpc = SocketAddr::new(host, self.grpc_addr.port());
        format!("http://{web}/?url={}", percent_encoded(&format!("rerun+http://{grpc}/proxy")))
    }

    /// The URLs to open: on this machine first, then one per network address when the
    /// server listens on every network (0.0.0.0, ::), or the one address it listens at.
    pub fn urls(&self) -> Vec<String> {
        if !self.opts.bind.is_unspecified() {
            return vec![self.url_for(self.opts.bind)];
        }
        let mut v = vec![self.url_for(reachable(self.opts.bind))];
        for a in network_addresses() {
            if a.is_ipv4() == self.opts.bind.is_ipv4() || self.opts.bind.is_ipv6() {
                v.push(self.url_for(a));
            }
        }
        v.dedup();
        v
    }

    /// True when browsers of other machines can reach it (not bound to a loopback address).
    pub fn exposed(&self) -> bool {
        !self.opts.bind.is_loopback()
    }

    /// A sink of a recording stream that sends to this server (for [`super::open`]).
    pub(crate) fn sink(self: &Arc<Self>) -> Box<dyn rerun::sink::LogSink> {
        Box::new(Shared(self.clone()))
    }

    /// Sends every message of the recording file `path` (its recordings and blueprints) to the
    /// browsers; a file that does not decode is an error naming it, and nothing after the
    /// first bad message is sent.
    pub fn send_file(&self, path: &Path) -> Result<Sent> {
        let file = std::fs::File::open(path).map_err(|e| crate::error::read_error("the recording", path, e))?;
        let bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
        if file.metadata().is_ok_and(|m| m.is_dir()) {
            return Err(crate::error::read_error(
                "the recording",
                path,
                std::io::Error::other("is a folder, not an .rrd file"),
            ));
        }
        let mut messages = 0;
        for msg in re_log_encoding::DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
            let msg: LogMsg =
                msg.map_err(|e| Error::NotARecording { path: path.to_path_buf(), source: Arc::new(e) })?;
            self.grpc.send(msg);
            messages += 1;
        }
        Ok(Sent { messages, bytes })
    }

    /// Waits (at most `timeout`) until the server has taken everything sent so far.
    pub fn flush(&self, timeout: Duration) -> Result<()> {
        self.grpc.flush_blocking(timeout).map_err(|e| Error::ViewerGone { source: Arc::new(e) })
    }
}

/// The sink of one recording stream: the server shared by every recording of a command
/// (the stream's sink is dropped with the stream; the server stays).
struct Shared(Arc<Server>);

impl rerun::sink::LogSink for Shared {
    fn send(&self, msg: LogMsg) {
        self.0.grpc.send(msg);
    }

    fn flush_blocking(&self, timeout: Duration) -> std::result::Result<(), rerun::sink::SinkFlushError> {
        self.0.grpc.flush_blocking(timeout)
    }

    fn default_batcher_config(&self) -> rerun::log::ChunkBatcherConfig {
        self.0.grpc.default_batcher_config()
    }
}

/// Binds `addr` for a moment: the address as bound (a port of 0 made a free one), or the
/// error of `flag` that says what stands in the way.
fn claim(addr: SocketAddr, flag: &str) -> Result<SocketAddr> {
    match TcpListener::bind(addr) {
        Ok(l) => l.local_addr().map_err(|e| start_error(flag, addr, &e.to_string())),
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => {
            Err(Error::PortInUse { flag: flag.to_string(), addr, source: Arc::new(e) })
        }
        Err(e) if e.kind() == std::io::ErrorKind::AddrNotAvailable => {
            Err(Error::NotThisMachine { addr: addr.ip(), source: Arc::new(e) })
        }
        Err(e) => Err(start_error(flag, addr, &e.to_string())),
    }
}

/// `s` with every byte but letters, digits and `-._~` written as `%XX` (a URL's query value).
fn percent_encoded(s: &str) -> String {
    s.bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

fn start_error(flag: &str, addr: SocketAddr, why: &str) -> Error {
    Error::ServerStart { flag: flag.to_string(), addr, reason: why.to_string() }
}

/// The address at which this machine reaches a server bound to `bind`: loopback for an
/// unspecified address, else the address itself.
fn reachable(bind: IpAddr) -> IpAddr {
    match bind {
        IpAddr::V4(a) if a.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(a) if a.is_unspecified() => IpAddr::V6(std::net::Ipv6Addr::LOCALHOST),
        a => a,
    }
}

/// The machine's addresses on its networks (no loopback, no IPv6 link-local), in the
/// order the system lists its interfaces.
#[cfg(unix)]
pub fn network_addresses() -> Vec<IpAddr> {
    let mut out = Vec::new();
    let mut list: *mut libc::ifaddrs = std::ptr::null_mut();
    // SAFETY: getifaddrs fills `list` with a linked list that freeifaddrs releases; every
    // pointer is checked for null before it is read, and the sockaddr is read as the
    // structure its family names.
    unsafe {
        if libc::getifaddrs(&mut list) != 0 {
            return out;
        }
        let mut p = list;
        while !p.is_null() {
            let a = (*p).ifa_addr;
            if !a.is_null() {
                match i32::from((*a).sa_family) {
                    libc::AF_INET => {
                        let sin = &*(a as *const libc::sockaddr_in);
                        out.push(IpAddr::V4(Ipv4Addr::from(u32::from_be(sin.sin_addr.s_addr))));
                    }
                    libc::AF_INET6 => {
                        let sin6 = &*(a as *const libc::sockaddr_in6);
                        out.push(IpAddr::V6(std::net::Ipv6Addr::from(sin6.sin6_addr.s6_addr)));
                    }
                    _ => {}
                }
            }
            p = (*p).ifa_next;
        }
        libc::freeifaddrs(list);
    }
    out.retain(|a| match a {
        IpAddr::V4(v) => !v.is_loopback() && !v.is_unspecified(),
        IpAddr::V6(v) => !v.is_loopback() && !v.is_unspecified() && (v.segments()[0] & 0xffc0) != 0xfe80,
    });
    out.dedup();
    out
}

/// The machine's addresses on its networks (not listed on this platform).
#[cfg(not(unix))]
pub fn network_addresses() -> Vec<IpAddr> {
    Vec::new()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_carry_the_stream_address() {
        let s = Server::start(Options { web_port: 0, grpc_port: 0, ..Options::default() }).unwrap();
        let o = s.options();
        assert!(o.web_port != 0 && o.grpc_port != 0 && o.web_port != o.grpc_port);
        assert_eq!(
            s.urls(),
            [format!("http://127.0.0.1:{}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{}%2Fproxy", o.web_port, o.grpc_port)]
        );
        assert!(!s.exposed());
        assert_eq!(
            s.url_for("::1".parse().unwrap()),
            format!("http://[::1]:{}/?url=rerun%2Bhttp%3A%2F%2F%5B%3A%3A1%5D%3A{}%2Fproxy", o.web_port, o.grpc_port)
        );
        // the ports are held: a second server on them is refused by name
        let again = Server::start(Options { web_port: 0, ..o }).unwrap_err();
        assert!(matches!(&again, Error::PortInUse { flag, .. } if flag == "--grpc-port"), "{again}");
        let same = Server::start(Options { web_port: 5000, grpc_port: 5000, ..o }).unwrap_err();
        assert!(matches!(same, Error::Usage(_)));
        // IPv6: the page and the stream at [::1]
        if std::net::TcpListener::bind("[::1]:0").is_ok() {
            let v6 = Server::start(Options { bind: "::1".parse().unwrap(), web_port: 0, grpc_port: 0, ..o }).unwrap();
            let u = &v6.urls()[0];
            assert!(u.starts_with("http://[::1]:") && u.contains("%5B%3A%3A1%5D"), "{u}");
            let port = v6.options().grpc_port;
            std::net::TcpStream::connect(("::1", port)).unwrap();
        }
    }
}
