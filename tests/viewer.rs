//! `shadesim serve`: the page driven in headless Chromium over the DevTools protocol, and a
//! bounded load test of the API with hostile uploads and foreign origins.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use shadesim::metrics::Image;
use shadesim::scene::load::{parse_mesh, MeshFormat};

/// A running `shadesim serve --port 0`, stopped on drop.
struct Server {
    child: Child,
    addr: String,
}

impl Server {
    fn start() -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_shadesim"))
            .args(["serve", "--port", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("shadesim serve starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .unwrap_or_else(|| panic!("serve printed no URL: {line:?}"));
        let addr = url
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .to_string();
        assert!(addr.starts_with("127.0.0.1:"), "bound to loopback: {addr}");
        Server { child, addr }
    }

    fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A response: status, headers (lower-case names) and body.
struct Resp {
    status: u16,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Resp {
    fn header(&self, n: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == n)
            .map(|(_, v)| v.as_str())
    }
    fn error(&self) -> String {
        let v: Value = serde_json::from_slice(&self.body).unwrap_or_else(|_| {
            panic!(
                "status {} body is not JSON: {:?}",
                self.status,
                String::from_utf8_lossy(&self.body)
            )
        });
        v["error"].as_str().expect("an error sentence").to_string()
    }
}

/// One HTTP/1.1 request on its own connection.
fn http(addr: &str, method: &str, target: &str, headers: &[(&str, &str)], body: &[u8]) -> Resp {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    let mut req = format!("{method} {target} HTTP/1.1\r\nConnection: close\r\n");
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        req.push_str(&format!("Host: {addr}\r\n"));
    }
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    req.push_str(&format!("Content-Length: {}\r\n\r\n", body.len()));
    s.write_all(req.as_bytes()).unwrap();
    // The server may answer (413) before reading a large body; a failed write is fine then.
    let _ = s.write_all(body);
    // Read the head, then Content-Length bytes (a server may keep the connection open).
    let mut raw = Vec::new();
    let mut chunk = [0u8; 65536];
    let end = loop {
        if let Some(p) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            break p;
        }
        match s.read(&mut chunk) {
            Ok(0) | Err(_) => panic!("no response head: {:?}", String::from_utf8_lossy(&raw)),
            Ok(n) => raw.extend_from_slice(&chunk[..n]),
        }
    };
    let len = String::from_utf8_lossy(&raw[..end]).lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim()
            .eq_ignore_ascii_case("content-length")
            .then(|| v.trim().parse::<usize>().ok())?
    });
    while raw.len() < end + 4 + len.unwrap_or(usize::MAX) {
        match s.read(&mut chunk) {
            Ok(0) | Err(_) => break,
            Ok(n) => raw.extend_from_slice(&chunk[..n]),
        }
    }
    let head = String::from_utf8_lossy(&raw[..end]).to_string();
    let mut lines = head.split("\r\n");
    let status: u16 = lines
        .next()
        .unwrap()
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    Resp {
        status,
        headers,
        body: raw[end + 4..].to_vec(),
    }
}

fn get(addr: &str, target: &str) -> Resp {
    http(addr, "GET", target, &[], &[])
}

/// A seeded xorshift generator: the load test's requests are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<'a>(&mut self, v: &[&'a str]) -> &'a str {
        v[self.below(v.len() as u64) as usize]
    }
}

