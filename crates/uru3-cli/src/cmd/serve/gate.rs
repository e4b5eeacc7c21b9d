//! The request-head check of `uru3 serve`: every request head is read whole and judged here
//! before hyper sees it ([`super::conn`] holds its bytes back until then), so that
//!
//! - a refusal is decided from the head alone: a declared body over the limit is 413 at once,
//!   never after waiting for bytes that may not come;
//! - every refusal is the API's JSON `{"error": …}` naming the line or header (hyper's own
//!   refusals of a bad head carry no body);
//! - anything passed on is a head hyper accepts, with a body length both agree on, so the
//!   connection layer knows where the next head starts.
//!
//! The rules are hyper's (`httparse` with its default configuration and hyper's 100 header
//! lines, one `Content-Length` of digits only, repeated only with the same value), with
//! refusals of its own: a head over [`super::conn::MAX_HEAD_BYTES`] (431), a body declared over
//! [`super::BODY_LIMIT`] (413), any `Transfer-Encoding` (411: the API's bodies are small and
//! sent whole, so the length must be declared and can be judged up front), and 505 rather than
//! 400 for an HTTP version other than 1.0 and 1.1.

use axum::http::{HeaderName, Method, StatusCode, Uri};
use uru3::io::toml_text::excerpt;

/// Header lines of one head at the most (hyper's default; more is 431).
pub const MAX_HEADERS: usize = 100;

/// Characters of the client's text a message shows.
const SHOWN: usize = 60;

/// What a head (the bytes read so far, from the start of a request) amounts to.
#[derive(Debug, PartialEq)]
pub enum Head {
    /// Not complete yet, and nothing wrong so far.
    Partial,
    /// A head of `len` bytes that hyper accepts, followed by a body of `body` bytes.
    Request { len: usize, body: u64 },
    /// Refused: the answer to send before closing.
    Refused(Refusal),
}

/// A refused head: its status and one-line message.
#[derive(Debug, PartialEq)]
pub struct Refusal {
    pub status: StatusCode,
    pub message: String,
}

/// The refusal of a head.
fn refuse(status: StatusCode, message: String) -> Head {
    Head::Refused(Refusal { status, message })
}

impl Refusal {
    /// The whole HTTP/1.1 answer: status, the JSON error body, and `Connection: close` (the
    /// rest of the stream cannot be trusted to start a request).
    pub fn response(&self) -> Vec<u8> {
        let body = super::error_json(&self.message).to_string();
        format!(
            "HTTP/1.1 {} {}\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
            self.status.as_u16(),
            self.status.canonical_reason().unwrap_or(""),
            body.len()
        )
        .into_bytes()
    }
}

/// Judge the bytes `buf` received so far at the start of a request: heads of at most
/// `max_head` bytes, bodies of at most `max_body` bytes.
pub fn check_head(buf: &[u8], max_head: usize, max_body: usize) -> Head {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut req = httparse::Request::new(&mut headers);
    let too_large = || {
        refuse(
            StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
            format!("request head: over {max_head} bytes"),
        )
    };
    match req.parse(buf) {
        Ok(httparse::Status::Partial) if buf.len() > max_head => too_large(),
        Ok(httparse::Status::Partial) => Head::Partial,
        Ok(httparse::Status::Complete(len)) if len > max_head => too_large(),
        Ok(httparse::Status::Complete(len)) => match body_length(&req, max_body) {
            Ok(body) => Head::Request { len, body },
            Err(refusal) => refusal,
        },
        Err(httparse::Error::TooManyHeaders) => refuse(
            StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
            format!("request head: more than {MAX_HEADERS} header lines"),
        ),
        Err(_) if req.version.is_none() => request_line_refusal(buf),
        Err(_) => header_refusal(buf),
    }
}

/// The lines of a head as httparse reads them: empty lines before the request line skipped,
/// each line without its `\r\n` or `\n`, numbered from 1 (the request line).
fn lines(buf: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let start = buf
        .iter()
        .position(|&b| b != b'\r' && b != b'\n')
        .unwrap_or(buf.len());
    buf[start..]
        .split(|&b| b == b'\n')
        .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l))
}

fn shown(bytes: &[u8]) -> String {
    excerpt(&String::from_utf8_lossy(bytes), SHOWN)
}

/// A request line httparse cannot read: 505 when only its version is wrong, else 400.
fn request_line_refusal(buf: &[u8]) -> Head {
    let line = lines(buf).next().map_or(&[][..], |(_, l)| l);
    let parts: Vec<&[u8]> = line.split(|&b| b == b' ').collect();
    if let [_, _, version] = parts[..] {
        if version.starts_with(b"HTTP/") && version != b"HTTP/1.0" && version != b"HTTP/1.1" {
            return refuse(
                StatusCode::HTTP_VERSION_NOT_SUPPORTED,
                format!(
                    "request line: '{}': only HTTP/1.0 and HTTP/1.1 are served",
                    shown(line)
                ),
            );
        }
    }
    refuse(
        StatusCode::BAD_REQUEST,
        format!(
            "request line: '{}' is not 'METHOD /target HTTP/1.1'",
            shown(line)
        ),
    )
}

