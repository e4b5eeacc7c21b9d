//! The connection layer of `uru3 serve`: its own accept loop over hyper's HTTP/1 server (axum's
//! `serve` sets no timeouts), so that no client can hold the server's sockets or memory, and no
//! idle or slow client can delay another:
//!
//! - connections are accepted as soon as they arrive, up to [`MAX_CONNECTIONS`] open at once
//!   (and as many as the process's file descriptors allow). At that bound the connection that
//!   has gone longest without a step forward (being accepted, a whole request received, a byte
//!   of an answer written), among those with no request being answered, is closed to admit
//!   the new one: silent clients, heads or bodies sent byte by byte (trickled bytes are no
//!   step), kept-alive connections between requests and answers the client stops reading all
//!   give way to a client that sends its request. Only when every connection has a request being answered
//!   do new clients wait in the kernel's queue ([`BACKLOG`]);
//! - every request head (at most [`MAX_HEAD_BYTES`]) is read whole and judged by
//!   [`super::gate`] before hyper sees it: a refused head is answered with the API's JSON error
//!   and the connection closed;
//! - a request head must arrive within the timeout, which also bounds the idle time of a
//!   kept-alive connection between requests;
//! - a response the client stops reading (no byte written for the timeout) ends the connection;
//! - on Ctrl-C the listener closes and open connections get the timeout to finish.
//!
//! The body timeout and the concurrency limit of the expensive endpoint live with the handlers
//! ([`super`], `uru3 serve`).

use super::gate::{check_head, Head};
use axum::body::{Bytes, HttpBody};
use axum::Router;
use http_body::{Frame, SizeHint};
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::collections::HashMap;
use std::convert::Infallible;
use std::future::Future;
use std::io;
use std::net::SocketAddr;
use std::pin::{pin, Pin};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{ready, Context, Poll};
use std::time::{Duration, Instant};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpSocket, TcpStream};
use tokio::sync::{Notify, OwnedSemaphorePermit};
use tokio::time::Sleep;

/// Connections open at once. An idle one costs a few kilobytes (the buffers of one head), so
/// this bounds the memory of connections to a few megabytes.
pub const MAX_CONNECTIONS: usize = 1024;

/// Largest request head (bytes); a longer one is refused with 431 ([`super::gate`]).
pub const MAX_HEAD_BYTES: usize = 8192;

/// Connections the kernel queues for the accept loop (capped by `net.core.somaxconn`).
pub const BACKLOG: u32 = 1024;

/// Pause after a failed `accept`, or while every connection is busy, instead of spinning.
const ACCEPT_BACKOFF: Duration = Duration::from_millis(100);

/// After a refused head: how long, and how many bytes, the server reads and discards what the
/// client still sends (a body it declared) before closing, so that the kernel does not reset
/// the connection under the answer.
const LINGER: Duration = Duration::from_millis(500);
const LINGER_BYTES: usize = 1 << 20;

/// Bytes read from the socket at a time.
const READ_CHUNK: usize = 4096;

/// A listener on `addr` with a queue of [`BACKLOG`] connections (std's is 128, which a burst of
/// clients overflows before the accept loop runs). Needs a tokio runtime.
pub fn listen(addr: SocketAddr) -> io::Result<TcpListener> {
    let socket = if addr.is_ipv4() {
        TcpSocket::new_v4()?
    } else {
        TcpSocket::new_v6()?
    };
    socket.set_reuseaddr(true)?;
    socket.bind(addr)?;
    socket.listen(BACKLOG)
}

