//! The connection layer of `uru3 serve`: its own accept loop over hyper's HTTP/1 server (axum's
//! `serve` sets no timeouts), so that no client can hold the server's sockets or memory:
//!
//! - at most [`MAX_CONNECTIONS`] connections are open at once; beyond them the listener stops
//!   accepting (new clients wait in the kernel's queue) until one closes, so the server never
//!   runs out of file descriptors under a small `ulimit -n`;
//! - a request head (request line and headers, at most [`MAX_HEAD_BYTES`]) must arrive within
//!   the timeout, which also bounds the idle time of a kept-alive connection between requests;
//! - a response the client stops reading (no byte written for the timeout) ends the connection;
//! - on Ctrl-C the listener closes and open connections get the timeout to finish.
//!
//! The body timeout and the concurrency limit of the expensive endpoint live with the handlers
//! ([`super`], `uru3 serve`).

use axum::body::{Bytes, HttpBody};
use axum::Router;
use http_body::{Frame, SizeHint};
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::convert::Infallible;
use std::future::Future;
use std::io;
use std::pin::{pin, Pin};
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio::time::Sleep;

/// Connections open at once (a browser opens at most 6 per server).
pub const MAX_CONNECTIONS: usize = 64;

/// Largest request head (bytes); a longer one is refused with 431. Hyper's smallest allowed.
pub const MAX_HEAD_BYTES: usize = 8192;

/// Pause after a failed `accept` (e.g. out of file descriptors), instead of spinning.
const ACCEPT_BACKOFF: Duration = Duration::from_millis(100);

/// Serve `router` on `listener` until `shutdown` completes; `timeout` is the head, idle and
/// write-stall limit of every connection.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    timeout: Duration,
    shutdown: impl Future<Output = ()>,
) {
    let slots = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    let graceful = GracefulShutdown::new();
    let mut shutdown = pin!(shutdown);
    loop {
        let permit = tokio::select! {
            p = slots.clone().acquire_owned() => match p {
                Ok(p) => p,
                Err(_) => break, // the semaphore is never closed
            },
            () = &mut shutdown => break,
        };
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(_) => {
                    tokio::time::sleep(ACCEPT_BACKOFF).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        // Small answers go out at once (the viewer's requests are round trips).
        let _ = stream.set_nodelay(true);
        let io = TokioIo::new(WriteStallLimit::new(stream, timeout));
        let conn = http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(timeout)
            .max_buf_size(MAX_HEAD_BYTES)
            .serve_connection(io, TowerToHyperService::new(router.clone()));
        let conn = graceful.watch(conn);
        tokio::spawn(async move {
            // A failed connection (timeout, reset, bad head) concerns only its client.
            let _ = conn.await;
            drop(permit);
        });
    }
    drop(listener);
    let _ = tokio::time::timeout(timeout, graceful.shutdown()).await;
}

/// A TCP stream whose writes fail with `TimedOut` once one has waited `limit` for the client to
/// read; reads pass through (hyper bounds the wait for a request head).
struct WriteStallLimit {
    stream: TcpStream,
    limit: Duration,
    /// Started when a write first waits, cleared when one makes progress.
    stalled: Option<Pin<Box<Sleep>>>,
}

impl WriteStallLimit {
    fn new(stream: TcpStream, limit: Duration) -> Self {
        Self {
            stream,
            limit,
            stalled: None,
        }
    }

    /// After the stream answered `poll`: clear the stall clock on progress, else start it (or
    /// keep it running) and fail once it has run out.
    fn watch<T>(&mut self, cx: &mut Context<'_>, poll: Poll<io::Result<T>>) -> Poll<io::Result<T>> {
        if poll.is_ready() {
            self.stalled = None;
            return poll;
        }
        let limit = self.limit;
        let clock = self
            .stalled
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

impl AsyncRead for WriteStallLimit {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().stream).poll_read(cx, buf)
    }
}

impl AsyncWrite for WriteStallLimit {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let poll = Pin::new(&mut this.stream).poll_write(cx, buf);
        this.watch(cx, poll)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let poll = Pin::new(&mut this.stream).poll_write_vectored(cx, bufs);
        this.watch(cx, poll)
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let poll = Pin::new(&mut this.stream).poll_flush(cx);
        this.watch(cx, poll)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let poll = Pin::new(&mut this.stream).poll_shutdown(cx);
        this.watch(cx, poll)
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
