//! The limits of `uru3 serve` (its module docs): timeouts on idle and slow connections, the
//! connection cap under a small `ulimit -n`, the concurrency limit of `/api/grid`, the `Host`
//! guard of a loopback server, strict JSON bodies; and what `/api/design` and `/api/field` tell
//! (file name only, elbows as ±1, `phi` within the range `/api/eval` accepts); crowds of idle
//! and slow clients that must not delay a request; heads refused from their bytes alone.
//! Timeouts are shortened with the hidden `--timeout-ms` so that the tests stay fast.

mod serve_common;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use serde_json::Value;
use serve_common::{bin, error_of, example, read_answer, split_answer, Server};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::Command;
use std::time::{Duration, Instant};

/// Read until the server closes the connection; the bytes and the time it took.
fn read_until_closed(s: &mut TcpStream) -> (Vec<u8>, Duration) {
    let t = Instant::now();
    let mut got = Vec::new();
    let mut buf = [0u8; 65536];
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => got.extend_from_slice(&buf[..n]),
        }
    }
    (got, t.elapsed())
}

#[test]
fn idle_and_slow_connections_are_closed_after_the_timeout() {
    let server = Server::start_with(&example("reference.toml"), &["--timeout-ms", "400"]);
    let host = server.addr().to_string();
    let within = |d: Duration| d >= Duration::from_millis(300) && d < Duration::from_secs(5);

    // A connection that never sends anything.
    let mut idle = server.connect();
    let (got, took) = read_until_closed(&mut idle);
    assert!(within(took), "idle connection closed after {took:?}");
    assert!(got.is_empty(), "{:?}", String::from_utf8_lossy(&got));

    // A request head that stops half way (slowloris).
    let mut slow = server.connect();
    slow.write_all(format!("GET /api/design HTTP/1.1\r\nHost: {host}\r\nX-A: ").as_bytes())
        .unwrap();
    let (_, took) = read_until_closed(&mut slow);
    assert!(within(took), "slow head closed after {took:?}");

    // A kept-alive connection after its answer.
    let mut kept = server.connect();
    kept.write_all(format!("GET /api/design HTTP/1.1\r\nHost: {host}\r\n\r\n").as_bytes())
        .unwrap();
    let (got, took) = read_until_closed(&mut kept);
    assert_eq!(split_answer(&got).0, 200);
    assert!(within(took), "kept-alive connection closed after {took:?}");

    // A body that stops half way: 408 and a JSON message.
    let mut body = server.connect();
    body.write_all(
        format!(
            "POST /api/eval HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\nContent-Length: 40\r\n\r\n{{\"xi_z\": 0.3,"
        )
        .as_bytes(),
    )
    .unwrap();
    let (got, took) = read_until_closed(&mut body);
    let (status, text) = split_answer(&got);
    assert_eq!(status, 408, "{text}");
    assert!(
        error_of(&text).starts_with("request body: not received within 400 ms"),
        "{text}"
    );
    assert!(took < Duration::from_secs(5), "{took:?}");

    // The server is still there.
    assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
}

#[test]
fn two_hundred_idle_sockets_do_not_starve_a_server_under_ulimit_128() {
    let mut cmd = Command::new("sh");
    cmd.args(["-c", "ulimit -n 128 && exec \"$0\" \"$@\"", bin()])
        .args(["serve", "--port", "0", "--timeout-ms", "500", "--design"])
        .arg(example("reference.toml"));
    let server = Server::spawn(cmd);
    let addr = server.addr().parse().unwrap();
    let idle: Vec<TcpStream> = (0..200)
        .filter_map(|_| TcpStream::connect_timeout(&addr, Duration::from_millis(200)).ok())
        .collect();
    assert!(idle.len() >= 128, "only {} connections opened", idle.len());
    let t = Instant::now();
    let (status, text) = server.get("/api/design");
    assert_eq!(status, 200, "{text}");
    assert!(t.elapsed() < Duration::from_secs(20), "{:?}", t.elapsed());
    drop(idle);
    assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
}

/// Raise this process's soft limit on open files (to at most `want`), so that a test can hold
/// hundreds of sockets where the default soft limit is 1024 or less.
fn raise_open_files(want: u64) {
    // SAFETY: getrlimit/setrlimit with a valid pointer to a local struct.
    unsafe {
        let mut r = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut r) == 0 && r.rlim_cur < want {
            r.rlim_cur = want.min(r.rlim_max);
            libc::setrlimit(libc::RLIMIT_NOFILE, &r);
        }
    }
}