/// Serve `router` on `listener` until `shutdown` completes; `timeout` is the head, idle and
/// write-stall limit of every connection.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    timeout: Duration,
    shutdown: impl Future<Output = ()>,
) {
    let clients = Arc::new(Clients::default());
    let graceful = GracefulShutdown::new();
    let mut shutdown = pin!(shutdown);
    'accept: loop {
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(e) => {
                    // Out of file descriptors: one connection gives its one up (as at the
                    // bound below); any other failure is waited out.
                    if out_of_descriptors(&e) {
                        clients.shed_one();
                    }
                    if clients.wait_for_room(&mut shutdown).await.is_break() {
                        break 'accept;
                    }
                    continue;
                }
            },
            () = &mut shutdown => break 'accept,
        };
        // At the bound, one connection gives way to the new one; if every one has a request
        // being answered, the new one waits for room (and later ones in the kernel's queue).
        if clients.open() >= MAX_CONNECTIONS && !clients.shed_one() {
            while clients.open() >= MAX_CONNECTIONS {
                if clients.wait_for_room(&mut shutdown).await.is_break() {
                    break 'accept;
                }
                clients.shed_one();
            }
        }
        // Small answers go out at once (the viewer's requests are round trips).
        let _ = stream.set_nodelay(true);
        let (id, client) = clients.admit();
        let io = TokioIo::new(ClientIo::new(
            stream,
            client.clone(),
            clients.epoch,
            timeout,
        ));
        let conn = http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(timeout)
            // The gate bounds heads; hyper's buffer only needs room for one and what follows.
            .max_buf_size(4 * MAX_HEAD_BYTES)
            .serve_connection(io, TowerToHyperService::new(router.clone()));
        let conn = graceful.watch(conn);
        let clients = clients.clone();
        tokio::spawn(async move {
            tokio::select! {
                // A failed connection (timeout, reset, bad head) concerns only its client.
                _ = conn => {}
                // Shed to admit another: dropping the connection closes its socket.
                () = client.shed.notified() => {}
            }
            clients.remove(id);
        });
    }
    drop(listener);
    let _ = tokio::time::timeout(timeout, graceful.shutdown()).await;
}

/// Whether a failed `accept` means the process (or system) has no file descriptor to spare.
fn out_of_descriptors(e: &io::Error) -> bool {
    #[cfg(target_os = "linux")]
    {
        matches!(
            e.raw_os_error(),
            Some(libc::EMFILE | libc::ENFILE | libc::ENOBUFS | libc::ENOMEM)
        )
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = e;
        false
    }
}

/// What the accept loop knows of one open connection.
struct Client {
    /// Milliseconds after [`Clients::epoch`] of the connection's last step forward: accepted, a
    /// whole request received, a byte of an answer written. Bytes of a head or body that is
    /// not complete are no step, so a client trickling them ages as a silent one does.
    last: AtomicU64,
    /// A whole request has been received and its answer has not started: never shed.
    busy: AtomicBool,
    /// Chosen to be shed (so that it is not chosen twice).
    shedding: AtomicBool,
    /// Wakes the connection's task to close it.
    shed: Notify,
}

impl Client {
    fn touch(&self, epoch: Instant) {
        self.last.store(millis_since(epoch), Ordering::Relaxed);
    }
}

fn millis_since(epoch: Instant) -> u64 {
    u64::try_from(epoch.elapsed().as_millis()).unwrap_or(u64::MAX)
}

/// The open connections.
struct Clients {
    epoch: Instant,
    open: Mutex<HashMap<u64, Arc<Client>>>,
    next_id: AtomicU64,
    /// Notified when a connection has closed.
    closed: Notify,
}

impl Default for Clients {
    fn default() -> Self {
        Self {
            epoch: Instant::now(),
            open: Mutex::new(HashMap::new()),
            next_id: AtomicU64::new(0),
            closed: Notify::new(),
        }
    }
}

