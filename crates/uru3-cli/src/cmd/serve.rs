//! `uru3 serve`: an HTTP server (hyper and axum on tokio) for one design that serves the 3-D
//! viewer page and a small JSON API over the library. Bound to 127.0.0.1 by default; the page
//! and its bundled JavaScript (three.js, built from `viewer/` by esbuild) are compiled into the
//! binary, so nothing is fetched at run time.
//!
//! | route | answer |
//! | --- | --- |
//! | `GET /` | the viewer page |
//! | `GET /viewer.js` | the page's bundled script |
//! | `POST /api/eval` `{"xi_z", "xi_x", "phi"}` | the object `uru3 eval --json` prints for that pose ([`uru3_answers::answers::pose::PoseAnswer`], with `hardware` for a design with `[hardware]` and `calibrated` for one with `[calibration]`) |
//! | `POST /api/geometry` (same body) | [`uru3::kinematics::ik::PoseGeometry`]: joints, axes, constraint-force lines, per limb, also at unreachable or singular poses |
//! | `GET /api/field?xi_x=&xi_z=` | the redundant angle the heat map's field gives at that tilt |
//! | `GET /api/grid?nx=&nz=` | the index over an `nx × nz` workspace grid under that field |
//! | `GET /api/design` | the design's file name (not its path), the mechanism constants (elbows as `±1`, as in design files), tolerance, workspace, margins, field summary (`source`, `kind`, and `order` and `knots` for the Fourier kinds or `extent` and `cells` for the surface kind), the pose `limits`, and for a design with `[hardware]` its `hardware` (every key, `null` where not given) |
//!
//! Pose angles have one admissible range, [`POSE_LIMITS`] (rad): `/api/eval` and
//! `/api/geometry` check bodies against it, `/api/field` its query; `/api/field` and
//! `/api/grid` hand out `phi` within it (brought in by whole turns where the field's value lies
//! outside, the same orientation), so every pose the API gives can be sent back; `/api/design`
//! reports it.
//!
//! Limits, so that no client can hang the server or exhaust it:
//!
//! - the timeout ([`DEFAULT_TIMEOUT`], 10 s): a request head must arrive within it (also the
//!   longest idle time of a kept-alive connection), a request body within it (else 408), and a
//!   response the client stops reading for that long ends the connection;
//! - at most [`conn::MAX_CONNECTIONS`] connections at once (fewer if file descriptors run
//!   out): beyond them the one silent for longest with no request being answered is closed to
//!   admit the new one, so idle and slow clients cannot delay others ([`conn`]);
//! - request heads of at most [`conn::MAX_HEAD_BYTES`] (else 431), judged whole before any
//!   handler runs ([`gate`]): a declared body over [`BODY_LIMIT`] is 413 from the header, a
//!   `Content-Length` that is not one length in digits 400, any `Transfer-Encoding` 411, a
//!   request line or header line that is not HTTP/1.1 400 (505 for another version);
//! - at most [`GRID_JOBS`] `/api/grid` answers computed or being sent at once; beyond them 503
//!   with `Retry-After: 1`;
//! - bodies must be `Content-Type: application/json` (else 415), one JSON object with exactly
//!   the keys named, each once (else 400 naming the key);
//! - bound to a loopback address, the server answers only requests whose `Host` is
//!   `localhost`, `127.0.0.1`, `[::1]` or the bound address, with the served port (else 421): a
//!   web page elsewhere cannot reach the API through DNS rebinding.
//!
//! Every refusal is `{"error": "..."}` naming the field, line, header or limit (a head that does
//! not arrive within the timeout is closed without an answer); no request can make a handler
//! panic (no `unwrap` on request data).

mod conn;
mod gate;