/// Random valid render parameters.
fn random_query(r: &mut Rng) -> String {
    let model = r.pick(&["ideal", "reference", "reference", "device"]);
    let method = if model == "ideal" {
        r.pick(&["flat", "gouraud", "phong"])
    } else {
        r.pick(&["flat", "gouraud", "phong", "adaptive"])
    };
    let side = 32 + r.below(160);
    let light = loop {
        let l = [
            r.unit() * 2.0 - 1.0,
            r.unit() * 2.0 - 1.0,
            r.unit() * 2.0 - 1.0,
        ];
        if l.iter().map(|x| x * x).sum::<f64>() > 0.01 {
            break l;
        }
    };
    format!(
        "scene={}&model={model}&method={method}&normalize={}&classifier={}&hw={}&pow={}&size={side}x{}&n={}&ka={:.2}&kd={:.2}&ks={:.2}&ia={},{},{}&ii={},{},{}&light={:.3},{:.3},{:.3}&rotate={},{}",
        r.pick(&["teapot", "sphere", "icosphere", "cube", "torus", "highlight"]),
        if model == "ideal" {
            r.pick(&["exact", "znorm", "slerp"])
        } else {
            r.pick(&["exact", "znorm"])
        },
        r.pick(&["thesis", "cone"]),
        r.pick(&["midline4", "parallel4", "pipelined", "iterative", "baseline"]),
        r.pick(&["exact", "square_multiply", "table", "table:8"]),
        32 + r.below(160),
        1 + r.below(400),
        r.unit(),
        r.unit(),
        r.unit(),
        r.below(256),
        r.below(256),
        r.below(256),
        r.below(256),
        r.below(256),
        r.below(256),
        light[0],
        light[1],
        light[2],
        r.below(360),
        r.below(180) as i64 - 90,
    )
}

