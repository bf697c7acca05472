//! A loopback HTTP/1.1 mock server for the backend tests.
//!
//! Written on `std::net` rather than tiny_http because the tests need byte-level control that a
//! keep-alive server cannot give: a body shorter than its `Content-Length` followed by a close,
//! a server that accepts and then says nothing, and a 50 MB body streamed from a zero buffer.
//! Every response carries `Connection: close`, one request per connection.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use foundation_clients::{HttpOptions, RetryOptions};

/// A multipart field: (name, filename, content type, bytes).
pub type FormPart = (String, Option<String>, Option<String>, Vec<u8>);

/// A request as the mock saw it.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub method: String,
    /// Path + query.
    pub path: String,
    /// Header names lower-cased.
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Recorded {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == &name.to_ascii_lowercase())
            .map(|(_, v)| v.as_str())
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).expect("request body is JSON")
    }

    /// Parts of a multipart body: (name, filename, content type, bytes).
    pub fn multipart(&self) -> Vec<FormPart> {
        let ct = self.header("content-type").expect("content-type");
        let boundary = ct
            .split("boundary=")
            .nth(1)
            .expect("multipart boundary")
            .trim_matches('"');
        let delim = format!("--{boundary}");
        let mut parts = Vec::new();
        let body = &self.body;
        let positions: Vec<usize> = find_all(body, delim.as_bytes());
        for w in positions.windows(2) {
            let start = w[0] + delim.len() + 2; // skip "\r\n"
            let end = w[1] - 2; // strip "\r\n" before the next delimiter
            let part = &body[start..end];
            let head_end = find_all(part, b"\r\n\r\n")[0];
            let head = String::from_utf8_lossy(&part[..head_end]).to_string();
            let data = part[head_end + 4..].to_vec();
            let name = between(&head, "name=\"", "\"").expect("part name");
            let filename = between(&head, "filename=\"", "\"");
            let ctype = head
                .lines()
                .find_map(|l| l.strip_prefix("Content-Type: ").map(str::to_owned));
            parts.push((name, filename, ctype, data));
        }
        assert!(
            body.ends_with(format!("{delim}--\r\n").as_bytes()),
            "multipart body must end with the closing delimiter"
        );
        parts
    }

    pub fn part(&self, name: &str) -> Vec<u8> {
        self.multipart()
            .into_iter()
            .find(|p| p.0 == name)
            .unwrap_or_else(|| panic!("no multipart field {name}"))
            .3
    }
}

fn find_all(hay: &[u8], needle: &[u8]) -> Vec<usize> {
    (0..hay.len().saturating_sub(needle.len() - 1))
        .filter(|&i| &hay[i..i + needle.len()] == needle)
        .collect()
}

fn between(s: &str, a: &str, b: &str) -> Option<String> {
    let i = s.find(a)? + a.len();
    let j = s[i..].find(b)? + i;
    Some(s[i..j].to_owned())
}

/// What the mock answers.
#[derive(Debug, Clone)]
pub enum Reply {
    Full {
        status: u16,
        headers: Vec<(String, String)>,
        body: Vec<u8>,
    },
    /// `len` zero bytes streamed from a small buffer; chunked when `declare_length` is false.
    Zeros {
        content_type: String,
        len: u64,
        declare_length: bool,
    },
    /// Declares `declared` bytes, sends `body`, closes.
    Truncated {
        content_type: String,
        declared: usize,
        body: Vec<u8>,
    },
    /// Reads the request, waits, closes without a byte.
    Stall(Duration),
}

impl Reply {
    pub fn json(status: u16, v: serde_json::Value) -> Reply {
        Reply::Full {
            status,
            headers: vec![("Content-Type".into(), "application/json".into())],
            body: v.to_string().into_bytes(),
        }
    }

    pub fn bytes(status: u16, content_type: &str, body: Vec<u8>) -> Reply {
        Reply::Full {
            status,
            headers: vec![("Content-Type".into(), content_type.into())],
            body,
        }
    }

    pub fn with_header(self, k: &str, v: &str) -> Reply {
        match self {
            Reply::Full {
                status,
                mut headers,
                body,
            } => {
                headers.push((k.into(), v.into()));
                Reply::Full {
                    status,
                    headers,
                    body,
                }
            }
            other => other,
        }
    }
}

type Handler = dyn Fn(&Recorded, usize) -> Reply + Send + Sync;

pub struct Mock {
    pub url: String,
    addr: std::net::SocketAddr,
    requests: Arc<Mutex<Vec<Recorded>>>,
    stop: Arc<AtomicBool>,
}

impl Mock {
    /// Starts a server on 127.0.0.1 (random port). `handler(request, index)` answers request
    /// number `index` (0-based, over all paths).
    pub fn start(handler: impl Fn(&Recorded, usize) -> Reply + Send + Sync + 'static) -> Mock {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind loopback");
        let addr = listener.local_addr().unwrap();
        let requests = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let counter = Arc::new(AtomicUsize::new(0));
        let handler: Arc<Handler> = Arc::new(handler);
        {
            let requests = requests.clone();
            let stop = stop.clone();
            std::thread::spawn(move || {
                for conn in listener.incoming() {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let Ok(conn) = conn else { continue };
                    let requests = requests.clone();
                    let handler = handler.clone();
                    let counter = counter.clone();
                    std::thread::spawn(move || serve(conn, &requests, &*handler, &counter));
                }
            });
        }
        Mock {
            url: format!("http://{addr}"),
            addr,
            requests,
            stop,
        }
    }