use crate::args::ServeArgs;
use anyhow::{Context, Result};
use axum::body::{Body, Bytes};
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{DefaultBodyLimit, FromRequest, Query, Request, State};
use axum::http::{header, HeaderMap, Method, StatusCode, Uri};
use axum::middleware::{from_fn_with_state, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use std::f64::consts::FRAC_PI_2;
use std::io::Write;
use std::net::{IpAddr, SocketAddr};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Semaphore;
use uru3::eval::batch::{Batch, Code, Columns};
use uru3::eval::kernel::evaluate_batch;
use uru3::eval::report::{evaluate_pose, Detail};
use uru3::eval::workspace::Resolution;
use uru3::io::design_file::DesignFile;
use uru3::kinematics::ik::pose_geometry;
use uru3::model::field::Field;
use uru3::model::modes::Margins;
use uru3::model::outcome::Status;
use uru3::model::pose::Pose;
use uru3_answers::answers::pose::{pose_answer, PoseAnswer};
use uru3_answers::io::input::{load_design, InputError};
use uru3_answers::io::pose_csv::PoseBlock;

/// The page (as written), and the script esbuild bundled from `viewer/src/main.js` and three.js
/// (`npm run build` in `viewer/`; the bundle is committed so that `cargo build` needs neither npm
/// nor the network).
const INDEX_HTML: &str = include_str!("../../../../viewer/src/index.html");
const VIEWER_JS: &str = include_str!("../../../../viewer/dist/viewer.js");

/// Largest request body accepted (bytes); a pose needs well under 200.
pub const BODY_LIMIT: usize = 4096;

/// The connection timeout (request head, idle keep-alive, request body, stalled response);
/// `--timeout-ms` (hidden, for tests) overrides it.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(10);

/// `/api/grid` answers computed or being sent at once: each holds up to a few MB (40 000 cells)
/// and a core, and the machine may have two.
pub const GRID_JOBS: usize = 2;

/// The pose angles the API accepts and hands out (rad): the library's one range of every pose a
/// user gives, [`uru3::model::pose::POSE_LIMITS`], so that every pose it hands out can be sent
/// back.
pub use uru3::model::pose::{PoseLimits, POSE_LIMITS};
mod body;
use body::{check_angle, pose_of};

/// Grid sizes the heat-map endpoint accepts, and its default.
const NX_RANGE: (usize, usize) = (2, 181);
const NZ_RANGE: (usize, usize) = (3, 720);
const MAX_CELLS: usize = 40_000;
const DEFAULT_GRID: Resolution = Resolution { n_x: 25, n_z: 72 };

/// Heat map of a design without a saved `[workspace]`/`[field]`: the paper's inclination range
/// with a constant torsion of π/2, midway between the constraint singularities `sigma = 0, π`
/// of the vertical (CONVENTIONS §2).
const DEFAULT_XI_X_MAX: f64 = 1.3;
const DEFAULT_TORSION: f64 = FRAC_PI_2;

/// The design being served and the field its heat map and "follow the field" use.
struct App {
    /// The design's file name (its directory is not told to clients).
    file: Option<String>,
    design: DesignFile,
    field: Field,
    xi_x_max: f64,
    /// `design` (the saved field) or `constant torsion`.
    field_source: &'static str,
    margins: Margins,
    /// The longest wait for a request body.
    timeout: Duration,
    /// [`GRID_JOBS`] permits for `/api/grid`.
    grid_slots: Arc<Semaphore>,
}

/// Run `uru3 serve` until interrupted (Ctrl-C): exit status 0.
pub fn run(args: &ServeArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    let ip: IpAddr = args.bind.parse().map_err(|_| {
        InputError(format!(
            "--bind: '{}' is not an IP address (e.g. 127.0.0.1)",
            args.bind
        ))
    })?;
    let timeout = match args.timeout_ms {
        None => DEFAULT_TIMEOUT,
        Some(0) => return Err(InputError("--timeout-ms: must be at least 1".into()).into()),
        Some(ms) => Duration::from_millis(ms),
    };
    let file = args
        .design
        .file_name()
        .map(|f| f.to_string_lossy().into_owned());
    let app = Arc::new(App::new(file, design, timeout)?);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    let listener = {
        let _in_runtime = runtime.enter();
        conn::listen(SocketAddr::new(ip, args.port)).with_context(|| {
            format!(
                "cannot listen on {ip}:{}; choose another --port (0 picks a free one)",
                args.port
            )
        })?
    };
    let addr = listener.local_addr()?;
    if !ip.is_loopback() {
        eprintln!("warning: serving on {ip}, which is not a loopback address: the API has no authentication and no Host check");
    }
    let hosts = Arc::new(HostGuard::for_address(addr));
    runtime.block_on(async move {
        {
            let mut out = std::io::stdout().lock();
            writeln!(out, "listening on http://{addr}/")?;
            out.flush()?;
        }
        conn::serve(listener, router(app, hosts), timeout, async {
            // If the signal handler cannot be installed the server runs until killed.
            if tokio::signal::ctrl_c().await.is_err() {
                std::future::pending::<()>().await;
            }
        })
        .await;
        anyhow::Ok(())
    })?;
    Ok(ExitCode::SUCCESS)
}

impl App {
    fn new(file: Option<String>, design: DesignFile, timeout: Duration) -> Result<Self> {
        let (field, xi_x_max, field_source, margins) = match (&design.workspace, &design.field) {
            (Some(ws), Some(field)) => (field.clone(), ws.xi_x_max, "design", ws.margins),
            _ => (
                Field::constant_torsion(DEFAULT_TORSION, 0, vec![0.0])
                    .map_err(|e| anyhow::anyhow!("building the default field: {e}"))?,
                DEFAULT_XI_X_MAX,
                "constant torsion",
                Margins::default(),
            ),
        };
        Ok(Self {
            file,
            design,
            field,
            xi_x_max,
            field_source,
            margins,
            timeout,
            grid_slots: Arc::new(Semaphore::new(GRID_JOBS)),
        })
    }

    /// The pose the heat map's field gives at the tilt `(xi_x, xi_z)` (rad), `phi` within
    /// [`POSE_LIMITS`].
    fn field_pose(&self, pose: Pose) -> Pose {
        Pose::new(pose.xi_z, pose.xi_x, POSE_LIMITS.bring_phi(pose.phi))
    }
}

fn router(app: Arc<App>, hosts: Arc<HostGuard>) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/viewer.js", get(script))
        .route("/api/eval", post(eval))
        .route("/api/geometry", post(geometry))
        .route("/api/field", get(field))
        .route("/api/grid", get(grid))
        .route("/api/design", get(design))
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .with_state(app)
        .layer(from_fn_with_state(hosts, check_host))
}

