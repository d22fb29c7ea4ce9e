//! `shadesim serve`: the viewer, a local web page beside an HTTP API (docs/viewer.md).

pub mod api;
pub mod http;

use std::io::Write;
use std::net::{IpAddr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;

use api::{ApiError, State};
use http::{Limits, Request, Response};

use super::common::{load_device, load_scene, SceneArgs};

/// Arguments of `serve`.
#[derive(Args, Debug)]
pub struct ServeArgs {
    /// TCP port (0: any free port; the URL printed says which).
    #[arg(long, default_value_t = 7878)]
    port: u16,
    /// Address to listen on. Anything but a loopback address exposes the viewer to the network.
    #[arg(long, default_value = "127.0.0.1")]
    bind: IpAddr,
    /// The scene the page opens with: a built-in name, a scene .json or a mesh file.
    #[arg(long)]
    scene: Option<String>,
    /// The device the page opens with (default: the built-in hw/midline4.json).
    #[arg(long)]
    hw: Option<PathBuf>,
}

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const STYLE_CSS: &str = include_str!("page/style.css");

/// The page may load only its own scripts, styles and images: no CDN, no inline script.
const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob:; connect-src 'self'; form-action 'none'; frame-ancestors 'none'; base-uri 'none'";

/// Runs `serve` (until killed).
pub fn run(a: &ServeArgs) -> Result<i32> {
    #[cfg(unix)]
    // SAFETY: ignoring SIGPIPE before any thread exists; a browser closing a connection while
    // a response is written must end that response (EPIPE), not the server.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
    let start = match &a.scene {
        None => None,
        Some(s) => {
            let scene = load_scene(&SceneArgs {
                scene: s.clone(),
                size: None,
            })?;
            Some((s.clone(), scene))
        }
    };
    let start_hw = match &a.hw {
        None => None,
        Some(p) => {
            let d = load_device(Some(p))?;
            let name = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "device".into());
            Some((name, d))
        }
    };
    let state = Arc::new(State::new(start, start_hw)?);
    let addr = SocketAddr::new(a.bind, a.port);
    let listener = TcpListener::bind(addr).with_context(|| format!("cannot listen on {addr}"))?;
    let local = listener
        .local_addr()
        .context("cannot read the listening address")?;
    let shown = match local.ip() {
        IpAddr::V6(ip) => format!("[{ip}]"),
        IpAddr::V4(ip) => ip.to_string(),
    };
    println!(
        "shadesim viewer: http://{shown}:{}/  (Ctrl-C stops it)",
        local.port()
    );
    if !a.bind.is_loopback() {
        eprintln!(
            "warning: listening on {} exposes the viewer to the network (it has no authentication)",
            a.bind
        );
    }
    let _ = std::io::stdout().flush();
    let port = local.port();
    let handler = Arc::new(move |r: &Request| handle(&state, port, r));
    http::serve(listener, Limits::default(), handler);
    Ok(0)
}

/// True when `host` (a Host header or an origin's host part) names this server by an IP
/// literal or `localhost` with its port. A DNS name that resolves here is refused: that is
/// exactly what a rebinding attack sends.
pub fn host_allowed(host: &str, port: u16) -> bool {
    let (name, p) = match host.rsplit_once(':') {
        Some((n, p)) if !n.is_empty() && !p.contains(']') => (n, p),
        _ => return false,
    };
    if p.parse::<u16>() != Ok(port) {
        return false;
    }
    if name.eq_ignore_ascii_case("localhost") {
        return true;
    }
    let bare = name
        .strip_prefix('[')
        .and_then(|n| n.strip_suffix(']'))
        .unwrap_or(name);
    if bare.contains(':') && !name.starts_with('[') {
        return false;
    }
    bare.parse::<IpAddr>().is_ok()
}

fn refused(why: &str) -> Response {
    Response::error(403, why)
}