#[test]
fn five_hundred_idle_sockets_do_not_delay_a_request() {
    raise_open_files(4096);
    // The default timeout (10 s): the idle sockets stay open for the whole test.
    let server = Server::start(&example("reference.toml"));
    let addr = server.addr().parse().unwrap();
    let idle: Vec<TcpStream> = (0..500)
        .filter_map(|_| TcpStream::connect_timeout(&addr, Duration::from_secs(2)).ok())
        .collect();
    assert_eq!(idle.len(), 500, "connects timed out");
    // Answered while all of them are held, far within the 10 s they may stay idle (the bound
    // is 30 times the target of 100 ms, so that a loaded machine cannot fail it).
    let mut took = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
        took.push(t.elapsed());
    }
    took.sort();
    eprintln!(
        "with 500 idle sockets: /api/eval answered in {:?} (median), {:?} (slowest of 20)",
        took[10], took[19]
    );
    assert!(took[19] < Duration::from_secs(3), "{:?}", took[19]);
    drop(idle);
}

/// The clients of a crowd: silent, slow heads, slow bodies, and heads cut off by a half close.
#[derive(Debug, Clone)]
struct Crowd {
    idle: usize,
    slow_heads: usize,
    slow_bodies: usize,
    half_closed: usize,
    /// The server under `ulimit -n 128`, far fewer descriptors than clients.
    few_files: bool,
}

#[test]
fn generated_crowds_of_idle_and_slow_clients_do_not_delay_a_request() {
    raise_open_files(4096);
    // Up to 1 400 clients: beyond the server's bound of 1 024 connections too.
    let crowd = (
        0usize..700,
        0usize..300,
        0usize..300,
        0usize..100,
        any::<bool>(),
    )
        .prop_map(
            |(idle, slow_heads, slow_bodies, half_closed, few_files)| Crowd {
                idle,
                slow_heads,
                slow_bodies,
                half_closed,
                few_files,
            },
        );
    let mut runner = TestRunner::new(Config {
        cases: 16,
        failure_persistence: None,
        ..Config::default()
    });
    // Cases beyond the bound, under the small ulimit, and the slowest answer.
    let seen = std::cell::Cell::new((0, 0, Duration::ZERO));
    runner
        .run(&crowd, |c| {
            let mut cmd = Command::new("sh");
            let limit = if c.few_files { "ulimit -n 128" } else { "true" };
            cmd.args(["-c", &format!("{limit} && exec \"$0\" \"$@\""), bin()])
                .args(["serve", "--port", "0", "--design"])
                .arg(example("reference.toml"));
            let server = Server::spawn(cmd);
            let host = server.addr().to_string();
            let addr = server.addr().parse().unwrap();
            let open = || TcpStream::connect_timeout(&addr, Duration::from_secs(2));
            let head = format!("GET /api/design HTTP/1.1\r\nHost: {host}\r\nX-A: ");
            let body_head = format!("POST /api/eval HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\nContent-Length: 4000\r\n\r\n{{");
            let mut idle = Vec::new();
            let mut trickling = Vec::new();
            for _ in 0..c.idle {
                idle.push(open().expect("connect an idle client"));
            }
            for i in 0..c.slow_heads + c.slow_bodies + c.half_closed {
                let mut s = open().expect("connect a slow client");
                let first = if i < c.slow_heads || i >= c.slow_heads + c.slow_bodies {
                    &head
                } else {
                    &body_head
                };
                // A client the server has shed already is fine.
                let _ = s.write_all(first.as_bytes());
                if i >= c.slow_heads + c.slow_bodies {
                    let _ = s.shutdown(std::net::Shutdown::Write);
                    idle.push(s);
                } else {
                    trickling.push(s);
                }
            }
            // The slow clients send one byte each in turn while the requests are made.
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let trickle = {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                        for s in &mut trickling {
                            let _ = s.write_all(b"a");
                        }
                        std::thread::sleep(Duration::from_millis(20));
                    }
                    trickling
                })
            };
            let mut slowest = Duration::ZERO;
            for _ in 0..3 {
                let t = Instant::now();
                prop_assert_eq!(&server.eval((0.3, 0.5, 0.9))["status"], "ok");
                slowest = slowest.max(t.elapsed());
                prop_assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
            }
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
            let trickling = trickle.join().unwrap();
            // Within the bound and with enough descriptors nobody was shed: the silent clients
            // are all still open. Beyond the bound the silent ones, the oldest with no step
            // forward, gave way first.
            let still_open = idle[..c.idle]
                .iter_mut()
                .filter(|s| {
                    s.set_nonblocking(true).unwrap();
                    let mut s: &TcpStream = s;
                    matches!(s.read(&mut [0u8; 1]), Err(e) if e.kind() == std::io::ErrorKind::WouldBlock)
                })
                .count();
            let lasting = c.idle + c.slow_heads + c.slow_bodies;
            // (The half-closed ones count while the server reads their end, and the test's
            // own connection too.)
            if !c.few_files && lasting + c.half_closed + 1 < 1024 {
                prop_assert_eq!(still_open, c.idle);
            }
            if c.idle > 0 && lasting > 1100 {
                prop_assert!(still_open < c.idle, "{} of {} open", still_open, c.idle);
            }
            let (over, few, slow) = seen.get();
            seen.set((
                over + usize::from(lasting > 1024),
                few + usize::from(c.few_files),
                slow.max(slowest),
            ));
            drop((idle, trickling));
            prop_assert_eq!(&server.eval((0.3, 0.5, 0.9))["status"], "ok");
            Ok(())
        })
        .unwrap();
    let (over, few, slow) = seen.get();
    eprintln!(
        "{} crowds: {over} beyond 1024 clients, {few} under ulimit -n 128; slowest answer {slow:?}",
        runner.config().cases
    );
}