impl Clients {
    fn table(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Arc<Client>>> {
        // The table holds no invariant a panic could break half way.
        self.open.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn open(&self) -> usize {
        self.table().len()
    }

    fn admit(&self) -> (u64, Arc<Client>) {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let client = Arc::new(Client {
            last: AtomicU64::new(millis_since(self.epoch)),
            busy: AtomicBool::new(false),
            shedding: AtomicBool::new(false),
            shed: Notify::new(),
        });
        self.table().insert(id, client.clone());
        (id, client)
    }

    fn remove(&self, id: u64) {
        self.table().remove(&id);
        self.closed.notify_one();
    }

    /// Close the connection that has gone longest without a step forward among those with no
    /// request being answered; `false` if every one is busy or already being shed.
    fn shed_one(&self) -> bool {
        let table = self.table();
        let victim = table
            .values()
            .filter(|c| !c.busy.load(Ordering::Relaxed) && !c.shedding.load(Ordering::Relaxed))
            .min_by_key(|c| c.last.load(Ordering::Relaxed));
        let Some(c) = victim else {
            return false;
        };
        c.shedding.store(true, Ordering::Relaxed);
        c.shed.notify_one();
        true
    }

    /// Wait until a connection closes (at most [`ACCEPT_BACKOFF`]); `Break` on shutdown.
    async fn wait_for_room(
        &self,
        shutdown: &mut Pin<&mut impl Future<Output = ()>>,
    ) -> std::ops::ControlFlow<()> {
        tokio::select! {
            () = self.closed.notified() => std::ops::ControlFlow::Continue(()),
            () = tokio::time::sleep(ACCEPT_BACKOFF) => std::ops::ControlFlow::Continue(()),
            () = shutdown.as_mut() => std::ops::ControlFlow::Break(()),
        }
    }
}

/// Where a connection's inbound bytes stand.
enum Inbound {
    /// At the start of a request head; `scanned` bytes of the inbox hold no line end that has
    /// not been judged.
    Head { scanned: usize },
    /// In a body with this many bytes still to come.
    Body(u64),
    /// The head was refused: hyper reads the end of the stream, and shutting the stream down
    /// sends this answer first.
    Refused(Refused),
}

struct Refused {
    answer: Vec<u8>,
    sent: usize,
    shut: bool,
    linger: Option<Pin<Box<Sleep>>>,
    drained: usize,
}

/// A client's TCP stream as hyper sees it: inbound bytes are held back until the head they
/// belong to has been judged ([`super::gate`]), so hyper reads only accepted heads and their
/// bodies; writes fail with `TimedOut` once one has waited `limit` for the client to read; the
/// connection's activity and whether it is busy are kept for the accept loop.
struct ClientIo {
    stream: TcpStream,
    client: Arc<Client>,
    epoch: Instant,
    stall: Stall,
    /// Bytes read from the client and not yet handed to hyper; the first `cleared` of them
    /// belong to a judged head or its body.
    inbox: Vec<u8>,
    cleared: usize,
    state: Inbound,
    /// The client has closed its side.
    eof: bool,
    /// hyper's read, held back after a refused head while the request before it is still
    /// unanswered: woken when that answer starts.
    held: Option<std::task::Waker>,
}

impl ClientIo {
    fn new(stream: TcpStream, client: Arc<Client>, epoch: Instant, limit: Duration) -> Self {
        Self {
            stream,
            client,
            epoch,
            stall: Stall { limit, clock: None },
            inbox: Vec::new(),
            cleared: 0,
            state: Inbound::Head { scanned: 0 },
            eof: false,
            held: None,
        }
    }

    /// A whole request has arrived: busy until its answer starts.
    fn request_received(&mut self) {
        self.client.touch(self.epoch);
        self.client.busy.store(true, Ordering::Relaxed);
        self.state = Inbound::Head { scanned: 0 };
    }

    /// Judge what the inbox holds (nothing cleared yet): clear a head or body bytes, refuse a
    /// head, or leave it for more bytes (`false`).
    fn advance(&mut self) -> bool {
        match &mut self.state {
            Inbound::Refused(_) => false,
            Inbound::Body(rest) => {
                if self.inbox.is_empty() {
                    return false;
                }
                let n =
                    usize::try_from(*rest).map_or(self.inbox.len(), |r| r.min(self.inbox.len()));
                self.cleared = n;
                *rest -= n as u64;
                if *rest == 0 {
                    self.request_received();
                }
                true
            }
            Inbound::Head { scanned } => {
                // Judge only when a line has ended or the head is over its limit, so that a
                // head sent byte by byte is parsed once per line, not once per byte.
                let new_line = self.inbox[*scanned..].contains(&b'\n');
                *scanned = self.inbox.len();
                if !new_line && self.inbox.len() <= MAX_HEAD_BYTES {
                    return false;
                }
                match check_head(&self.inbox, MAX_HEAD_BYTES, super::BODY_LIMIT) {
                    Head::Partial => false,
                    Head::Request { len, body } => {
                        self.cleared = len;
                        if body == 0 {
                            self.request_received();
                        } else {
                            self.state = Inbound::Body(body);
                        }
                        true
                    }
                    Head::Refused(r) => {
                        self.inbox.clear();
                        self.state = Inbound::Refused(Refused {
                            answer: r.response(),
                            sent: 0,
                            shut: false,
                            linger: None,
                            drained: 0,
                        });
                        true
                    }
                }
            }
        }
    }

    /// Read what the client sent into `into` (its length: 0 at the end of the stream).
    fn poll_client(&mut self, cx: &mut Context<'_>, into: &mut [u8]) -> Poll<io::Result<usize>> {
        let mut buf = ReadBuf::new(into);
        ready!(Pin::new(&mut self.stream).poll_read(cx, &mut buf))?;
        Poll::Ready(Ok(buf.filled().len()))
    }

    /// A write's progress: the connection moved a byte, and its answer has started (it may be
    /// shed again if it stalls).
    fn wrote(&mut self, poll: &Poll<io::Result<usize>>) {
        if matches!(poll, Poll::Ready(Ok(n)) if *n > 0) {
            self.client.touch(self.epoch);
            self.client.busy.store(false, Ordering::Relaxed);
            if let Some(w) = self.held.take() {
                w.wake();
            }
        }
    }

    /// Send a refusal's answer, shut the stream down, then read and discard what the client
    /// still sends until it closes, for at most [`LINGER`] and [`LINGER_BYTES`].
    fn poll_refuse(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        loop {
            let Inbound::Refused(r) = &mut self.state else {
                return Poll::Ready(Ok(()));
            };
            if r.sent < r.answer.len() {
                let poll = Pin::new(&mut self.stream).poll_write(cx, &r.answer[r.sent..]);
                r.sent += ready!(self.stall.watch(cx, poll))?;
                continue;
            }
            if !r.shut {
                ready!(Pin::new(&mut self.stream).poll_shutdown(cx))?;
                r.shut = true;
                r.linger = Some(Box::pin(tokio::time::sleep(LINGER)));
            }
            if self.eof || r.drained > LINGER_BYTES {
                return Poll::Ready(Ok(()));
            }
            if let Some(linger) = &mut r.linger {
                if linger.as_mut().poll(cx).is_ready() {
                    return Poll::Ready(Ok(()));
                }
            }
            let mut sink = [0u8; READ_CHUNK];
            match ready!(self.poll_client(cx, &mut sink)) {
                Ok(0) | Err(_) => self.eof = true,
                Ok(n) => {
                    if let Inbound::Refused(r) = &mut self.state {
                        r.drained += n;
                    }
                }
            }
        }
    }
}

/// The write-stall limit: a write that has waited `limit` for the client to read fails with
/// `TimedOut`.
struct Stall {
    limit: Duration,
    /// Started when a write first waits, cleared when one makes progress.
    clock: Option<Pin<Box<Sleep>>>,
}

impl Stall {
    /// After the stream answered a write: clear the clock on progress, else start it (or keep
    /// it running) and fail once it has run out.
    fn watch<T>(&mut self, cx: &mut Context<'_>, poll: Poll<io::Result<T>>) -> Poll<io::Result<T>> {
        if poll.is_ready() {
            self.clock = None;
            return poll;
        }
        let limit = self.limit;
        let clock = self
            .clock
            .get_or_insert_with(|| Box::pin(tokio::time::sleep(limit)));
        match clock.as_mut().poll(cx) {
            Poll::Ready(()) => Poll::Ready(Err(io::Error::new(
                io::ErrorKind::TimedOut,
                "the client stopped reading the response",
            ))),
            Poll::Pending => Poll::Pending,
        }
    }
}

impl AsyncRead for ClientIo {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        loop {
            if this.cleared > 0 {
                let n = this.cleared.min(buf.remaining());
                buf.put_slice(&this.inbox[..n]);
                this.inbox.drain(..n);
                this.cleared -= n;
                return Poll::Ready(Ok(()));
            }
            if matches!(this.state, Inbound::Refused(_)) {
                // A pipelined head was refused while the request before it is unanswered: at
                // the end of the stream hyper would close the connection and drop that answer,
                // so the end is held back until the answer starts.
                if this.client.busy.load(Ordering::Relaxed) {
                    this.held = Some(cx.waker().clone());
                    return Poll::Pending;
                }
                // The end of the stream for hyper: it closes the connection, and the shutdown
                // sends the refusal.
                return Poll::Ready(Ok(()));
            }
            if this.advance() {
                continue;
            }
            if this.eof {
                return Poll::Ready(Ok(()));
            }
            let mut chunk = [0u8; READ_CHUNK];
            let n = ready!(this.poll_client(cx, &mut chunk))?;
            if n == 0 {
                this.eof = true;
            } else {
                this.inbox.extend_from_slice(&chunk[..n]);
            }
        }
    }
}

impl AsyncWrite for ClientIo {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let poll = Pin::new(&mut this.stream).poll_write(cx, buf);
        let poll = this.stall.watch(cx, poll);
        this.wrote(&poll);
        poll
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let poll = Pin::new(&mut this.stream).poll_write_vectored(cx, bufs);
        let poll = this.stall.watch(cx, poll);
        this.wrote(&poll);
        poll
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let poll = Pin::new(&mut this.stream).poll_flush(cx);
        this.stall.watch(cx, poll)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        if matches!(this.state, Inbound::Refused(_)) {
            return this.poll_refuse(cx);
        }
        let poll = Pin::new(&mut this.stream).poll_shutdown(cx);
        this.stall.watch(cx, poll)
    }
}