/// The `Host` values a loopback server answers (`None`: bound elsewhere, any host).
struct HostGuard {
    allowed: Option<Vec<String>>,
}

impl HostGuard {
    /// For a server listening on `addr`: on loopback, `localhost`, `127.0.0.1`, `[::1]` and the
    /// bound address, each with the port (also without it on port 80).
    fn for_address(addr: SocketAddr) -> Self {
        if !addr.ip().is_loopback() {
            return Self { allowed: None };
        }
        let port = addr.port();
        let bound = SocketAddr::new(addr.ip(), port).to_string();
        let bare = bound
            .strip_suffix(&format!(":{port}"))
            .unwrap_or(&bound)
            .to_string();
        let mut names = vec!["localhost".to_string(), "127.0.0.1".into(), "[::1]".into()];
        if !names.contains(&bare) {
            names.push(bare);
        }
        let mut allowed: Vec<String> = names.iter().map(|n| format!("{n}:{port}")).collect();
        if port == 80 {
            allowed.extend(names);
        }
        Self {
            allowed: Some(allowed),
        }
    }

    /// Why a request with this `Host` header (and request-target authority) is refused.
    fn refusal(&self, host: Option<&str>, authority: Option<&str>) -> Option<String> {
        let allowed = self.allowed.as_ref()?;
        let ok = |h: &str| allowed.iter().any(|a| a.eq_ignore_ascii_case(h));
        let expected = || allowed[..3].join(", ");
        match (host, authority) {
            (None, _) => Some(format!(
                "Host: missing; this loopback server answers only {}",
                expected()
            )),
            (Some(h), _) if !ok(h) => Some(format!(
                "Host: '{h}' is not this server (a guard against DNS rebinding); use {}",
                expected()
            )),
            (_, Some(a)) if !ok(a) => Some(format!(
                "request target: '{a}' is not this server; use {}",
                expected()
            )),
            _ => None,
        }
    }
}

/// Refuse (421) a request whose `Host` is not this loopback server.
async fn check_host(State(hosts): State<Arc<HostGuard>>, req: Request, next: Next) -> Response {
    let mut hosts_given = req.headers().get_all(header::HOST).iter();
    let host = hosts_given
        .next()
        .map(|h| h.to_str().unwrap_or("(not text)"));
    if hosts_given.next().is_some() {
        return ApiError::bad("Host: given more than once").into_response();
    }
    let authority = req.uri().authority().map(|a| a.as_str());
    match hosts.refusal(host, authority) {
        Some(message) => ApiError {
            status: StatusCode::MISDIRECTED_REQUEST,
            message,
        }
        .into_response(),
        None => next.run(req).await,
    }
}