/// Checks where a request comes from: its Host, its Origin and the browser's cross-site mark.
fn check_origin(r: &Request, port: u16) -> Result<(), Response> {
    match r.header("host") {
        Some(h) if host_allowed(h, port) => {}
        Some(_) => {
            return Err(refused(
                "the Host header does not name this server (open it by its address, e.g. http://127.0.0.1:PORT/)",
            ))
        }
        None => return Err(refused("the request has no Host header")),
    }
    if let Some(o) = r.header("origin") {
        let ok = o
            .strip_prefix("http://")
            .is_some_and(|h| host_allowed(h, port));
        if !ok {
            return Err(refused(
                "the request comes from another site's page (its Origin is not this server)",
            ));
        }
    }
    if r.header("sec-fetch-site") == Some("cross-site") {
        return Err(refused("the request comes from another site's page"));
    }
    Ok(())
}

fn api_error(e: ApiError) -> Response {
    Response::error(e.status, &e.sentence)
}

fn json_response(v: &serde_json::Value) -> Response {
    Response::new(200, "application/json", v.to_string().into_bytes())
}

fn handle(state: &State, port: u16, r: &Request) -> Response {
    if let Err(resp) = check_origin(r, port) {
        return resp;
    }
    let get = r.method == "GET" || r.method == "HEAD";
    let mut resp = match (r.path.as_str(), get) {
        ("/" | "/index.html", true) => {
            let mut p = Response::new(200, "text/html; charset=utf-8", INDEX_HTML.into());
            p.headers.push(("Content-Security-Policy", CSP.into()));
            p
        }
        ("/app.js", true) => Response::new(200, "text/javascript; charset=utf-8", APP_JS.into()),
        ("/style.css", true) => Response::new(200, "text/css; charset=utf-8", STYLE_CSS.into()),
        ("/api/scenes", true) => json_response(&state.scenes_json()),
        ("/api/render" | "/api/stats", true) => {
            let job = match state.job(&r.query) {
                Ok(j) => j,
                Err(e) => return api_error(e),
            };
            state.announce(&job);
            match state.rendered(&job) {
                Err(e) => api_error(e),
                Ok(out) if r.path == "/api/render" => {
                    let mut p = Response::new(200, "image/png", out.png.clone());
                    p.headers.push(("X-Image-Hash", out.hash.clone()));
                    p
                }
                Ok(out) => Response::new(200, "application/json", out.stats.clone()),
            }
        }
        ("/api/compare", true) => match state.compare(&r.query, false) {
            Ok(b) => Response::new(200, "application/json", b),
            Err(e) => api_error(e),
        },
        ("/api/diff", true) => match state.compare(&r.query, true) {
            Ok(b) => Response::new(200, "image/png", b),
            Err(e) => api_error(e),
        },
        ("/api/scene", false) if r.method == "POST" => match state.upload(&r.query, &r.body) {
            Ok(v) => json_response(&v),
            Err(e) => api_error(e),
        },
        (
            "/" | "/index.html" | "/app.js" | "/style.css" | "/api/scenes" | "/api/render"
            | "/api/stats" | "/api/compare" | "/api/diff",
            false,
        )
        | ("/api/scene", true) => {
            Response::error(405, &format!("{} is not allowed on {}", r.method, r.path))
        }
        _ => Response::error(
            404,
            &format!("{} is not a page or API of the viewer", r.path),
        ),
    };
    if r.method == "HEAD" {
        resp.body.clear();
    }
    resp
}

#[cfg(test)]
mod tests {
    use super::host_allowed;

    #[test]
    fn hosts() {
        assert!(host_allowed("127.0.0.1:80", 80));
        assert!(host_allowed("localhost:80", 80));
        assert!(host_allowed("[::1]:80", 80));
        assert!(!host_allowed("127.0.0.1:81", 80));
        assert!(!host_allowed("127.0.0.1", 80));
        assert!(!host_allowed("evil.example:80", 80));
        assert!(!host_allowed("127.0.0.1.evil.example:80", 80));
        assert!(!host_allowed("::1:80", 80));
        assert!(!host_allowed(":80", 80));
    }
}
