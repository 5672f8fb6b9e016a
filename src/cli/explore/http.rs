//! Just enough HTTP/1.1 for a local page and its API: GET requests
//! without bodies, read with `httparse` into a fixed buffer under a
//! deadline, and responses with a known length written under a deadline.
//!
//! Every limit is checked before anything grows: the request head must fit
//! in [`MAX_HEAD`] bytes (one buffer, allocated once per connection), the
//! request target in [`MAX_TARGET`], and at most [`MAX_HEADERS`] headers.

use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// The largest request head (request line and headers): 8 KiB.
pub const MAX_HEAD: usize = 8 * 1024;
/// The longest request target (path and query): 4 KiB.
pub const MAX_TARGET: usize = 4 * 1024;
/// The most request headers.
pub const MAX_HEADERS: usize = 32;

/// A parsed request head.
#[derive(Debug, Clone)]
pub struct Head {
    /// The method, as sent (`GET`).
    pub method: String,
    /// The path, before any `?`.
    pub path: String,
    /// The raw query, after the `?` (empty without one).
    pub query: String,
    /// The `Host` header, if any.
    pub host: Option<String>,
    /// Whether the client allows another request on this connection.
    pub keep_alive: bool,
    /// Whether a body follows (`Content-Length` above 0 or any
    /// `Transfer-Encoding`): this server never reads one.
    pub has_body: bool,
}

/// A response: status, type, body and extra headers.
#[derive(Debug, Clone)]
pub struct Response {
    /// The status code.
    pub status: u16,
    /// The `Content-Type`.
    pub content_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
    /// Further headers.
    pub headers: Vec<(&'static str, String)>,
}

impl Response {
    /// A response with a body of some type.
    pub fn new(status: u16, content_type: &'static str, body: Vec<u8>) -> Self {
        Response {
            status,
            content_type,
            body,
            headers: Vec::new(),
        }
    }

    /// `{"error": message}` with a status.
    pub fn error(status: u16, message: &str) -> Self {
        let body = serde_json::json!({ "error": message }).to_string();
        Response::new(status, "application/json", body.into_bytes())
    }

    /// A JSON body.
    pub fn json(value: &serde_json::Value) -> Self {
        Response::new(200, "application/json", value.to_string().into_bytes())
    }

    /// The response with one more header.
    pub fn with(mut self, name: &'static str, value: impl Into<String>) -> Self {
        self.headers.push((name, value.into()));
        self
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        414 => "URI Too Long",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        505 => "HTTP Version Not Supported",
        _ => "Unknown",
    }
}

/// Why no request head could be read.
#[derive(Debug)]
pub enum ReadError {
    /// The client closed the connection, or sent nothing before the idle
    /// timeout: close quietly.
    Closed,
    /// A malformed, oversized or too slow request: send this, then close.
    Refuse(Response),
}

/// One client connection: the socket and its head buffer.
pub struct Conn {
    /// The socket.
    pub stream: TcpStream,
    buf: Vec<u8>,
    filled: usize,
}

impl Conn {
    /// Wraps an accepted socket; allocates the one head buffer.
    pub fn new(stream: TcpStream) -> Self {
        Conn {
            stream,
            buf: vec![0; MAX_HEAD],
            filled: 0,
        }
    }

    /// Reads the next request head. Waits up to `idle` for its first byte,
    /// then up to `deadline` for the whole head; a client that trickles
    /// bytes cannot hold the connection longer.
    pub fn read_head(&mut self, idle: Duration, deadline: Duration) -> Result<Head, ReadError> {
        let mut until = Instant::now() + idle;
        let mut started = self.filled > 0;
        if started {
            until = Instant::now() + deadline;
        }
        loop {
            if self.filled > 0 {
                if let Some(head) = self.try_parse()? {
                    return Ok(head);
                }
                if self.filled == MAX_HEAD {
                    let line_ends = self.buf.windows(2).any(|w| w == b"\r\n");
                    return Err(ReadError::Refuse(if line_ends {
                        Response::error(431, "request headers over 8 KiB")
                    } else {
                        Response::error(414, "request line over 8 KiB")
                    }));
                }
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(timeout(started));
            }
            if self.stream.set_read_timeout(Some(left)).is_err() {
                return Err(ReadError::Closed);
            }
            match self.stream.read(&mut self.buf[self.filled..]) {
                Ok(0) => return Err(ReadError::Closed),
                Ok(n) => {
                    if !started {
                        started = true;
                        until = Instant::now() + deadline;
                    }
                    self.filled += n;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    return Err(timeout(started));
                }
                Err(_) => return Err(ReadError::Closed),
            }
        }
    }