/// A request the API refuses: status and a one-line message naming the field.
#[derive(Debug)]
struct ApiError {
    status: StatusCode,
    message: String,
}

impl ApiError {
    fn bad(message: impl Into<String>) -> Self {
        Self {
            status: StatusCode::BAD_REQUEST,
            message: message.into(),
        }
    }
}

/// The body of every refusal: `{"error": message}`.
fn error_json(message: &str) -> serde_json::Value {
    serde_json::json!({ "error": message })
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut r = (self.status, Json(error_json(&self.message))).into_response();
        if self.status == StatusCode::SERVICE_UNAVAILABLE {
            r.headers_mut()
                .insert(header::RETRY_AFTER, header::HeaderValue::from_static("1"));
        }
        r
    }
}

type ApiResult<T> = Result<Json<T>, ApiError>;

async fn index() -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        INDEX_HTML,
    )
}

async fn script() -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "text/javascript; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        VIEWER_JS,
    )
}

async fn not_found(method: Method, uri: Uri) -> ApiError {
    ApiError {
        status: StatusCode::NOT_FOUND,
        message: format!("no route {method} {}", uri.path()),
    }
}

async fn method_not_allowed(method: Method, uri: Uri) -> ApiError {
    ApiError {
        status: StatusCode::METHOD_NOT_ALLOWED,
        message: format!("{} does not accept {method}", uri.path()),
    }
}

async fn eval(State(app): State<Arc<App>>, req: Request) -> ApiResult<PoseAnswer> {
    let pose = pose_of(&app, req).await?;
    // The same answer as `uru3 eval --json` (its `hardware` key for a `[hardware]` design).
    Ok(Json(pose_answer(&app.design, &pose)))
}

async fn geometry(
    State(app): State<Arc<App>>,
    req: Request,
) -> ApiResult<uru3::kinematics::ik::PoseGeometry> {
    let pose = pose_of(&app, req).await?;
    pose_geometry(&app.design.mechanism, &pose)
        .map(Json)
        .map_err(|e| ApiError::bad(e.to_string()))
}

/// Query parameters as name → text, refusing unknown and repeated names.
fn query_map(
    q: Result<Query<Vec<(String, String)>>, QueryRejection>,
    allowed: &[&str],
) -> Result<Vec<(String, String)>, ApiError> {
    let Query(pairs) = q.map_err(|r| ApiError::bad(format!("query: {}", r.body_text())))?;
    for (i, (k, _)) in pairs.iter().enumerate() {
        if !allowed.contains(&k.as_str()) {
            return Err(ApiError::bad(format!(
                "unknown query parameter '{k}': expected {}",
                allowed.join(", ")
            )));
        }
        if pairs[..i].iter().any(|(p, _)| p == k) {
            return Err(ApiError::bad(format!("{k}: given more than once")));
        }
    }
    Ok(pairs)
}

fn lookup<'a>(pairs: &'a [(String, String)], name: &str) -> Option<&'a str> {
    pairs
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

#[derive(serde::Serialize)]
struct FieldAnswer {
    xi_z: f64,
    xi_x: f64,
    phi: f64,
    torsion: f64,
    source: &'static str,
}

async fn field(
    State(app): State<Arc<App>>,
    q: Result<Query<Vec<(String, String)>>, QueryRejection>,
) -> ApiResult<FieldAnswer> {
    let pairs = query_map(q, &["xi_x", "xi_z"])?;
    let angle = |name: &'static str| -> Result<f64, ApiError> {
        let text = lookup(&pairs, name)
            .ok_or_else(|| ApiError::bad(format!("{name}: missing query parameter (rad)")))?;
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| ApiError::bad(format!("{name}: '{text}' is not a number")))?;
        check_angle(name, v)
    };
    let (xi_x, xi_z) = (angle("xi_x")?, angle("xi_z")?);
    let pose = app.field_pose(app.field.pose(xi_x, xi_z));
    if !pose.phi.is_finite() {
        return Err(ApiError::bad(format!(
            "xi_x, xi_z: the field gives no finite phi at ({xi_x}, {xi_z})"
        )));
    }
    Ok(Json(FieldAnswer {
        xi_z,
        xi_x,
        phi: pose.phi,
        torsion: pose.torsion(),
        source: app.field_source,
    }))
}

