//! The JSON body of a request to `uru3 serve`: its content type, its one object with each key
//! once, the pose it holds within [`POSE_LIMITS`] (400, 413, 415 and 408 naming the key,
//! header or limit).

use super::*;

/// Check one angle: finite and within [`POSE_LIMITS`] (rad).
pub(super) fn check_angle(name: &'static str, v: f64) -> Result<f64, ApiError> {
    POSE_LIMITS
        .check(name, v)
        .map_err(|e| ApiError::bad(e.to_string()))
}

/// The name of the JSON key whose value is being read at byte `offset` of `text`, if any: the
/// field a JSON syntax error such as `1e999` ("number out of range") or `NaN` belongs to. None
/// when the error lies after that value (a `,` or bracket between).
pub(super) fn key_before(text: &str, offset: usize) -> Option<&str> {
    let head = text.get(..offset.min(text.len()))?;
    let colon = head.rfind(':')?;
    if head[colon + 1..].contains([',', '{', '}', '[', ']', '"']) {
        return None;
    }
    let before = head[..colon].trim_end().strip_suffix('"')?;
    let open = before.rfind('"')?;
    Some(&before[open + 1..])
}

/// Byte offset just past the 1-based (line, column) of `text`: a serde_json error's position is
/// the last character it read.
pub(super) fn offset_of(text: &str, line: usize, column: usize) -> usize {
    let start: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum();
    start + column
}

/// Parse a pose body `{"xi_z": …, "xi_x": …, "phi": …}`: exactly these three finite numbers in
/// range.
pub(super) fn parse_pose_body(body: &[u8]) -> Result<Pose, ApiError> {
    const SHAPE: &str = r#"{"xi_z": …, "xi_x": …, "phi": …} (rad)"#;
    let value: serde_json::Value = serde_json::from_slice(body).map_err(|e| {
        let text = String::from_utf8_lossy(body);
        let at = offset_of(&text, e.line(), e.column());
        let field = key_before(&text, at)
            .filter(|k| ["xi_z", "xi_x", "phi"].contains(k))
            .map(|k| format!("{k}: "))
            .unwrap_or_default();
        ApiError::bad(format!("{field}the request body is not valid JSON: {e}"))
    })?;
    let obj = value
        .as_object()
        .ok_or_else(|| ApiError::bad(format!("the request body must be a JSON object {SHAPE}")))?;
    if let Some(k) = repeated_key(body) {
        return Err(ApiError::bad(format!(
            "{k}: given more than once; expected {SHAPE}"
        )));
    }
    if let Some(k) = obj
        .keys()
        .find(|k| !["xi_z", "xi_x", "phi"].contains(&k.as_str()))
    {
        return Err(ApiError::bad(format!(
            "unknown field '{k}': expected {SHAPE}"
        )));
    }
    let get = |name: &'static str| -> Result<f64, ApiError> {
        let v = obj
            .get(name)
            .ok_or_else(|| ApiError::bad(format!("{name}: missing; expected {SHAPE}")))?;
        let x = v
            .as_f64()
            .ok_or_else(|| ApiError::bad(format!("{name}: expected a number (rad), got {v}")))?;
        check_angle(name, x)
    };
    Ok(Pose::new(get("xi_z")?, get("xi_x")?, get("phi")?))
}

/// The first key that a JSON object `body` (known to be valid JSON) gives twice: serde_json
/// keeps the last silently.
pub(super) fn repeated_key(body: &[u8]) -> Option<String> {
    struct Keys(Option<String>);
    impl<'de> serde::Deserialize<'de> for Keys {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct Visit;
            impl<'de> serde::de::Visitor<'de> for Visit {
                type Value = Keys;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("a JSON object")
                }
                fn visit_map<A: serde::de::MapAccess<'de>>(
                    self,
                    mut map: A,
                ) -> Result<Keys, A::Error> {
                    // Read to the end (serde_json checks that the object is closed).
                    let (mut seen, mut first) = (Vec::<String>::new(), None);
                    while let Some(k) = map.next_key::<String>()? {
                        map.next_value::<serde::de::IgnoredAny>()?;
                        if first.is_none() && seen.contains(&k) {
                            first = Some(k);
                        } else {
                            seen.push(k);
                        }
                    }
                    Ok(Keys(first))
                }
            }
            d.deserialize_map(Visit)
        }
    }
    serde_json::from_slice::<Keys>(body).ok().and_then(|k| k.0)
}

/// `application/json`, optionally with `charset=utf-8`: the only body type the API reads.
pub(super) fn check_json_type(headers: &HeaderMap) -> Result<(), ApiError> {
    let refuse = |got: &str| ApiError {
        status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
        message: format!("Content-Type: {got}; the body must be application/json"),
    };
    let Some(value) = headers.get(header::CONTENT_TYPE) else {
        return Err(refuse("missing"));
    };
    let text = value.to_str().map_err(|_| refuse("not text"))?;
    let mut parts = text.split(';').map(str::trim);
    let essence = parts.next().unwrap_or_default();
    let params_ok = parts.all(|p| {
        p.split_once('=').is_some_and(|(k, v)| {
            k.trim().eq_ignore_ascii_case("charset")
                && v.trim().trim_matches('"').eq_ignore_ascii_case("utf-8")
        })
    });
    if essence.eq_ignore_ascii_case("application/json") && params_ok {
        Ok(())
    } else {
        Err(refuse(&format!("'{text}'")))
    }
}

/// The pose of a request's JSON body: type checked (415), read within the timeout (408) and
/// [`BODY_LIMIT`] (413), then [`parse_pose_body`] (400).
pub(super) async fn pose_of(app: &App, req: Request) -> Result<Pose, ApiError> {
    check_json_type(req.headers())?;
    let body: Result<Bytes, BytesRejection> =
        tokio::time::timeout(app.timeout, Bytes::from_request(req, &()))
            .await
            .map_err(|_| ApiError {
                status: StatusCode::REQUEST_TIMEOUT,
                message: format!(
                    "request body: not received within {} ms",
                    app.timeout.as_millis()
                ),
            })?;
    let body = body.map_err(|r| ApiError {
        status: r.status(),
        message: format!("request body: {}", r.body_text()),
    })?;
    parse_pose_body(&body)
}