/// Piece size of a [`HeldBody`]: hyper asks for the next piece only when its write queue has
/// room, so the permit is held until about the last pieces are queued.
const PIECE: usize = 16 * 1024;

/// A response body that holds a permit until it has been handed to the connection (or
/// dropped with it), so that a limit on concurrent requests also bounds the memory of the
/// answers being sent.
pub struct HeldBody {
    rest: Bytes,
    _permit: OwnedSemaphorePermit,
}

impl HeldBody {
    pub fn new(bytes: Bytes, permit: OwnedSemaphorePermit) -> Self {
        Self {
            rest: bytes,
            _permit: permit,
        }
    }
}

impl HttpBody for HeldBody {
    type Data = Bytes;
    type Error = Infallible;

    fn poll_frame(
        self: Pin<&mut Self>,
        _cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Infallible>>> {
        let this = self.get_mut();
        if this.rest.is_empty() {
            return Poll::Ready(None);
        }
        let piece = this.rest.split_to(PIECE.min(this.rest.len()));
        Poll::Ready(Some(Ok(Frame::data(piece))))
    }

    fn is_end_stream(&self) -> bool {
        self.rest.is_empty()
    }

    fn size_hint(&self) -> SizeHint {
        SizeHint::with_exact(self.rest.len() as u64)
    }
}