/// One heat-map cell: the pose the field gives there and its summary evaluation.
#[derive(serde::Serialize)]
struct GridCell {
    xi_x: f64,
    xi_z: f64,
    phi: f64,
    status: Status,
    error_index: Option<f64>,
    det_q: Option<f64>,
    det_m: Option<f64>,
    min_limb_measure: Option<f64>,
    reason: Option<String>,
}

#[derive(serde::Serialize)]
struct GridAnswer {
    nx: usize,
    nz: usize,
    xi_x_max: f64,
    source: &'static str,
    /// Row-major in (`xi_x`, `xi_z`), `xi_x` from 0 to `xi_x_max`, `xi_z` over `[0, 2π)`.
    cells: Vec<GridCell>,
}

fn parse_count(
    pairs: &[(String, String)],
    name: &str,
    default: usize,
    range: (usize, usize),
) -> Result<usize, ApiError> {
    let Some(text) = lookup(pairs, name) else {
        return Ok(default);
    };
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| ApiError::bad(format!("{name}: '{text}' is not a whole number")))?;
    if n < range.0 || n > range.1 {
        return Err(ApiError::bad(format!(
            "{name}: {n} is out of range: it must lie in [{}, {}]",
            range.0, range.1
        )));
    }
    Ok(n)
}

async fn grid(
    State(app): State<Arc<App>>,
    q: Result<Query<Vec<(String, String)>>, QueryRejection>,
) -> Result<Response, ApiError> {
    let pairs = query_map(q, &["nx", "nz"])?;
    let res = Resolution {
        n_x: parse_count(&pairs, "nx", DEFAULT_GRID.n_x, NX_RANGE)?,
        n_z: parse_count(&pairs, "nz", DEFAULT_GRID.n_z, NZ_RANGE)?,
    };
    if res.n_x * res.n_z > MAX_CELLS {
        return Err(ApiError::bad(format!(
            "nx × nz = {} exceeds {MAX_CELLS} cells",
            res.n_x * res.n_z
        )));
    }
    // Held until the answer has been handed to the connection (or the client is gone).
    let permit = app
        .grid_slots
        .clone()
        .try_acquire_owned()
        .map_err(|_| ApiError {
            status: StatusCode::SERVICE_UNAVAILABLE,
            message: format!(
                "/api/grid: {GRID_JOBS} grids are being computed or sent; try again shortly"
            ),
        })?;
    let json = tokio::task::spawn_blocking(move || {
        let d = &app.design;
        // As `uru3 eval --grid`: the batch kernel for every pose, the scalar path (which names
        // the limb and the reason) for the rows it does not write, so the two give the same
        // digits.
        let poses: Vec<Pose> = res
            .field_poses(&app.field, app.xi_x_max)
            .map(|pose| app.field_pose(pose))
            .collect();
        let block = PoseBlock {
            xi_z: poses.iter().map(|p| p.xi_z).collect(),
            xi_x: poses.iter().map(|p| p.xi_x).collect(),
            phi: poses.iter().map(|p| p.phi).collect(),
        };
        let mut out = Batch::new(poses.len(), Columns::ALL);
        evaluate_batch(&d.mechanism, block.poses(), &mut out);
        let cells = poses
            .iter()
            .enumerate()
            .map(|(i, pose)| {
                let k = out.row(i);
                if k.code == Code::Ok && k.is_finite() {
                    return GridCell {
                        xi_x: pose.xi_x,
                        xi_z: pose.xi_z,
                        phi: pose.phi,
                        status: Status::Ok,
                        error_index: Some(k.index),
                        det_q: Some(k.det_q),
                        det_m: Some(k.det_m),
                        min_limb_measure: Some(k.min_limb),
                        reason: None,
                    };
                }
                let e = evaluate_pose(&d.mechanism, d.tolerance.angle, pose, Detail::Summary);
                GridCell {
                    xi_x: pose.xi_x,
                    xi_z: pose.xi_z,
                    phi: pose.phi,
                    status: e.status,
                    error_index: e.error_index,
                    det_q: e.det_q,
                    det_m: e.det_m,
                    min_limb_measure: e.min_limb_measure,
                    reason: e.reason,
                }
            })
            .collect::<Vec<_>>();
        serde_json::to_vec(&GridAnswer {
            nx: res.n_x,
            nz: res.n_z,
            xi_x_max: app.xi_x_max,
            source: app.field_source,
            cells,
        })
    })
    .await
    .map_err(|e| e.to_string())
    .and_then(|r| r.map_err(|e| e.to_string()))
    .map_err(|e| ApiError {
        status: StatusCode::INTERNAL_SERVER_ERROR,
        message: format!("grid evaluation failed: {e}"),
    })?;
    Ok((
        [(header::CONTENT_TYPE, "application/json")],
        Body::new(conn::HeldBody::new(Bytes::from(json), permit)),
    )
        .into_response())
}