/// Every file of the hostile corpus and the invalid models.
fn hostile_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = Vec::new();
    for d in ["tests/corpus", "tests/data/models/invalid"] {
        for e in std::fs::read_dir(root.join(d)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x != "md") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

fn enc(s: &str) -> String {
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

#[test]
fn load_hostile_uploads_and_foreign_origins() {
    let srv = Server::start();
    let addr = srv.addr.clone();
    // A client that starts a request and never finishes it is answered 408 and dropped.
    let slow = {
        let addr = addr.clone();
        std::thread::spawn(move || {
            let mut s = TcpStream::connect(&addr).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
            write!(s, "GET / HTTP/1.1\r\nHost: {addr}\r\n").unwrap();
            let t0 = Instant::now();
            let mut head = [0u8; 12];
            s.read_exact(&mut head).unwrap();
            assert_eq!(&head, b"HTTP/1.1 408");
            let waited = t0.elapsed().as_secs_f64();
            assert!((15.0..40.0).contains(&waited), "timed out after {waited} s");
        })
    };
    // Several clients at once, each with its own seeded stream of valid renders.
    let threads: Vec<_> = (0..4u64)
        .map(|t| {
            let addr = addr.clone();
            std::thread::spawn(move || {
                let mut r = Rng(0x9e37_79b9_7f4a_7c15 ^ (t + 1).wrapping_mul(0x1234_5678_9abc));
                for i in 0..80 {
                    let q = random_query(&mut r);
                    let path = if i % 5 == 4 {
                        "/api/stats"
                    } else {
                        "/api/render"
                    };
                    let resp = get(&addr, &format!("{path}?{q}"));
                    assert_eq!(
                        resp.status,
                        200,
                        "{path}?{q}: {}",
                        String::from_utf8_lossy(&resp.body)
                    );
                    if path == "/api/render" {
                        assert_eq!(resp.header("content-type"), Some("image/png"));
                        Image::decode_png(&resp.body, Path::new("response")).expect("a PNG");
                    } else {
                        let v: Value = serde_json::from_slice(&resp.body).unwrap();
                        assert!(v["render_seconds"].as_f64().unwrap() >= 0.0);
                    }
                }
            })
        })
        .collect();
    // Meanwhile the hostile uploads: each answered exactly as the loader answers.
    for p in hostile_files() {
        let bytes = std::fs::read(&p).unwrap();
        let name = p.file_name().unwrap().to_str().unwrap();
        let resp = http(
            &addr,
            "POST",
            &format!("/api/scene?name={}", enc(name)),
            &[],
            &bytes,
        );
        let expect = MeshFormat::from_path(&p)
            .map(|f| parse_mesh(&bytes, f, name).map(|_| ()))
            .expect("corpus files have mesh extensions");
        match expect {
            Err(e) => {
                assert_eq!(resp.status, 400, "{name}");
                assert_eq!(resp.error(), e.to_string(), "{name}: the loader's sentence");
            }
            Ok(()) => assert!(
                resp.status == 200 || resp.status == 400,
                "{name}: {}",
                resp.status
            ),
        }
        if resp.status == 400 {
            assert!(!resp.error().contains('\n'), "{name}: one line");
        }
    }
    for t in threads {
        t.join().expect("a client thread");
    }

    // Bad parameters: one sentence each, as 400.
    for (q, word) in [
        ("model=gpu", "model"),
        ("method=phong&method=flat", "twice"),
        ("size=0x0", "size"),
        ("size=4096x4096", "at most"),
        ("n=abc", "n"),
        ("ka=1.5", "ka"),
        ("ia=1,2", "ia"),
        ("light=0,0,0", "light"),
        ("pow=table:40", "table_bits"),
        ("hw=..%2Fhw%2Fmidline4.json", "hw"),
        ("scene=%2Fetc%2Fpasswd", "scene"),
        ("scene=tests/data/models/box.obj", "scene"),
        ("model=ideal&method=adaptive", "adaptive"),
        ("model=reference&normalize=slerp", "slerp"),
        ("model=device&normalize=slerp", "slerp"),
        ("vcd_window=9..3", "vcd_window"),
        ("file=x", "unknown"),
        ("rotate=1e9,0", "rotate"),
        ("ka=%ZZ", "escape"),
    ] {
        let r = get(&addr, &format!("/api/render?{q}"));
        assert_eq!(r.status, 400, "{q}");
        let e = r.error();
        assert!(e.contains(word), "{q}: {e}");
        assert!(!e.contains('\n'), "{q}: one line");
    }

    // A foreign Host (DNS rebinding) and a foreign Origin are refused; the own ones pass.
    let evil_host = http(
        &addr,
        "GET",
        "/api/scenes",
        &[("Host", "evil.example:80")],
        &[],
    );
    assert_eq!(evil_host.status, 403);
    let port = addr.rsplit(':').next().unwrap();
    let rebound = format!("attacker.example:{port}");
    assert_eq!(
        http(&addr, "GET", "/", &[("Host", &rebound)], &[]).status,
        403
    );
    let evil_origin = http(
        &addr,
        "POST",
        "/api/scene?name=a.obj",
        &[("Origin", "http://evil.example")],
        b"v 0 0 0\n",
    );
    assert_eq!(evil_origin.status, 403);
    assert_eq!(
        http(
            &addr,
            "GET",
            "/api/render?size=8x8",
            &[("Sec-Fetch-Site", "cross-site")],
            &[]
        )
        .status,
        403
    );
    let own = format!("http://{addr}");
    let localhost = format!("localhost:{port}");
    assert_eq!(
        http(
            &addr,
            "GET",
            "/api/render?size=8x8",
            &[("Origin", &own), ("Host", &localhost)],
            &[]
        )
        .status,
        200
    );

    // Bounded requests: headers and bodies over the limits are refused before being read.
    let long = "x".repeat(20_000);
    assert_eq!(
        http(&addr, "GET", "/", &[("X-Long", &long)], &[]).status,
        431
    );
    let mut s = TcpStream::connect(&addr).unwrap();
    write!(
        s,
        "POST /api/scene?name=a.obj HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 999999999\r\n\r\n"
    )
    .unwrap();
    let mut head = [0u8; 12];
    s.read_exact(&mut head).unwrap();
    assert_eq!(&head, b"HTTP/1.1 413");

    // The page's assets come from the binary and name no other site (no CDN).
    for path in ["/", "/app.js", "/style.css"] {
        let r = get(&addr, path);
        assert_eq!(r.status, 200, "{path}");
        let text = String::from_utf8_lossy(&r.body).to_string();
        assert!(
            !text.contains("http:") && !text.contains("https:") && !text.contains("//cdn"),
            "{path}"
        );
    }
    assert!(get(&addr, "/")
        .header("content-security-policy")
        .is_some_and(|c| c.contains("default-src 'none'")));

    // The server still answers, and the valid uploads render.
    let scenes = get(&addr, "/api/scenes");
    assert_eq!(scenes.status, 200);
    let box_obj =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/models/box.obj"))
            .unwrap();
    let up = http(&addr, "POST", "/api/scene?name=box.obj", &[], &box_obj);
    assert_eq!(up.status, 200, "{}", String::from_utf8_lossy(&up.body));
    let id = serde_json::from_slice::<Value>(&up.body).unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let r = get(
        &addr,
        &format!("/api/render?scene={id}&model=device&size=64x64"),
    );
    assert_eq!(r.status, 200);
    let a = enc("model=ideal&size=64x64");
    let b = enc("model=reference&size=64x64");
    let c = get(&addr, &format!("/api/compare?a={a}&b={b}"));
    assert_eq!(c.status, 200);
    let c: Value = serde_json::from_slice(&c.body).unwrap();
    assert!(c["nmse"].as_f64().unwrap() > 0.0);
    assert!(c["verdict"].is_string());
    let d = get(&addr, &format!("/api/diff?a={a}&b={b}"));
    assert_eq!(d.header("content-type"), Some("image/png"));
    slow.join().expect("the slow client");
}

// ---- headless Chromium over the DevTools protocol ----

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// A DevTools connection to one page.
struct Cdp {
    ws: tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>,
    next: u64,
}

impl Cdp {
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let id = self.next;
        let msg = json!({"id": id, "method": method, "params": params}).to_string();
        self.ws
            .send(tungstenite::Message::Text(msg.into()))
            .expect("send to chromium");
        loop {
            let m = self.ws.read().expect("read from chromium");
            let tungstenite::Message::Text(t) = m else {
                continue;
            };
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            if v["id"].as_u64() == Some(id) {
                if let Some(e) = v.get("error") {
                    panic!("{method}: {e}");
                }
                return v["result"].clone();
            }
        }
    }

    /// Evaluates `expr` in the page (awaiting a promise) and returns its value.
    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "awaitPromise": true, "returnByValue": true}),
        );
        if let Some(e) = r.get("exceptionDetails") {
            panic!("{expr}: {e}");
        }
        r["result"]["value"].clone()
    }

    /// Polls `cond` until it is true.
    fn wait(&mut self, cond: &str, what: &str) {
        let t0 = Instant::now();
        while self.eval(cond) != json!(true) {
            if t0.elapsed() > Duration::from_secs(120) {
                let errs = self.eval("JSON.stringify(window.viewer && viewer.errors)");
                panic!("timed out waiting for {what}; page errors: {errs}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn settle(&mut self) {
        self.wait(
            "!!window.viewer && viewer.seq > 0 && viewer.settled === viewer.seq",
            "the panes and their comparison",
        );
    }
}

fn b64decode(s: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a' + 26) as u32,
            b'0'..=b'9' => (c - b'0' + 52) as u32,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64"),
        }
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=' && c != b'\n').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let mut acc = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            acc |= val(c) << (18 - 6 * i);
        }
        let n = chunk.len() * 6 / 8;
        for i in 0..n {
            out.push((acc >> (16 - 8 * i)) as u8);
        }
    }
    out
}