    pub fn requests(&self) -> Vec<Recorded> {
        self.requests.lock().unwrap().clone()
    }
}

impl Drop for Mock {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        let _ = TcpStream::connect(self.addr);
    }
}

fn read_request(conn: &TcpStream) -> Option<Recorded> {
    let mut reader = BufReader::new(conn.try_clone().ok()?);
    let mut line = String::new();
    reader.read_line(&mut line).ok()?;
    let mut it = line.split_whitespace();
    let method = it.next()?.to_owned();
    let path = it.next()?.to_owned();
    let mut headers = Vec::new();
    loop {
        let mut h = String::new();
        reader.read_line(&mut h).ok()?;
        let h = h.trim_end();
        if h.is_empty() {
            break;
        }
        let (k, v) = h.split_once(':')?;
        headers.push((k.trim().to_ascii_lowercase(), v.trim().to_owned()));
    }
    let len = headers
        .iter()
        .find(|(k, _)| k == "content-length")
        .and_then(|(_, v)| v.parse::<usize>().ok())
        .unwrap_or(0);
    assert!(
        !headers
            .iter()
            .any(|(k, v)| k == "transfer-encoding" && v.contains("chunked")),
        "the mock expects Content-Length request bodies"
    );
    let mut body = vec![0u8; len];
    reader.read_exact(&mut body).ok()?;
    Some(Recorded {
        method,
        path,
        headers,
        body,
    })
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        401 => "Unauthorized",
        404 => "Not Found",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        _ => "Status",
    }
}

fn serve(
    mut conn: TcpStream,
    requests: &Mutex<Vec<Recorded>>,
    handler: &Handler,
    counter: &AtomicUsize,
) {
    let _ = conn.set_read_timeout(Some(Duration::from_secs(5)));
    let Some(req) = read_request(&conn) else {
        return;
    };
    requests.lock().unwrap().push(req.clone());
    let index = counter.fetch_add(1, Ordering::SeqCst);
    let reply = handler(&req, index);
    let _ = write_reply(&mut conn, reply);
    let _ = conn.flush();
    let _ = conn.shutdown(std::net::Shutdown::Both);
}

fn write_reply(conn: &mut TcpStream, reply: Reply) -> std::io::Result<()> {
    match reply {
        Reply::Full {
            status,
            headers,
            body,
        } => {
            let mut head = format!(
                "HTTP/1.1 {status} {}\r\nConnection: close\r\nContent-Length: {}\r\n",
                reason(status),
                body.len()
            );
            for (k, v) in headers {
                head.push_str(&format!("{k}: {v}\r\n"));
            }
            head.push_str("\r\n");
            conn.write_all(head.as_bytes())?;
            conn.write_all(&body)
        }
        Reply::Zeros {
            content_type,
            len,
            declare_length,
        } => {
            let mut head =
                format!("HTTP/1.1 200 OK\r\nConnection: close\r\nContent-Type: {content_type}\r\n");
            if declare_length {
                head.push_str(&format!("Content-Length: {len}\r\n"));
            } else {
                head.push_str("Transfer-Encoding: chunked\r\n");
            }
            head.push_str("\r\n");
            conn.write_all(head.as_bytes())?;
            let chunk = vec![0u8; 64 * 1024];
            let mut left = len;
            while left > 0 {
                let n = left.min(chunk.len() as u64) as usize;
                if declare_length {
                    conn.write_all(&chunk[..n])?;
                } else {
                    conn.write_all(format!("{n:x}\r\n").as_bytes())?;
                    conn.write_all(&chunk[..n])?;
                    conn.write_all(b"\r\n")?;
                }
                left -= n as u64;
            }
            if !declare_length {
                conn.write_all(b"0\r\n\r\n")?;
            }
            Ok(())
        }
        Reply::Truncated {
            content_type,
            declared,
            body,
        } => {
            let head = format!(
                "HTTP/1.1 200 OK\r\nConnection: close\r\nContent-Type: {content_type}\r\nContent-Length: {declared}\r\n\r\n"
            );
            conn.write_all(head.as_bytes())?;
            conn.write_all(&body)
        }
        Reply::Stall(d) => {
            std::thread::sleep(d);
            Ok(())
        }
    }
}

/// A PNG with a gradient (never black), `w × h` pixels.
pub fn png(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 7 % 256) as u8, (y * 5 % 256) as u8, 128])
    });
    encode(image::DynamicImage::ImageRgb8(img))
}

/// A black PNG.
pub fn black_png(w: u32, h: u32) -> Vec<u8> {
    encode(image::DynamicImage::ImageRgb8(image::RgbImage::new(w, h)))
}

fn encode(img: image::DynamicImage) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

/// Fast options for tests: 500 ms connect, 300 ms read, 3 s overall, 3 attempts, 1–5 ms backoff.
pub fn fast_http() -> HttpOptions {
    HttpOptions::default()
        .with_timeouts_ms(500, 300, 3000)
        .with_retry(
            RetryOptions::default()
                .with_max_attempts(3)
                .with_backoff_ms(1, 5),
        )
}

pub fn b64(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

pub fn unb64(s: &str) -> Vec<u8> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD
        .decode(s)
        .expect("base64")
}

/// Every file below `dir` (recursively).
pub fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}