/// Lengths the page needs to size the scene (CONVENTIONS §1), design length unit.
#[derive(serde::Serialize)]
struct Derived {
    rho_b: f64,
    rho_p: f64,
    center_height: f64,
    platform_center_height: f64,
}

#[derive(serde::Serialize)]
struct FieldSummary {
    source: &'static str,
    kind: &'static str,
    /// Fourier order (Fourier kinds only).
    #[serde(skip_serializing_if = "Option::is_none")]
    order: Option<usize>,
    /// Knots in `xi_x`, rad (Fourier kinds only).
    #[serde(skip_serializing_if = "Option::is_none")]
    knots: Option<Vec<f64>>,
    /// Half side of the surface's square in the tilt plane, rad (surface kind only).
    #[serde(skip_serializing_if = "Option::is_none")]
    extent: Option<f64>,
    /// Cells per side (surface kind only).
    #[serde(skip_serializing_if = "Option::is_none")]
    cells: Option<usize>,
    /// The constant torsion, for the default field of a design without one.
    torsion: Option<f64>,
}

#[derive(serde::Serialize)]
struct DesignAnswer {
    /// The design's file name, without its directory.
    file: Option<String>,
    /// The mechanism constants `rp, rb, psi, zeta, l2, l3` (CONVENTIONS §1; lengths in the design's
    /// unit, angles in rad) and `elbow` as `±1`, the convention of design files.
    mechanism: serde_json::Value,
    derived: Derived,
    tolerance: f64,
    /// The design's saved inclination limit, `None` without a `[workspace]`.
    workspace_xi_x_max: Option<f64>,
    /// The inclination limit of the heat map (the saved one, else the default).
    xi_x_max: f64,
    /// The design's margins, else the defaults (0.05 each).
    margins: Margins,
    margins_source: &'static str,
    field: FieldSummary,
    /// [`POSE_LIMITS`]: what `/api/eval` accepts and `/api/field` gives (rad).
    limits: PoseLimits,
    /// The design's `[hardware]` (every key, `null` where not given), only for a design with
    /// one: the page draws the bodies at these sizes.
    #[serde(skip_serializing_if = "Option::is_none")]
    hardware: Option<serde_json::Map<String, serde_json::Value>>,
}