    /// Parses the buffer; `None` while the head is incomplete. Consumes the
    /// head's bytes, so a pipelined request stays for the next call.
    fn try_parse(&mut self) -> Result<Option<Head>, ReadError> {
        let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
        let mut req = httparse::Request::new(&mut headers);
        let used = match req.parse(&self.buf[..self.filled]) {
            Ok(httparse::Status::Complete(n)) => n,
            Ok(httparse::Status::Partial) => return Ok(None),
            Err(httparse::Error::TooManyHeaders) => {
                return Err(ReadError::Refuse(Response::error(
                    431,
                    &format!("more than {MAX_HEADERS} request headers"),
                )))
            }
            Err(e) => {
                return Err(ReadError::Refuse(Response::error(
                    400,
                    &format!("malformed request: {e}"),
                )))
            }
        };
        let target = req.path.unwrap_or("");
        if target.len() > MAX_TARGET {
            return Err(ReadError::Refuse(Response::error(
                414,
                &format!("request target over {MAX_TARGET} bytes"),
            )));
        }
        if !target.starts_with('/') {
            return Err(ReadError::Refuse(Response::error(
                400,
                "the request target must be a path starting with /",
            )));
        }
        let (path, query) = target.split_once('?').unwrap_or((target, ""));
        let header = |name: &str| {
            req.headers
                .iter()
                .find(|h| h.name.eq_ignore_ascii_case(name))
                .map(|h| String::from_utf8_lossy(h.value).trim().to_string())
        };
        let connection = header("connection")
            .unwrap_or_default()
            .to_ascii_lowercase();
        let version = req.version.unwrap_or(0);
        let keep_alive = if version == 1 {
            !connection.contains("close")
        } else {
            connection.contains("keep-alive")
        };
        let has_body = header("transfer-encoding").is_some()
            || header("content-length").is_some_and(|v| v != "0");
        let head = Head {
            method: req.method.unwrap_or("").to_string(),
            path: path.to_string(),
            query: query.to_string(),
            host: header("host"),
            keep_alive,
            has_body,
        };
        self.buf.copy_within(used..self.filled, 0);
        self.filled -= used;
        Ok(Some(head))
    }

    /// Whether the client has gone: it closed its side (a fetch the page
    /// aborted) or the socket failed. Data waiting to be read (a pipelined
    /// request) counts as still there.
    pub fn client_gone(&self) -> bool {
        if self.stream.set_nonblocking(true).is_err() {
            return true;
        }
        let mut probe = [0u8; 1];
        let gone = match self.stream.peek(&mut probe) {
            Ok(0) => true,
            Ok(_) => false,
            Err(e) => e.kind() != io::ErrorKind::WouldBlock,
        };
        gone || self.stream.set_nonblocking(false).is_err()
    }
}

fn timeout(started: bool) -> ReadError {
    if started {
        ReadError::Refuse(Response::error(408, "the request head came too slowly"))
    } else {
        ReadError::Closed
    }
}

/// Writes `resp` with every byte sent before `deadline` (from now), or
/// fails: a client that reads slowly cannot hold the connection longer.
pub fn write_response(
    stream: &mut TcpStream,
    resp: &Response,
    keep_alive: bool,
    deadline: Duration,
) -> io::Result<()> {
    let mut head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nConnection: {}\r\n\
         X-Content-Type-Options: nosniff\r\n",
        resp.status,
        reason(resp.status),
        resp.content_type,
        resp.body.len(),
        if keep_alive { "keep-alive" } else { "close" },
    );
    for (name, value) in &resp.headers {
        // Header values are ours, but never let one end the head early.
        let value: String = value.chars().filter(|c| !c.is_control()).collect();
        head.push_str(&format!("{name}: {value}\r\n"));
    }
    head.push_str("\r\n");
    let until = Instant::now() + deadline;
    write_until(stream, head.as_bytes(), until)?;
    write_until(stream, &resp.body, until)?;
    stream.flush()
}

/// Closes a connection without losing the response just written: stops
/// writing, then reads and discards what the client still sends (up to
/// 256 KiB, for at most `linger`) so that the close is not a reset that
/// could destroy the response before the client reads it.
pub fn linger_close(stream: &TcpStream, linger: Duration) {
    let _ = stream.shutdown(std::net::Shutdown::Write);
    let until = Instant::now() + linger;
    let mut sink = [0u8; 4096];
    let mut total = 0usize;
    let mut s = stream;
    while total < 256 << 10 {
        let left = until.saturating_duration_since(Instant::now());
        if left.is_zero() || s.set_read_timeout(Some(left)).is_err() {
            return;
        }
        match s.read(&mut sink) {
            Ok(0) | Err(_) => return,
            Ok(n) => total += n,
        }
    }
}

fn write_until(stream: &mut TcpStream, mut bytes: &[u8], until: Instant) -> io::Result<()> {
    while !bytes.is_empty() {
        let left = until.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        stream.set_write_timeout(Some(left))?;
        match stream.write(bytes) {
            Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
            Ok(n) => bytes = &bytes[n..],
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}