#[test]
fn a_declared_body_over_the_limit_is_refused_from_the_header() {
    // The default timeout: waiting for the body would take 10 s.
    let server = Server::start(&example("reference.toml"));
    let host = server.addr().to_string();
    let mut s = server.connect();
    s.write_all(
        format!("POST /api/eval HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\nContent-Length: 10485760\r\n\r\n")
            .as_bytes(),
    )
    .unwrap();
    let t = Instant::now();
    let (status, _, body) = read_answer(&mut s).expect("an answer");
    let text = String::from_utf8_lossy(&body);
    assert_eq!(status, 413, "{text}");
    assert!(
        error_of(&text).starts_with("Content-Length: 10485760 bytes is over the limit of 4096"),
        "{text}"
    );
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
}

#[test]
fn malformed_heads_get_a_json_refusal_naming_the_field() {
    let server = Server::start(&example("reference.toml"));
    let host = server.addr().to_string();
    let post = |headers: &str| {
        format!(
            "POST /api/eval HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n{headers}\r\n"
        )
    };
    for (request, status, start) in [
        (
            post("Content-Length: -1\r\n"),
            400,
            "Content-Length: '-1' is not",
        ),
        (
            post("Content-Length: 12abc\r\n"),
            400,
            "Content-Length: '12abc' is not",
        ),
        (
            post("Content-Length: \r\n"),
            400,
            "Content-Length: '' is not",
        ),
        (
            post("Content-Length: 99999999999999999999999\r\n"),
            400,
            "Content-Length: '99999999999999999999999' is",
        ),
        (
            post("Content-Length: 5\r\nContent-Length: 6\r\n"),
            400,
            "Content-Length: conflicting values 5 and 6",
        ),
        (
            post("Content-Length: 5, 5\r\n"),
            400,
            "Content-Length: '5, 5' is not",
        ),
        (
            post("Transfer-Encoding: chunked\r\n"),
            411,
            "Transfer-Encoding: 'chunked' is not accepted",
        ),
        (post("Bad Name: 1\r\n"), 400, "header line 4: 'Bad Name: 1'"),
        (post("NoColon\r\n"), 400, "header line 4: 'NoColon'"),
        (
            "\x01\x02 garbage\r\n\r\n".to_string(),
            400,
            "request line: ",
        ),
        ("GET\r\n\r\n".to_string(), 400, "request line: 'GET'"),
        (
            format!("GET /api/design HTTP/9.9\r\nHost: {host}\r\n\r\n"),
            505,
            "request line: 'GET /api/design HTTP/9.9'",
        ),
        (
            format!("GET /a\x7fb HTTP/1.1\r\nHost: {host}\r\n\r\n"),
            400,
            "request line: ",
        ),
    ] {
        let mut s = server.connect();
        s.write_all(request.as_bytes()).unwrap();
        let t = Instant::now();
        let (got, head, body) =
            read_answer(&mut s).unwrap_or_else(|| panic!("no answer to {request:?}"));
        let text = String::from_utf8_lossy(&body);
        assert_eq!(got, status, "{request:?}: {head}\n{text}");
        let msg = error_of(&text);
        assert!(
            msg.starts_with(start),
            "{request:?}: '{msg}' should start with '{start}'"
        );
        assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    }
    // A bad head after a good one on the same kept-alive connection.
    let mut s = server.connect();
    s.write_all(format!("GET /api/design HTTP/1.1\r\nHost: {host}\r\n\r\n").as_bytes())
        .unwrap();
    assert_eq!(read_answer(&mut s).expect("first answer").0, 200);
    s.write_all(b"GET /api/design HTTP/1.1\r\nContent-Length: x\r\n\r\n")
        .unwrap();
    let (got, _, body) = read_answer(&mut s).expect("second answer");
    assert_eq!(got, 400);
    assert!(error_of(&String::from_utf8_lossy(&body)).starts_with("Content-Length: 'x' is not"));
    assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
}