async fn design(State(app): State<Arc<App>>) -> Json<DesignAnswer> {
    let m = &app.design.mechanism;
    let saved = app.design.workspace.is_some();
    Json(DesignAnswer {
        file: app.file.clone(),
        mechanism: serde_json::json!({
            "rp": m.rp(), "rb": m.rb(), "psi": m.psi(), "zeta": m.zeta(), "l2": m.l2(), "l3": m.l3(),
            "elbow": m.elbows().map(|e| e.sign() as i32),
        }),
        derived: Derived {
            rho_b: m.rho_b(),
            rho_p: m.rho_p(),
            center_height: m.center_height(),
            platform_center_height: m.platform_center_height(),
        },
        tolerance: app.design.tolerance.angle,
        workspace_xi_x_max: app.design.workspace.map(|w| w.xi_x_max),
        xi_x_max: app.xi_x_max,
        margins: app.margins,
        margins_source: if saved { "design" } else { "default" },
        field: FieldSummary {
            source: app.field_source,
            kind: app.field.kind().as_str(),
            order: app.field.extent().is_none().then(|| app.field.order()),
            knots: app
                .field
                .extent()
                .is_none()
                .then(|| app.field.knots().to_vec()),
            extent: app.field.extent(),
            cells: app.field.cells(),
            torsion: (!saved).then_some(DEFAULT_TORSION),
        },
        limits: POSE_LIMITS,
        hardware: (!app.design.hardware.is_empty()).then(|| {
            app.design
                .hardware
                .entries()
                .into_iter()
                .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
                .collect()
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use body::{check_json_type, key_before, offset_of, parse_pose_body, repeated_key};
    use std::f64::consts::{PI, TAU};

    #[test]
    fn pose_body_validation_names_the_field() {
        let ok = parse_pose_body(br#"{"xi_z":0.3,"xi_x":0.5,"phi":0.9}"#).unwrap();
        assert_eq!(ok, Pose::new(0.3, 0.5, 0.9));
        let msg = |b: &[u8]| parse_pose_body(b).unwrap_err().message;
        assert!(msg(br#"{"xi_z":0.3,"xi_x":1e999,"phi":0.9}"#).starts_with("xi_x: "));
        assert!(msg(br#"{"xi_z":0.3,"phi":0.9}"#).starts_with("xi_x: missing"));
        assert!(
            msg(br#"{"xi_z":"NaN","xi_x":0.5,"phi":0.9}"#).starts_with("xi_z: expected a number")
        );
        assert!(
            msg(br#"{"xi_z":0.3,"xi_x":-0.1,"phi":0.9}"#).starts_with("xi_x: -0.1 is out of range")
        );
        assert!(msg(br#"{"xi_z":0.3,"xi_x":0.5,"phi":7}"#).starts_with("phi: 7 is out of range"));
        assert!(
            msg(br#"{"xi_z":0.3,"xi_x":0.5,"phi":0.9,"psi":1}"#).starts_with("unknown field 'psi'")
        );
        assert!(msg(b"[1,2,3]").starts_with("the request body must be a JSON object"));
        assert!(msg(b"{\"xi_z\":0.3,\n\"xi_x\": NaN}")
            .starts_with("xi_x: the request body is not valid JSON"));
        assert!(msg(b"\xff\xfe").contains("not valid JSON"));
    }

    #[test]
    fn repeated_keys_json_types_and_hosts() {
        assert_eq!(
            repeated_key(br#"{"a":1,"b":{"c":2},"a":3}"#),
            Some("a".into())
        );
        assert_eq!(
            repeated_key(br#"{"a":1,"b":2,"b":2,"a":1}"#),
            Some("b".into())
        );
        assert_eq!(repeated_key(br#"{"a":{"x":1,"x":2}}"#), None);
        assert_eq!(repeated_key(br#"{"a":1,"b":2}"#), None);
        let typed = |t: &str| {
            let mut h = HeaderMap::new();
            h.insert(header::CONTENT_TYPE, t.parse().unwrap());
            check_json_type(&h).map_err(|e| e.status)
        };
        assert_eq!(typed("application/json"), Ok(()));
        assert_eq!(typed("application/json;charset=\"utf-8\""), Ok(()));
        for bad in [
            "text/plain",
            "application/json; boundary=x",
            "application/jsonx",
        ] {
            assert_eq!(typed(bad), Err(StatusCode::UNSUPPORTED_MEDIA_TYPE), "{bad}");
        }
        let g = HostGuard::for_address("127.0.0.2:80".parse().unwrap());
        for ok in ["127.0.0.2:80", "localhost", "[::1]", "127.0.0.1:80"] {
            assert_eq!(g.refusal(Some(ok), None), None, "{ok}");
        }
        assert!(g.refusal(Some("127.0.0.2:81"), None).is_some());
        let any = HostGuard::for_address("0.0.0.0:8080".parse().unwrap());
        assert_eq!(any.refusal(Some("example.org"), None), None);
    }

    #[test]
    fn phi_is_brought_into_the_limits_by_whole_turns() {
        assert_eq!(POSE_LIMITS.bring_phi(6.0), 6.0);
        assert_eq!(POSE_LIMITS.bring_phi(-TAU), -TAU);
        let p = POSE_LIMITS.bring_phi(7.0);
        assert!((p - (7.0 - TAU)).abs() < 1e-15, "{p}");
        let p = POSE_LIMITS.bring_phi(-40.0);
        assert!(p > -PI && p <= PI && ((p + 40.0) / TAU).fract().abs() < 1e-12);
    }

    #[test]
    fn key_before_finds_the_enclosing_key() {
        let t = r#"{"a": 1, "xi_x" :  1e999}"#;
        assert_eq!(key_before(t, t.find("1e").unwrap() + 3), Some("xi_x"));
        assert_eq!(key_before("[1e999]", 4), None);
        assert_eq!(key_before(r#"{"xi_x": 0.5,"#, 13), None);
        assert_eq!(offset_of("ab\ncd", 2, 2), 5);
    }
}
