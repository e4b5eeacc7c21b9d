//! A running `uru3 serve` for the serve test files: a real server process on a loopback port
//! (`--port 0`, the address read from its first line of stdout), spoken to over HTTP with ureq
//! or, for what ureq will not send (a wrong `Host`, a stalled body), over a raw TCP stream.
#![allow(dead_code)]

use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_uru3")
}

pub fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

/// A running `uru3 serve`, killed (by its own handle) when dropped.
pub struct Server {
    child: Child,
    pub base: String,
    pub agent: ureq::Agent,
}

impl Server {
    pub fn start(design: &Path) -> Self {
        Self::start_with(design, &[])
    }

    /// With more arguments (e.g. the hidden `--timeout-ms`).
    pub fn start_with(design: &Path, extra: &[&str]) -> Self {
        let mut cmd = Command::new(bin());
        cmd.args(["serve", "--port", "0", "--design"])
            .arg(design)
            .args(extra);
        Self::spawn(cmd)
    }

    /// From a prepared command that runs `uru3 serve --port 0` (e.g. under a shell's `ulimit`).
    pub fn spawn(mut cmd: Command) -> Self {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start uru3 serve");
        let mut line = String::new();
        let stdout = child.stdout.take().expect("stdout");
        BufReader::new(stdout)
            .read_line(&mut line)
            .expect("read the address");
        let base = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .trim_end_matches('/')
            .to_string();
        assert!(base.starts_with("http://127.0.0.1:"), "{base}");
        let agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(30)))
            .build()
            .into();
        Self { child, base, agent }
    }

    /// `127.0.0.1:PORT`.
    pub fn addr(&self) -> &str {
        self.base.trim_start_matches("http://")
    }

    pub fn port(&self) -> u16 {
        self.base.rsplit(':').next().unwrap().parse().unwrap()
    }

    /// Status and body text.
    pub fn get(&self, path: &str) -> (u16, String) {
        answer(
            self.agent
                .get(&format!("{}{path}", self.base))
                .call()
                .expect("GET"),
        )
    }

    pub fn post(&self, path: &str, body: &[u8]) -> (u16, String) {
        self.post_typed(path, "application/json", body)
    }

    pub fn post_typed(&self, path: &str, content_type: &str, body: &[u8]) -> (u16, String) {
        answer(
            self.agent
                .post(&format!("{}{path}", self.base))
                .content_type(content_type)
                .send(body)
                .expect("POST"),
        )
    }

    pub fn json(&self, path: &str) -> Value {
        let (status, text) = self.get(path);
        assert_eq!(status, 200, "{path}: {text}");
        serde_json::from_str(&text).expect("JSON")
    }

    pub fn eval(&self, pose: (f64, f64, f64)) -> Value {
        let body = format!(
            r#"{{"xi_z": {:?}, "xi_x": {:?}, "phi": {:?}}}"#,
            pose.0, pose.1, pose.2
        );
        let (status, text) = self.post("/api/eval", body.as_bytes());
        assert_eq!(status, 200, "{text}");
        serde_json::from_str(&text).expect("JSON")
    }

    /// A raw TCP connection to the server.
    pub fn connect(&self) -> TcpStream {
        let s = TcpStream::connect(self.addr()).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        s
    }

    /// Send `request` as written on a fresh connection and read the answer to its end: status
    /// and body.
    pub fn raw(&self, request: &[u8]) -> (u16, String) {
        let mut s = self.connect();
        s.write_all(request).expect("send");
        let mut answer = Vec::new();
        let _ = s.read_to_end(&mut answer);
        split_answer(&answer)
    }
}

/// One HTTP/1.1 answer read from `s` up to the end of its `Content-Length` body (the
/// connection may stay open): status, head and body. `None` if the connection closes or the
/// read times out before a whole answer came.
pub fn read_answer(s: &mut TcpStream) -> Option<(u16, String, Vec<u8>)> {
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        if let Some(end) = got.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&got[..end]).into_owned();
            let status = head.split(' ').nth(1)?.parse().ok()?;
            let length: usize = head
                .lines()
                .find_map(|l| {
                    let (k, v) = l.split_once(':')?;
                    k.eq_ignore_ascii_case("content-length")
                        .then(|| v.trim().parse().ok())?
                })
                .unwrap_or(0);
            while got.len() < end + 4 + length {
                match s.read(&mut buf) {
                    Ok(0) | Err(_) => return None,
                    Ok(n) => got.extend_from_slice(&buf[..n]),
                }
            }
            return Some((status, head, got[end + 4..end + 4 + length].to_vec()));
        }
        match s.read(&mut buf) {
            Ok(0) | Err(_) => return None,
            Ok(n) => got.extend_from_slice(&buf[..n]),
        }
    }
}

/// Status and body text of a ureq answer.
fn answer(mut r: ureq::http::Response<ureq::Body>) -> (u16, String) {
    let status = r.status().as_u16();
    let text = r
        .body_mut()
        .with_config()
        .limit(64 << 20)
        .read_to_string()
        .expect("body");
    (status, text)
}

/// Status and body of a raw HTTP/1.1 answer (the body as sent: not chunked for these
/// endpoints).
pub fn split_answer(answer: &[u8]) -> (u16, String) {
    let text = String::from_utf8_lossy(answer);
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no status line in {text:?}"));
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, body)
}

/// The `error` of a JSON refusal.
pub fn error_of(text: &str) -> String {
    let v: Value =
        serde_json::from_str(text).unwrap_or_else(|_| panic!("not a JSON error: {text:?}"));
    v["error"]
        .as_str()
        .unwrap_or_else(|| panic!("no error message in {text}"))
        .to_string()
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