#[test]
fn grid_requests_beyond_two_get_503_until_a_slot_is_free() {
    let server = Server::start_with(&example("optimum.toml"), &["--timeout-ms", "2000"]);
    let host = server.addr().to_string();
    // Two clients ask for the largest grid (about 12 MB of JSON) and do not read it.
    let request = format!("GET /api/grid?nx=181&nz=220 HTTP/1.1\r\nHost: {host}\r\n\r\n");
    let mut stalled: Vec<TcpStream> = (0..2)
        .map(|_| {
            let mut s = server.connect();
            s.write_all(request.as_bytes()).unwrap();
            s
        })
        .collect();
    std::thread::sleep(Duration::from_millis(400));
    let mut r = server
        .agent
        .get(&format!("{}/api/grid?nx=3&nz=4", server.base))
        .call()
        .unwrap();
    assert_eq!(r.status().as_u16(), 503);
    assert_eq!(
        r.headers().get("retry-after").map(|v| v.to_str().unwrap()),
        Some("1")
    );
    let text = r.body_mut().read_to_string().unwrap();
    assert!(
        error_of(&text).starts_with("/api/grid: 2 grids are being computed or sent"),
        "{text}"
    );
    // The cheap endpoints are not limited.
    assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
    // The stalled readers are dropped after the timeout, which frees their slots.
    std::thread::sleep(Duration::from_millis(4000));
    let g = server.json("/api/grid?nx=3&nz=4");
    assert_eq!(g["cells"].as_array().unwrap().len(), 12);
    for s in &mut stalled {
        let (got, _) = read_until_closed(s);
        let text = String::from_utf8_lossy(&got);
        let length: usize = text
            .lines()
            .find_map(|l| l.strip_prefix("content-length: "))
            .expect("a content-length")
            .trim()
            .parse()
            .unwrap();
        let body = got.len() - text.find("\r\n\r\n").unwrap() - 4;
        assert!(body < length, "the stalled answer was sent whole");
    }
}

#[test]
fn a_foreign_host_is_refused_on_loopback() {
    let server = Server::start(&example("reference.toml"));
    let port = server.port();
    let get = |host: &str, target: &str| {
        server.raw(format!("GET {target} HTTP/1.1\r\n{host}Connection: close\r\n\r\n").as_bytes())
    };
    for (host, target, status, start) in [
        (
            format!("Host: evil.example:{port}\r\n"),
            "/api/design",
            421,
            format!("Host: 'evil.example:{port}' is not this server"),
        ),
        (
            format!("Host: evil.example:{port}\r\n"),
            "/",
            421,
            "Host: 'evil.example".into(),
        ),
        (
            format!("Host: 127.0.0.1:{}\r\n", port.wrapping_add(1)),
            "/api/design",
            421,
            "Host: '127.0.0.1:".into(),
        ),
        (String::new(), "/api/design", 421, "Host: missing".into()),
        (
            format!("Host: 127.0.0.1:{port}\r\nHost: evil.example\r\n"),
            "/api/design",
            400,
            "Host: given more than once".into(),
        ),
        (
            format!("Host: 127.0.0.1:{port}\r\n"),
            "http://evil.example/api/design",
            421,
            "request target: 'evil.example' is not this server".into(),
        ),
    ] {
        let (got, text) = get(&host, target);
        assert_eq!(got, status, "{host:?} {target}: {text}");
        let msg = error_of(&text);
        assert!(
            msg.starts_with(&start),
            "'{msg}' should start with '{start}'"
        );
    }
    for host in [
        format!("localhost:{port}"),
        format!("LocalHost:{port}"),
        format!("127.0.0.1:{port}"),
        format!("[::1]:{port}"),
    ] {
        let (status, text) = get(&format!("Host: {host}\r\n"), "/api/design");
        assert_eq!(status, 200, "{host}: {text}");
    }
}

