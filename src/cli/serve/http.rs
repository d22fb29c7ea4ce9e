//! A small HTTP/1.1 server on std::net: bounded threads, bounded requests, timeouts.
//!
//! Why not a server crate: the light synchronous one (tiny_http 0.12) sets no socket timeouts,
//! reads header lines of any length and spawns a thread per connection, so a slow or hostile
//! client could hold the viewer; the asynchronous ones bring a runtime the viewer does not
//! need. Parsing is `httparse` (hyper's parser); this file only frames requests, with every
//! limit explicit (docs/viewer.md).

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Every bound the server puts on a connection.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Largest request line plus headers.
    pub header_bytes: usize,
    /// Largest body (a mesh upload).
    pub body_bytes: usize,
    /// Time allowed to receive one whole request once its first byte arrived.
    pub request_timeout: Duration,
    /// Time an idle kept-alive connection waits for its next request.
    pub idle_timeout: Duration,
    /// Time allowed to send one response.
    pub write_timeout: Duration,
    /// Connection threads (requests beyond them wait in a short queue, then get 503).
    pub threads: usize,
    /// Accepted connections waiting for a thread.
    pub queue: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            header_bytes: 16 * 1024,
            body_bytes: 32 << 20,
            request_timeout: Duration::from_secs(20),
            idle_timeout: Duration::from_secs(10),
            write_timeout: Duration::from_secs(30),
            threads: 16,
            queue: 64,
        }
    }
}

/// One parsed request.
#[derive(Debug)]
pub struct Request {
    /// `GET`, `POST`, ...
    pub method: String,
    /// The path without the query.
    pub path: String,
    /// The raw query (after `?`), empty if none.
    pub query: String,
    /// Headers, names in lower case.
    pub headers: Vec<(String, String)>,
    /// The body.
    pub body: Vec<u8>,
}

impl Request {
    /// The first header of this (lower-case) name.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// A response.
#[derive(Debug)]
pub struct Response {
    /// Status code.
    pub status: u16,
    /// Content type.
    pub content_type: &'static str,
    /// Extra headers.
    pub headers: Vec<(&'static str, String)>,
    /// Body.
    pub body: Vec<u8>,
}

impl Response {
    /// A response with a body.
    pub fn new(status: u16, content_type: &'static str, body: Vec<u8>) -> Response {
        Response {
            status,
            content_type,
            headers: Vec::new(),
            body,
        }
    }

