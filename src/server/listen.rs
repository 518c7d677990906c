//! The accept loop: HTTP/1.1 connections with a header-read timeout (which
//! also closes a keep-alive connection idle past it), a cap on open
//! connections (WebSocket streams included: an upgraded connection keeps
//! its place), TLS when given a certificate (rustls; the handshake held
//! to the same timeout), and graceful shutdown.

use std::io;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use std::net::SocketAddr;

use axum::Router;
use hyper::rt::{Read, ReadBufCursor, Write};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::io::{AsyncRead, AsyncWrite};
use tokio::net::TcpListener;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};
use tokio::task::JoinSet;
use tower::ServiceExt;

/// The address a request's connection came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peer(pub SocketAddr);

/// How connections are held.
#[derive(Debug, Clone, Copy)]
pub struct ConnectionLimits {
    /// Time to send a request's headers, from the connection's start or
    /// the previous response.
    pub header_timeout: Duration,
    /// Open connections at once.
    pub max_connections: usize,
}

/// Connection counts for `/metrics` (`telar_connections`,
/// `telar_connections_refused_total`).
#[derive(Debug)]
pub struct ConnectionStats {
    /// Open now.
    pub open: prometheus::IntGauge,
    /// Turned away at the cap.
    pub refused: prometheus::IntCounter,
}

impl Default for ConnectionStats {
    fn default() -> Self {
        Self {
            open: prometheus::IntGauge::new(
                "telar_connections",
                "Open connections, WebSocket streams included.",
            )
            .expect("a valid metric name"),
            refused: prometheus::IntCounter::new(
                "telar_connections_refused_total",
                "Connections turned away at --max-connections.",
            )
            .expect("a valid metric name"),
        }
    }
}

/// What a connection past the cap is told before it is closed.
const REFUSAL: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\n\
content-type: application/json\r\n\
connection: close\r\n\
content-length: 109\r\n\r\n\
{\"error\":{\"code\":\"limit_reached\",\"message\":\"this server has as many open connections as --max-connections\"}}\n";

/// Serve `router` on `listener` until `shutdown` turns true, then stop
/// accepting, let each connection finish the request it is on, and wait up
/// to `drain` for them.
pub async fn serve_connections(
    listener: TcpListener,
    router: Router,
    limits: ConnectionLimits,
    stats: Arc<ConnectionStats>,
    mut shutdown: watch::Receiver<bool>,
    drain: Duration,
    tls: Option<tokio_rustls::TlsAcceptor>,
) {
    let places = Arc::new(Semaphore::new(limits.max_connections));
    let mut connections = JoinSet::new();
    loop {
        tokio::select! {
            () = stopped(&mut shutdown) => break,
            Some(_) = connections.join_next(), if !connections.is_empty() => {}
            accepted = listener.accept() => {
                let (stream, peer) = match accepted {
                    Ok(accepted) => accepted,
                    Err(e) => {
                        // Out of file descriptors, most often: let some close.
                        tracing::warn!(error = %e, "cannot accept a connection");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                        continue;
                    }
                };
                let Ok(place) = Arc::clone(&places).try_acquire_owned() else {
                    stats.refused.inc();
                    // Best effort, never waiting: the socket is closed next.
                    let _ = stream.try_write(REFUSAL);
                    continue;
                };
                let _ = stream.set_nodelay(true);
                let (router, stats, shutdown, tls) =
                    (router.clone(), Arc::clone(&stats), shutdown.clone(), tls.clone());
                connections.spawn(async move {
                    let Some(tls) = tls else {
                        let io = Counted::new(stream, place, stats);
                        return connection(io, peer, router, limits, shutdown).await;
                    };
                    match tokio::time::timeout(limits.header_timeout, tls.accept(stream)).await {
                        Ok(Ok(stream)) => {
                            let io = Counted::new(stream, place, stats);
                            connection(io, peer, router, limits, shutdown).await;
                        }
                        Ok(Err(e)) => tracing::debug!(error = %e, "TLS handshake failed"),
                        Err(_) => tracing::debug!("TLS handshake timed out"),
                    }
                });
            }
        }
    }
    drop(listener);
    let _ = tokio::time::timeout(drain, async {
        while connections.join_next().await.is_some() {}
    })
    .await;
}

/// One connection, to its end or to shutdown (then it finishes the request
/// in progress and closes).
async fn connection<S>(
    io: Counted<S>,
    peer: SocketAddr,
    router: Router,
    limits: ConnectionLimits,
    mut shutdown: watch::Receiver<bool>,
) where
    S: AsyncRead + AsyncWrite + Unpin + Send + 'static,
{
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .keep_alive(true);
    // Each request knows the address it came from (rate limits).
    let service = tower::service_fn(
        move |mut req: axum::extract::Request<hyper::body::Incoming>| {
            req.extensions_mut().insert(Peer(peer));
            router.clone().oneshot(req)
        },
    );
    let conn = http
        .serve_connection(io, TowerToHyperService::new(service))
        .with_upgrades();
    tokio::pin!(conn);
    tokio::select! {
        r = conn.as_mut() => {
            if let Err(e) = r {
                tracing::debug!(error = %e, "connection ended");
            }
        }
        () = stopped(&mut shutdown) => {
            conn.as_mut().graceful_shutdown();
            let _ = conn.await;
        }
    }
}

/// Resolves once `shutdown` is true (or its sender is gone).
async fn stopped(shutdown: &mut watch::Receiver<bool>) {
    let _ = shutdown.wait_for(|s| *s).await;
}

/// A TCP stream that holds a place under the cap while it is open (hyper
/// keeps it inside an upgraded WebSocket stream too).
struct Counted<S> {
    io: TokioIo<S>,
    _place: OwnedSemaphorePermit,
    stats: Arc<ConnectionStats>,
}

impl<S> Counted<S> {
    fn new(stream: S, place: OwnedSemaphorePermit, stats: Arc<ConnectionStats>) -> Self {
        stats.open.inc();
        Self {
            io: TokioIo::new(stream),
            _place: place,
            stats,
        }
    }
}

impl<S> Drop for Counted<S> {
    fn drop(&mut self) {
        self.stats.open.dec();
    }
}

impl<S: AsyncRead + AsyncWrite + Unpin> Read for Counted<S> {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: ReadBufCursor<'_>,
    ) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_read(cx, buf)
    }
}

impl<S: AsyncRead + AsyncWrite + Unpin> Write for Counted<S> {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write(cx, buf)
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_shutdown(cx)
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write_vectored(cx, bufs)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_refusal_is_one_whole_json_answer() {
        let text = std::str::from_utf8(super::REFUSAL).expect("utf-8");
        let (head, body) = text.split_once("\r\n\r\n").expect("head and body");
        let length: usize = head
            .lines()
            .find_map(|l| l.strip_prefix("content-length: "))
            .expect("content-length")
            .parse()
            .expect("a number");
        assert_eq!(length, body.len());
        let v: serde_json::Value = serde_json::from_str(body).expect("json");
        assert_eq!(v["error"]["code"], "limit_reached");
    }
}
