//! `shadelab explore`'s server: a local page (embedded in the binary) and
//! the HTTP API it uses, on plain threads.
//!
//! - One accept thread hands each connection to its own short-lived
//!   thread, at most [`MAX_CONNECTIONS`] at once (beyond that: 503 at once).
//!   A connection thread only reads request heads (under deadlines, into
//!   a fixed buffer), parses and checks parameters and writes responses,
//!   so slow or malformed clients hold their own thread and nothing else.
//! - Renders run on a fixed set of workers fed by two bounded queues
//!   ([`pool`]): one worker per core for fast work (raster panels,
//!   previews), and all cores but one (at least one) for slow work (the
//!   reference and what is measured against it), at a lower priority and
//!   on one thread each, so the panels of a drag always find a worker and
//!   a core; a request that finds its queue full for
//!   [`QUEUE_WAIT`] gets 503. While it waits, the connection watches its
//!   client and cancels the job if the client goes away (the page aborts
//!   superseded fetches).
//! - A panic inside a job answers 500; the worker goes on.
//!
//! Limits, each checked before the memory it bounds is taken: request
//! head [`http::MAX_HEAD`], request target [`http::MAX_TARGET`], headers
//! [`http::MAX_HEADERS`]; image side [`api::MAX_SIDE`], triangles
//! [`api::MAX_TRIANGLES`], OBJ file size [`api::MAX_OBJ_BYTES`].
//! Bound to a loopback address, the server answers only requests whose
//! `Host` is a loopback name, so a web page elsewhere cannot reach it
//! through DNS rebinding.

pub mod api;
pub mod http;
pub mod pool;

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{anyhow, Context, Result};

use api::Shared;
use http::{linger_close, write_response, Conn, Head, ReadError, Response};
use pool::{Job, Pool};

/// Connections served at once; more get 503 and are closed.
pub const MAX_CONNECTIONS: usize = 256;
/// Requests on one kept-alive connection before it is closed.
pub const MAX_REQUESTS_PER_CONNECTION: usize = 1000;
/// How long a kept-alive connection may sit idle.
pub const IDLE: Duration = Duration::from_secs(5);
/// How long a request head may take from its first byte.
pub const HEAD_DEADLINE: Duration = Duration::from_secs(5);
/// How long a response may take to write.
pub const WRITE_DEADLINE: Duration = Duration::from_secs(10);
/// How long a request waits for room in a full queue before 503.
pub const QUEUE_WAIT: Duration = Duration::from_secs(10);
/// How often a waiting connection checks that its client is still there.
const WATCH: Duration = Duration::from_millis(15);
/// Stack of a connection thread: it parses, it does not render.
const CONNECTION_STACK: usize = 512 << 10;

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const STYLE_CSS: &str = include_str!("page/style.css");

/// What to serve, and where.
#[derive(Debug, Clone)]
pub struct Config {
    /// Host name or address to bind.
    pub host: String,
    /// Port (0 for any free one).
    pub port: u16,
    /// Folder whose `.obj` files may be used as meshes.
    pub mesh_dir: Option<PathBuf>,
    /// Fast-lane workers (0: one per core); slow-lane workers are all
    /// cores but one (at least one).
    pub workers: usize,
    /// Accept the hidden `panic` parameter of `/api/render` (tests only).
    pub test_hooks: bool,
    /// How long a kept-alive connection may sit idle ([`IDLE`]).
    pub idle: Duration,
    /// How long a request head may take from its first byte ([`HEAD_DEADLINE`]).
    pub head_deadline: Duration,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            host: "127.0.0.1".into(),
            port: 8077,
            mesh_dir: None,
            workers: 0,
            test_hooks: false,
            idle: IDLE,
            head_deadline: HEAD_DEADLINE,
        }
    }
}

/// A running server.
pub struct Server {
    addr: SocketAddr,
    loopback: bool,
    stopping: Arc<AtomicBool>,
    accept: Option<JoinHandle<()>>,
    pool: Arc<Pool>,
    workers: Vec<JoinHandle<()>>,
}

struct Ctx {
    shared: Arc<Shared>,
    pool: Arc<Pool>,
    loopback: bool,
    port: u16,
    idle: Duration,
    head_deadline: Duration,
}