    /// A JSON error object `{"error": sentence}`.
    pub fn error(status: u16, sentence: &str) -> Response {
        let body = serde_json::json!({ "error": sentence }).to_string();
        Response::new(status, "application/json", body.into_bytes())
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        409 => "Conflict",
        411 => "Length Required",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        501 => "Not Implemented",
        503 => "Service Unavailable",
        _ => "Status",
    }
}

fn write_response(s: &mut TcpStream, r: &Response, keep_alive: bool) -> std::io::Result<()> {
    let mut head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: {}\r\n",
        r.status,
        reason(r.status),
        r.content_type,
        r.body.len(),
        if keep_alive { "keep-alive" } else { "close" }
    );
    for (k, v) in &r.headers {
        head.push_str(k);
        head.push_str(": ");
        head.push_str(v);
        head.push_str("\r\n");
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes())?;
    s.write_all(&r.body)?;
    s.flush()
}

/// Why a request could not be read; each maps to the status it is answered with.
enum ReadError {
    /// The peer closed the connection (or stayed idle) between requests: no answer.
    Closed,
    /// Answer with this status and sentence, then close.
    Status(u16, String),
}

/// Reads one request. `buf` carries bytes already received past the previous request.
fn read_request(s: &mut TcpStream, buf: &mut Vec<u8>, lim: &Limits) -> Result<Request, ReadError> {
    let mut chunk = [0u8; 8192];
    // Wait for the first byte of the request with the idle timeout, then the rest with the
    // request deadline: a client sending one byte at a time cannot hold the thread longer.
    let mut deadline: Option<Instant> = if buf.is_empty() {
        None
    } else {
        Some(Instant::now() + lim.request_timeout)
    };
    let head_len = loop {
        let end = find_head_end(buf);
        if end.unwrap_or(buf.len()) > lim.header_bytes {
            return Err(ReadError::Status(
                431,
                format!("the request's headers exceed {} bytes", lim.header_bytes),
            ));
        }
        if let Some(n) = end {
            break n;
        }
        let wait = match deadline {
            None => lim.idle_timeout,
            Some(d) => d.saturating_duration_since(Instant::now()),
        };
        if wait.is_zero() {
            return Err(ReadError::Status(
                408,
                "the request was not received in time".into(),
            ));
        }
        let _ = s.set_read_timeout(Some(wait));
        match s.read(&mut chunk) {
            Ok(0) => return Err(ReadError::Closed),
            Ok(n) => {
                buf.extend_from_slice(&chunk[..n]);
                deadline.get_or_insert(Instant::now() + lim.request_timeout);
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                if deadline.is_none() {
                    return Err(ReadError::Closed);
                }
                return Err(ReadError::Status(
                    408,
                    "the request was not received in time".into(),
                ));
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return Err(ReadError::Closed),
        }
    };
    let deadline = deadline.unwrap_or_else(|| Instant::now() + lim.request_timeout);
    let mut hdrs = [httparse::EMPTY_HEADER; 64];
    let mut req = httparse::Request::new(&mut hdrs);
    match req.parse(&buf[..head_len]) {
        Ok(httparse::Status::Complete(_)) => {}
        Ok(httparse::Status::Partial) | Err(_) => {
            return Err(ReadError::Status(
                400,
                "the request is not well-formed HTTP/1.1".into(),
            ))
        }
    }
    let method = req.method.unwrap_or("").to_string();
    let target = req.path.unwrap_or("/");
    let (path, query) = match target.split_once('?') {
        Some((p, q)) => (p.to_string(), q.to_string()),
        None => (target.to_string(), String::new()),
    };
    let headers: Vec<(String, String)> = req
        .headers
        .iter()
        .map(|h| {
            (
                h.name.to_ascii_lowercase(),
                String::from_utf8_lossy(h.value).trim().to_string(),
            )
        })
        .collect();
    if headers.iter().any(|(n, _)| n == "transfer-encoding") {
        return Err(ReadError::Status(
            411,
            "chunked request bodies are not accepted; send Content-Length".into(),
        ));
    }
    let len = match headers.iter().find(|(n, _)| n == "content-length") {
        None => 0,
        Some((_, v)) => v.parse::<usize>().map_err(|_| {
            ReadError::Status(400, format!("the Content-Length `{v}` is not a number"))
        })?,
    };
    if len > lim.body_bytes {
        return Err(ReadError::Status(
            413,
            format!(
                "the request body is {len} bytes, more than the {} allowed",
                lim.body_bytes
            ),
        ));
    }
    buf.drain(..head_len);
    while buf.len() < len {
        let wait = deadline.saturating_duration_since(Instant::now());
        if wait.is_zero() {
            return Err(ReadError::Status(
                408,
                "the request body was not received in time".into(),
            ));
        }
        let _ = s.set_read_timeout(Some(wait));
        match s.read(&mut chunk) {
            Ok(0) => return Err(ReadError::Closed),
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(ReadError::Status(
                    408,
                    "the request body was not received in time".into(),
                ))
            }
            Err(_) => return Err(ReadError::Closed),
        }
    }
    let body: Vec<u8> = buf.drain(..len).collect();
    Ok(Request {
        method,
        path,
        query,
        headers,
        body,
    })
}

fn find_head_end(buf: &[u8]) -> Option<usize> {
    buf.windows(4).position(|w| w == b"\r\n\r\n").map(|p| p + 4)
}

fn serve_connection<H>(mut s: TcpStream, lim: &Limits, handler: &H)
where
    H: Fn(&Request) -> Response,
{
    let _ = s.set_nodelay(true);
    let _ = s.set_write_timeout(Some(lim.write_timeout));
    let mut buf = Vec::new();
    loop {
        match read_request(&mut s, &mut buf, lim) {
            Ok(req) => {
                let close = req
                    .header("connection")
                    .is_some_and(|v| v.eq_ignore_ascii_case("close"));
                let resp = handler(&req);
                if write_response(&mut s, &resp, !close).is_err() || close {
                    return;
                }
            }
            Err(ReadError::Closed) => return,
            Err(ReadError::Status(code, msg)) => {
                let _ = write_response(&mut s, &Response::error(code, &msg), false);
                return;
            }
        }
    }
}

/// Serves `listener` forever with `lim.threads` connection threads calling `handler`.
pub fn serve<H>(listener: TcpListener, lim: Limits, handler: Arc<H>)
where
    H: Fn(&Request) -> Response + Send + Sync + 'static,
{
    let (tx, rx): (SyncSender<TcpStream>, Receiver<TcpStream>) = sync_channel(lim.queue);
    let rx = Arc::new(Mutex::new(rx));
    for _ in 0..lim.threads.max(1) {
        let rx = Arc::clone(&rx);
        let h = Arc::clone(&handler);
        std::thread::spawn(move || loop {
            let next = match rx.lock() {
                Ok(r) => r.recv(),
                Err(_) => return,
            };
            match next {
                Ok(s) => serve_connection(s, &lim, &*h),
                Err(_) => return,
            }
        });
    }
    for conn in listener.incoming() {
        let Ok(s) = conn else { continue };
        match tx.try_send(s) {
            Ok(()) => {}
            Err(TrySendError::Full(mut s)) => {
                let _ = s.set_write_timeout(Some(Duration::from_secs(1)));
                let _ = write_response(
                    &mut s,
                    &Response::error(503, "the server is busy; try again"),
                    false,
                );
            }
            Err(TrySendError::Disconnected(_)) => return,
        }
    }
}