/// Hashes the pixels each pane's <img> shows (drawn into a canvas), and counts the lit ones.
const PIXELS_JS: &str = r#"(() => {
  const h = (img) => {
    const c = document.createElement('canvas');
    c.width = img.naturalWidth; c.height = img.naturalHeight;
    const g = c.getContext('2d'); g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let x = 2166136261, lit = 0;
    for (let i = 0; i < d.length; i++) { x ^= d[i]; x = Math.imul(x, 16777619) >>> 0; }
    for (let i = 0; i < d.length; i += 4) if (d[i] | d[i + 1] | d[i + 2]) lit++;
    return { hash: x, lit, w: c.width, h: c.height };
  };
  return { a: h(document.querySelector('#pane-A img.render')),
           b: h(document.querySelector('#pane-B img.render')),
           nmse: viewer.compare && viewer.compare.nmse };
})()"#;

fn set_value(cdp: &mut Cdp, sel: &str, value: &str, event: &str) {
    cdp.eval(&format!(
        "(() => {{ const e = document.querySelector({sel:?}); e.value = {value:?}; e.dispatchEvent(new Event({event:?})); return e.value; }})()"
    ));
}

fn set_file(cdp: &mut Cdp, path: &Path) {
    let doc = cdp.call("DOM.getDocument", json!({}));
    let root = doc["root"]["nodeId"].as_u64().unwrap();
    let node = cdp.call(
        "DOM.querySelector",
        json!({"nodeId": root, "selector": "#upload"}),
    )["nodeId"]
        .as_u64()
        .unwrap();
    cdp.call(
        "DOM.setFileInputFiles",
        json!({"files": [path.to_str().unwrap()], "nodeId": node}),
    );
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

#[test]
fn page_in_headless_chromium() {
    let Some(browser) = chromium() else {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!("chromium is required in CI (apt-get install chromium)");
        }
        eprintln!("skipped: chromium is not installed (apt-get install chromium)");
        return;
    };
    let srv = Server::start();
    let tmp =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("viewer-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let mut child = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--window-size=1600,1200",
            "--remote-debugging-port=0",
        ])
        .arg(format!("--user-data-dir={}", tmp.join("profile").display()))
        .arg("about:blank")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chromium starts");
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(p) = line.find("ws://") {
                let _ = tx.send(line[p..].trim().to_string());
            }
        }
    });
    let browser_ws = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("chromium prints its DevTools address");
    // ws://127.0.0.1:PORT/devtools/browser/ID → the page target's endpoint on the same port.
    let hostport = browser_ws
        .trim_start_matches("ws://")
        .split('/')
        .next()
        .unwrap()
        .to_string();
    let list = http(&hostport, "GET", "/json/list", &[], &[]);
    let targets: Value = serde_json::from_slice(&list.body).unwrap();
    let page_ws = targets
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["type"] == "page")
        .and_then(|t| t["webSocketDebuggerUrl"].as_str())
        .expect("a page target")
        .to_string();
    let (ws, _) = tungstenite::connect(page_ws.as_str()).expect("DevTools websocket");
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(180))).unwrap();
    }
    let mut cdp = Cdp { ws, next: 0 };
    cdp.call(
        "Emulation.setDeviceMetricsOverride",
        json!({"width": 1600, "height": 1250, "deviceScaleFactor": 1, "mobile": false}),
    );
    cdp.call("Page.navigate", json!({"url": srv.url()}));

    // Both panes show the default scene as soon as the page loads.
    let t_start = Instant::now();
    cdp.settle();
    eprintln!(
        "first images after {:.1} s",
        t_start.elapsed().as_secs_f64()
    );
    let first = cdp.eval(PIXELS_JS);
    for p in ["a", "b"] {
        assert_eq!(first[p]["w"], 512, "{first}");
        assert!(
            first[p]["lit"].as_u64().unwrap() > 10_000,
            "pane {p} shows the teapot: {first}"
        );
    }
    assert!(first["nmse"].as_f64().is_some(), "{first}");
    assert_eq!(
        cdp.eval("document.querySelector('#pane-B .tris').textContent.includes('Gouraud')"),
        json!(true)
    );

    // Move a slider: the images (their pixels' hash) and the NMSE change.
    set_value(&mut cdp, "#s-n", "12", "input");
    cdp.settle();
    let moved = cdp.eval(PIXELS_JS);
    assert_ne!(first["a"]["hash"], moved["a"]["hash"], "pane A changed");
    assert_ne!(first["b"]["hash"], moved["b"]["hash"], "pane B changed");
    assert_ne!(first["nmse"], moved["nmse"], "the NMSE changed");

    // Drag the model: both panes turn.
    let img = cdp.eval(
        "(() => { const r = document.querySelector('#pane-A img.render').getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; })()",
    );
    let (x, y) = (img[0].as_f64().unwrap(), img[1].as_f64().unwrap());
    let mouse = |cdp: &mut Cdp, kind: &str, x: f64, buttons: u32| {
        cdp.call(
            "Input.dispatchMouseEvent",
            json!({"type": kind, "x": x, "y": y, "button": "left", "buttons": buttons, "clickCount": 1}),
        );
    };
    mouse(&mut cdp, "mousePressed", x, 1);
    for i in 1..=6 {
        mouse(&mut cdp, "mouseMoved", x + 10.0 * i as f64, 1);
    }
    mouse(&mut cdp, "mouseReleased", x + 60.0, 0);
    cdp.settle();
    let turned = cdp.eval(PIXELS_JS);
    assert_ne!(
        turned["a"]["hash"], moved["a"]["hash"],
        "dragging turns pane A"
    );
    assert_ne!(
        turned["b"]["hash"], moved["b"]["hash"],
        "and pane B with it"
    );
    assert!(
        cdp.eval("viewer.panes.A.query.includes('rotate=30.0')") == json!(true),
        "{}",
        cdp.eval("viewer.panes.A.query")
    );

    // Turning on its own, then the pause.
    let before = cdp.eval("viewer.settled").as_u64().unwrap();
    cdp.eval("document.querySelector('#turn').click()");
    cdp.wait(
        &format!("viewer.settled >= {} + 3", before),
        "three frames of the turning model",
    );
    cdp.eval("document.querySelector('#turn').click()");
    cdp.settle();
    let paused = cdp.eval("viewer.settled");
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(
        cdp.eval("viewer.settled"),
        paused,
        "the pause stops the turning"
    );
    assert_eq!(
        cdp.eval("document.querySelector('#turn').textContent"),
        json!("turn on its own")
    );

    // The benchmark: slider change → new image at 512×512 on the teapot, reference model,
    // Gouraud then Phong, both panes the same (so one render serves both).
    set_value(
        &mut cdp,
        "#pane-A select[data-k=model]",
        "reference",
        "change",
    );
    set_value(
        &mut cdp,
        "#pane-B select[data-k=normalize]",
        "exact",
        "change",
    );
    for method in ["gouraud", "phong"] {
        set_value(&mut cdp, "#pane-A select[data-k=method]", method, "change");
        set_value(&mut cdp, "#pane-B select[data-k=method]", method, "change");
        cdp.settle();
        let (mut lat, mut server) = (Vec::new(), Vec::new());
        for n in 30..41 {
            set_value(&mut cdp, "#s-n", &n.to_string(), "input");
            cdp.settle();
            let l = cdp.eval("[viewer.panes.A.latency_ms, viewer.panes.A.stats.render_seconds]");
            lat.push(l[0].as_f64().unwrap());
            server.push(l[1].as_f64().unwrap() * 1000.0);
        }
        eprintln!(
            "viewer latency, slider change to new image, teapot 512x512, reference {method}: median {:.0} ms (render {:.0} ms of it), 11 changes",
            median(lat),
            median(server)
        );
    }

    // Pane B on the device: its statistics and the activity timeline appear.
    set_value(
        &mut cdp,
        "#pane-B select[data-k=method]",
        "adaptive",
        "change",
    );
    set_value(
        &mut cdp,
        "#pane-B select[data-k=normalize]",
        "znorm",
        "change",
    );
    set_value(&mut cdp, "#pane-B select[data-k=model]", "device", "change");
    set_value(&mut cdp, "#heat", "on", "change");
    cdp.eval("document.querySelector('#heat').checked = true; document.querySelector('#heat').dispatchEvent(new Event('change'))");
    cdp.settle();
    eprintln!("device pane after {:.1} s", t_start.elapsed().as_secs_f64());
    let dev = cdp.eval(
        "(() => { const d = document.querySelector('#pane-B .device'); return { hidden: d.hidden, text: d.textContent, canvas: !!d.querySelector('canvas.tl'), cycles: viewer.panes.B.stats.device.stats.cycles, bins: viewer.panes.B.stats.device.timeline.bins, heat: !document.querySelector('#heatmap').hidden }; })()",
    );
    assert_eq!(dev["hidden"], false, "{dev}");
    assert!(dev["cycles"].as_u64().unwrap() > 1000, "{dev}");
    let text = dev["text"].as_str().unwrap();
    for w in [
        "cycles",
        "pixels/cycle",
        "frames/s at",
        "busy",
        "stalled",
        "lane 3",
        "balance",
    ] {
        assert!(text.contains(w), "the device pane shows {w}: {text}");
    }
    assert_eq!(dev["canvas"], true);
    assert!(dev["bins"].as_u64().unwrap() > 10);
    assert_eq!(dev["heat"], true, "the heat-map shows");

    // The screenshot (docs/viewer.png is one of these).
    let m = cdp.call("Page.getLayoutMetrics", json!({}));
    let full_h = m["cssContentSize"]["height"].as_f64().unwrap().ceil();
    let shot = cdp.call(
        "Page.captureScreenshot",
        json!({"format": "png", "captureBeyondViewport": true,
               "clip": {"x": 0, "y": 0, "width": 1600, "height": full_h, "scale": 1}}),
    );
    let png = b64decode(shot["data"].as_str().unwrap());
    let shot_path = tmp.join("viewer.png");
    std::fs::write(&shot_path, &png).unwrap();
    let img = Image::decode_png(&png, &shot_path).expect("the screenshot is a PNG");
    assert_eq!(img.width, 1600);
    assert!(img.height >= 1000, "the whole page: {}", img.height);
    eprintln!("screenshot: {}", shot_path.display());

    // Zoom the timeline: the device pane re-simulates with a cycle window.
    cdp.eval("[...document.querySelectorAll('#pane-B .tl-head button')].find(b => b.textContent === 'zoom in').click()");
    cdp.wait(
        "viewer.panes.B.query.includes('vcd_window') && viewer.panes.B.stats.device.timeline.from > 0",
        "the zoomed timeline",
    );

    // Upload a valid model: it becomes the scene and both panes render it.
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/models");
    cdp.eval("viewer.upload = null");
    set_file(&mut cdp, &models.join("cube.ply"));
    cdp.wait("!!viewer.upload", "the valid upload");
    let up = cdp.eval("viewer.upload");
    assert_eq!(up["ok"], true, "{up}");
    assert_eq!(
        cdp.eval("document.querySelector('#scene').value"),
        up["id"],
        "the upload is the scene"
    );
    cdp.settle();
    let cube = cdp.eval(PIXELS_JS);
    assert_ne!(cube["a"]["hash"], moved["a"]["hash"]);
    assert!(cube["a"]["lit"].as_u64().unwrap() > 100, "{cube}");

    // An invalid one: the loader's sentence is shown, the scene stays.
    cdp.eval("viewer.upload = null");
    let bad = models.join("invalid/malformed.obj");
    set_file(&mut cdp, &bad);
    cdp.wait("!!viewer.upload", "the invalid upload");
    let up2 = cdp.eval("viewer.upload");
    assert_eq!(up2["ok"], false, "{up2}");
    let expect = parse_mesh(
        &std::fs::read(&bad).unwrap(),
        MeshFormat::Obj,
        "malformed.obj",
    )
    .expect_err("malformed.obj is invalid")
    .to_string();
    assert_eq!(up2["text"], json!(expect));
    assert_eq!(
        cdp.eval("document.querySelector('#upload-status').textContent"),
        json!(expect)
    );
    assert_eq!(cdp.eval("document.querySelector('#scene').value"), up["id"]);
    let errors = cdp.eval("viewer.errors");
    assert_eq!(errors, json!([]), "no pane or comparison failed");

    // Ask the browser to close (no answer awaited: it may close the socket first).
    let _ = cdp.ws.send(tungstenite::Message::Text(
        json!({"id": 0, "method": "Browser.close", "params": {}})
            .to_string()
            .into(),
    ));
    let t0 = Instant::now();
    while child.try_wait().ok().flatten().is_none() && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
}