impl Server {
    /// Binds and starts serving.
    ///
    /// # Errors
    ///
    /// A host that does not resolve, an address that cannot be bound, a
    /// `--mesh-dir` that is not a folder, or threads that cannot start.
    pub fn start(config: Config) -> Result<Server> {
        let mesh_dir = match &config.mesh_dir {
            None => None,
            Some(d) => {
                let c = d
                    .canonicalize()
                    .with_context(|| format!("--mesh-dir {}", d.display()))?;
                if !c.is_dir() {
                    return Err(anyhow!("--mesh-dir {}: not a folder", d.display()));
                }
                Some(c)
            }
        };
        let addrs: Vec<SocketAddr> = (config.host.as_str(), config.port)
            .to_socket_addrs()
            .with_context(|| format!("cannot resolve host {}", config.host))?
            .collect();
        let listener = TcpListener::bind(&addrs[..])
            .with_context(|| format!("cannot listen on {}:{}", config.host, config.port))?;
        let addr = listener.local_addr()?;
        let loopback = addr.ip().is_loopback();
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let fast = if config.workers == 0 {
            cores
        } else {
            config.workers
        };
        let slow = cores.saturating_sub(1).max(1);
        let shared = Arc::new(Shared::new(mesh_dir, config.test_hooks, 1));
        let pool = Pool::new();
        let mut worker_threads = pool.spawn_workers(pool::Lane::Fast, fast)?;
        worker_threads.extend(pool.spawn_workers(pool::Lane::Slow, slow)?);
        let stopping = Arc::new(AtomicBool::new(false));
        let ctx = Arc::new(Ctx {
            shared,
            pool: Arc::clone(&pool),
            loopback,
            port: addr.port(),
            idle: config.idle,
            head_deadline: config.head_deadline,
        });
        let stop = Arc::clone(&stopping);
        let accept = std::thread::Builder::new()
            .name("explore-accept".into())
            .spawn(move || accept_loop(listener, ctx, stop))?;
        Ok(Server {
            addr,
            loopback,
            stopping,
            accept: Some(accept),
            pool,
            workers: worker_threads,
        })
    }

    /// The bound address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Whether the server listens on a loopback address only.
    pub fn is_loopback(&self) -> bool {
        self.loopback
    }

    /// Stops accepting, lets the workers finish what is queued, and waits
    /// for them.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stopping.store(true, Ordering::SeqCst);
        // Wake the accept thread with a connection of our own.
        let ip = match self.addr.ip() {
            IpAddr::V4(a) if a.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
            IpAddr::V6(a) if a.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
            ip => ip,
        };
        let wake = SocketAddr::new(ip, self.addr.port());
        let _ = TcpStream::connect_timeout(&wake, Duration::from_secs(1));
        if let Some(a) = self.accept.take() {
            let _ = a.join();
        }
        self.pool.close();
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if self.accept.is_some() {
            self.shutdown();
        }
    }
}

/// The URL to print for a bound address (`[…]` around IPv6).
pub fn url(host: &str, addr: SocketAddr) -> String {
    if host.contains(':') {
        format!(
            "http://[{}]:{}/",
            host.trim_matches(['[', ']']),
            addr.port()
        )
    } else {
        format!("http://{host}:{}/", addr.port())
    }
}

/// Counts the connections being served; the slot is freed on drop.
struct Slot(Arc<AtomicUsize>);

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Connections waiting for their 503 at most; beyond, they are dropped.
const REJECT_QUEUE: usize = 256;

fn accept_loop(listener: TcpListener, ctx: Arc<Ctx>, stopping: Arc<AtomicBool>) {
    let active = Arc::new(AtomicUsize::new(0));
    // One thread answers the connections over the limit, so that their
    // lingering close never holds up accepting.
    let (reject, rejected) = mpsc::sync_channel::<TcpStream>(REJECT_QUEUE);
    let _ = std::thread::Builder::new()
        .name("explore-busy".into())
        .stack_size(CONNECTION_STACK)
        .spawn(move || {
            for s in rejected {
                busy(s);
            }
        });
    for stream in listener.incoming() {
        if stopping.load(Ordering::SeqCst) {
            break;
        }
        let Ok(stream) = stream else {
            // Out of file descriptors, say: let some connections finish.
            std::thread::sleep(Duration::from_millis(10));
            continue;
        };
        if active.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            active.fetch_sub(1, Ordering::SeqCst);
            let _ = reject.try_send(stream);
            continue;
        }
        let slot = Slot(Arc::clone(&active));
        let ctx = Arc::clone(&ctx);
        let spawned = std::thread::Builder::new()
            .name("explore-conn".into())
            .stack_size(CONNECTION_STACK)
            .spawn(move || {
                let _slot = slot;
                serve(&ctx, stream);
            });
        if spawned.is_err() {
            // The closure (and the slot with it) is dropped; the socket too.
            continue;
        }
    }
}

/// A quick 503 for a connection that cannot be served now: read what the
/// client sent (briefly), answer, close.
fn busy(stream: TcpStream) {
    let mut conn = Conn::new(stream);
    let _ = conn.read_head(Duration::from_millis(100), Duration::from_millis(100));
    let r = Response::error(503, "busy: too many connections").with("Retry-After", "1");
    if write_response(&mut conn.stream, &r, false, Duration::from_millis(200)).is_ok() {
        linger_close(&conn.stream, Duration::from_millis(100));
    }
}