#[test]
fn bodies_must_be_json_objects_with_each_key_once() {
    let server = Server::start(&example("reference.toml"));
    let pose = br#"{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9}"#;
    for path in ["/api/eval", "/api/geometry"] {
        let (status, text) = server.post_typed(path, "text/plain", pose);
        assert_eq!(status, 415, "{text}");
        assert!(
            error_of(&text)
                .starts_with("Content-Type: 'text/plain'; the body must be application/json"),
            "{text}"
        );
        let (status, text) = server.post_typed(path, "application/json; charset=latin1", pose);
        assert_eq!(status, 415, "{text}");
        let (status, text) = server.post_typed(path, "Application/JSON; charset=UTF-8", pose);
        assert_eq!(status, 200, "{text}");
        let (status, text) = server.raw(
            format!(
                "POST {path} HTTP/1.1\r\nHost: {}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{}",
                server.addr(),
                pose.len(),
                String::from_utf8_lossy(pose)
            )
            .as_bytes(),
        );
        assert_eq!(status, 415, "{text}");
        assert!(
            error_of(&text).starts_with("Content-Type: missing"),
            "{text}"
        );
        for (body, start) in [
            (
                &br#"{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9, "xi_x": 0.6}"#[..],
                "xi_x: given more than once",
            ),
            (
                br#"{"phi": 0.9, "phi": 0.9, "xi_z": 0.3, "xi_x": 0.5}"#,
                "phi: given more than once",
            ),
        ] {
            let (status, text) = server.post(path, body);
            assert_eq!(status, 400, "{text}");
            assert!(error_of(&text).starts_with(start), "{text}");
        }
    }
    // A request head over 8 KiB.
    let (status, _) = server.raw(
        format!(
            "GET /api/design HTTP/1.1\r\nHost: {}\r\nX-Big: {}\r\nConnection: close\r\n\r\n",
            server.addr(),
            "a".repeat(10_000)
        )
        .as_bytes(),
    );
    assert_eq!(status, 431);
}

#[test]
fn design_tells_the_file_name_and_elbows_as_signs() {
    let design = example("optimum.toml");
    let server = Server::start(&design);
    let (status, text) = server.get("/api/design");
    assert_eq!(status, 200);
    let d: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(d["file"], "optimum.toml");
    assert!(d.get("path").is_none(), "{text}");
    let dir = design.parent().unwrap().canonicalize().unwrap();
    assert!(!text.contains(dir.to_str().unwrap()), "{text}");
    assert!(!text.contains("examples"), "{text}");
    assert_eq!(d["mechanism"]["elbow"], serde_json::json!([-1, -1, -1]));
    assert!(!text.contains("Minus") && !text.contains("Plus"), "{text}");
}

#[test]
fn field_hands_out_phi_that_eval_accepts() {
    let server = Server::start(&example("reference.toml"));
    let d = server.json("/api/design");
    let (lo, hi) = (
        d["limits"]["phi"][0].as_f64().unwrap(),
        d["limits"]["phi"][1].as_f64().unwrap(),
    );
    // Constant torsion pi/2: phi = pi/2 - xi_z = 7.77 rad at xi_z = -6.2, beyond one turn.
    for xi_z in [-6.2, -5.0, 0.3, 6.2] {
        let f = server.json(&format!("/api/field?xi_x=0.3&xi_z={xi_z}"));
        let phi = f["phi"].as_f64().unwrap();
        assert!((lo..=hi).contains(&phi), "xi_z {xi_z}: phi {phi}");
        // The same orientation as the field's own value.
        let want = std::f64::consts::FRAC_PI_2 - xi_z;
        let turns = (want - phi) / std::f64::consts::TAU;
        assert!((turns - turns.round()).abs() < 1e-12, "{want} vs {phi}");
        assert!((f["torsion"].as_f64().unwrap() - (xi_z + phi)).abs() < 1e-15);
        let e = server.eval((xi_z, 0.3, phi));
        assert_eq!(e["status"], "ok", "{e}");
    }
    // The limits are what /api/eval accepts.
    let post = |phi: f64| {
        server
            .post(
                "/api/eval",
                format!(r#"{{"xi_z": 0.3, "xi_x": 0.5, "phi": {phi:?}}}"#).as_bytes(),
            )
            .0
    };
    assert_eq!(post(hi), 200);
    assert_eq!(post(lo), 200);
    assert_eq!(post(hi + 1e-9), 400);
    assert_eq!(post(lo - 1e-9), 400);
}