/// A head whose request line is read but one of whose header lines is not: the first such line.
fn header_refusal(buf: &[u8]) -> Head {
    let bad = lines(buf).skip(1).find(|(_, l)| {
        let mut one = [httparse::EMPTY_HEADER; 1];
        let mut text = l.to_vec();
        text.extend_from_slice(b"\r\n\r\n");
        !l.is_empty() && httparse::parse_headers(&text, &mut one).is_err()
    });
    let message = match bad {
        Some((n, l)) => format!("header line {n}: '{}' is not 'Name: value'", shown(l)),
        None => "request head: a line is not 'Name: value'".to_string(),
    };
    refuse(StatusCode::BAD_REQUEST, message)
}

/// The body length a complete head declares, or its refusal: what hyper would refuse (a method,
/// target or header name it cannot represent; a `Content-Length` that is not digits, overflows
/// or repeats with another value), any `Transfer-Encoding` (411), a length over `max_body` (413).
fn body_length(req: &httparse::Request<'_, '_>, max_body: usize) -> Result<u64, Head> {
    let bad = |message: String| refuse(StatusCode::BAD_REQUEST, message);
    let method = req.method.unwrap_or_default();
    if Method::from_bytes(method.as_bytes()).is_err() {
        return Err(bad(format!(
            "request line: method '{}' is not valid",
            shown(method.as_bytes())
        )));
    }
    let target = req.path.unwrap_or_default();
    if Uri::try_from(target).is_err() {
        return Err(bad(format!(
            "request line: target '{}' is not a valid URI",
            shown(target.as_bytes())
        )));
    }
    let mut length: Option<u64> = None;
    for h in req.headers.iter() {
        if HeaderName::from_bytes(h.name.as_bytes()).is_err() {
            return Err(bad(format!(
                "header '{}': not a valid name",
                shown(h.name.as_bytes())
            )));
        }
        if h.name.eq_ignore_ascii_case("transfer-encoding") {
            return Err(refuse(
                StatusCode::LENGTH_REQUIRED,
                format!(
                    "Transfer-Encoding: '{}' is not accepted; send the body whole with a Content-Length (at most {max_body} bytes)",
                    shown(h.value)
                ),
            ));
        }
        if !h.name.eq_ignore_ascii_case("content-length") {
            continue;
        }
        let value = h.value;
        if value.is_empty() || !value.iter().all(u8::is_ascii_digit) {
            return Err(bad(format!(
                "Content-Length: '{}' is not a length in bytes (digits only)",
                shown(value)
            )));
        }
        let n = value.iter().try_fold(0u64, |n, &d| {
            n.checked_mul(10)?.checked_add(u64::from(d - b'0'))
        });
        let Some(n) = n else {
            return Err(bad(format!(
                "Content-Length: '{}' is too large a number",
                shown(value)
            )));
        };
        match length {
            Some(first) if first != n => {
                return Err(bad(format!(
                    "Content-Length: conflicting values {first} and {n}"
                )))
            }
            _ => length = Some(n),
        }
    }
    let length = length.unwrap_or(0);
    if length > max_body as u64 {
        return Err(refuse(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("Content-Length: {length} bytes is over the limit of {max_body} bytes"),
        ));
    }
    Ok(length)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(head: &str) -> (u16, String) {
        match check_head(head.as_bytes(), 8192, 4096) {
            Head::Refused(r) => (r.status.as_u16(), r.message),
            other => panic!("{head:?} not refused: {other:?}"),
        }
    }

    #[test]
    fn heads_are_judged_from_their_bytes() {
        let ok = "POST /api/eval HTTP/1.1\r\nHost: a\r\nContent-Length: 12\r\n\r\n{\"x\"";
        assert_eq!(
            check_head(ok.as_bytes(), 8192, 4096),
            Head::Request {
                len: ok.len() - 4,
                body: 12
            }
        );
        // Repeated with the same value, as hyper allows; leading empty lines skipped.
        let twice = "\r\nGET / HTTP/1.0\r\nContent-Length: 3\r\ncontent-length: 3\r\n\r\n";
        assert_eq!(
            check_head(twice.as_bytes(), 8192, 4096),
            Head::Request {
                len: twice.len(),
                body: 3
            }
        );
        assert_eq!(check_head(b"GET / HT", 8192, 4096), Head::Partial);
        // A partial head is refused once it is over the limit.
        assert_eq!(refused(&format!("GET /{} HT", "a".repeat(8200))).0, 431);
        assert_eq!(
            refused("GET /\r\nHost: a\r\n\r\n"),
            (
                400,
                "request line: 'GET /' is not 'METHOD /target HTTP/1.1'".into()
            )
        );
        assert_eq!(
            refused("GET / HTTP/1.1\r\nContent-Length: 4097\r\n\r\n"),
            (
                413,
                "Content-Length: 4097 bytes is over the limit of 4096 bytes".into()
            )
        );
        assert_eq!(
            refused("GET / HTTP/1.1\r\nA: 1\r\nB\"C: 2\r\n\r\n").1,
            "header line 3: 'B\\\"C: 2' is not 'Name: value'"
        );
        let many = format!("GET / HTTP/1.1\r\n{}\r\n", "A: 1\r\n".repeat(101));
        assert_eq!(refused(&many).0, 431);
    }
}