fn serve(ctx: &Ctx, stream: TcpStream) {
    let _ = stream.set_nodelay(true);
    let mut conn = Conn::new(stream);
    for _ in 0..MAX_REQUESTS_PER_CONNECTION {
        let head = match conn.read_head(ctx.idle, ctx.head_deadline) {
            Ok(h) => h,
            Err(ReadError::Closed) => return,
            Err(ReadError::Refuse(r)) => {
                if write_response(&mut conn.stream, &r, false, WRITE_DEADLINE).is_ok() {
                    linger_close(&conn.stream, Duration::from_secs(1));
                }
                return;
            }
        };
        // A body is never read, so its bytes would be taken for the next
        // request: close after this one.
        let keep = head.keep_alive && !head.has_body;
        let Some(resp) = respond(ctx, &conn, &head) else {
            return;
        };
        if write_response(&mut conn.stream, &resp, keep, WRITE_DEADLINE).is_err() {
            return;
        }
        if !keep {
            linger_close(&conn.stream, Duration::from_secs(1));
            return;
        }
    }
}

/// Whether a `Host` header names this machine's loopback interface.
fn loopback_host(host: &str, port: u16) -> bool {
    let (name, p) = match host.rsplit_once(':') {
        Some((n, p)) if !n.is_empty() && !p.contains(']') => (n, Some(p)),
        _ => (host, None),
    };
    if p.is_some_and(|p| p != port.to_string()) {
        return false;
    }
    let name = name.trim_start_matches('[').trim_end_matches(']');
    name.eq_ignore_ascii_case("localhost")
        || name.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

fn static_page(path: &str) -> Option<Response> {
    let page = |ty, body: &str| Response::new(200, ty, body.as_bytes().to_vec());
    Some(match path {
        "/" | "/index.html" => page("text/html; charset=utf-8", INDEX_HTML).with(
            "Content-Security-Policy",
            "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; \
             connect-src 'self'; frame-ancestors 'none'",
        ),
        "/app.js" => page("text/javascript; charset=utf-8", APP_JS),
        "/style.css" => page("text/css; charset=utf-8", STYLE_CSS),
        "/favicon.ico" => Response::new(204, "image/x-icon", Vec::new()),
        _ => return None,
    })
}

/// The response to one request; `None` if its client went away first.
fn respond(ctx: &Ctx, conn: &Conn, head: &Head) -> Option<Response> {
    let api = matches!(
        head.path.as_str(),
        "/api/render" | "/api/figures" | "/api/heatmap" | "/api/sheet"
    );
    let known = api || head.path == "/api/info" || static_page(&head.path).is_some();
    if !known {
        return Some(Response::error(
            404,
            &format!("no such page: {}", clip_path(&head.path)),
        ));
    }
    if head.method != "GET" {
        return Some(
            Response::error(
                405,
                &format!("method {} is not allowed: use GET", clip_path(&head.method)),
            )
            .with("Allow", "GET"),
        );
    }
    if ctx.loopback
        && !head
            .host
            .as_deref()
            .is_none_or(|h| loopback_host(h, ctx.port))
    {
        return Some(Response::error(
            403,
            "this server answers requests to its loopback address only",
        ));
    }
    if head.has_body {
        return Some(Response::error(400, "a GET request has no body"));
    }
    if head.path == "/api/info" {
        return Some(api::info(&ctx.shared));
    }
    if !api {
        return static_page(&head.path);
    }
    let req = match api::parse(&ctx.shared, &head.path, &head.query) {
        Ok(r) => r,
        Err(api::ApiError::Bad(m)) => return Some(Response::error(400, &m)),
        Err(api::ApiError::Cancelled) => return None,
    };
    let lane = req.lane(&head.path);
    let (tx, rx) = mpsc::channel();
    let cancelled = Arc::new(AtomicBool::new(false));
    let job = Job {
        lane,
        cancelled: Arc::clone(&cancelled),
        work: req.into_work(Arc::clone(&ctx.shared), &head.path),
        reply: tx,
    };
    if ctx.pool.submit(job, QUEUE_WAIT).is_err() {
        return Some(
            Response::error(503, "busy: the render queue is full").with("Retry-After", "1"),
        );
    }
    loop {
        match rx.recv_timeout(WATCH) {
            Ok(r) => return Some(r),
            Err(RecvTimeoutError::Timeout) => {
                if conn.client_gone() {
                    cancelled.store(true, Ordering::Relaxed);
                    return None;
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Some(Response::error(503, "the server is stopping"))
            }
        }
    }
}

/// A request path or method for a message: escaped and at most 200 bytes.
fn clip_path(s: &str) -> String {
    let mut end = s.len().min(200);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    shadelab::error::escape(&s[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_hosts() {
        assert!(loopback_host("127.0.0.1:8077", 8077));
        assert!(loopback_host("localhost:8077", 8077));
        assert!(loopback_host("[::1]:8077", 8077));
        assert!(loopback_host("localhost", 8077));
        assert!(!loopback_host("localhost:80", 8077));
        assert!(!loopback_host("evil.example:8077", 8077));
        assert!(!loopback_host("192.168.1.2:8077", 8077));
    }
}
