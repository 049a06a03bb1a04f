//! The view's listening socket, in front of the Foxglove SDK's server: the SDK (0.30) accepts
//! every connection and offers no hook to refuse one, so the cap on clients is kept here. A
//! client within the cap is joined byte for byte to the SDK's server, which listens on an
//! ephemeral loopback port; one beyond it is answered 503 with the reason and closed. The join
//! keeps the SDK's flow control: a client that stops reading stops the copy, the SDK's queue
//! for it fills and drops its oldest messages, and nothing waits on it.

use crate::clients::{admit, refusal};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// How long a refused client may take to send its request before the answer.
const REQUEST_WAIT: Duration = Duration::from_secs(2);

/// Binds `host:port` (port 0: any free one); the bound address.
pub async fn bind(host: &str, port: u16) -> anyhow::Result<TcpListener> {
    let ip = host.trim_start_matches('[').trim_end_matches(']');
    let listener = match ip.parse::<std::net::IpAddr>() {
        Ok(ip) => TcpListener::bind(SocketAddr::new(ip, port)).await,
        Err(_) => TcpListener::bind((host, port)).await,
    };
    listener.map_err(|e| anyhow::anyhow!("the view on {host}:{port}: {e}"))
}

/// Accepts clients until the task is dropped, joining at most `max` at once to `sdk`.
pub async fn serve(listener: TcpListener, sdk: SocketAddr, max: u32) {
    let connected = Arc::new(AtomicUsize::new(0));
    loop {
        let (stream, peer) = match listener.accept().await {
            Ok(c) => c,
            Err(e) => {
                // Out of file descriptors and the like: the next accept may succeed.
                tracing::warn!("the view: a connection not accepted: {e}");
                tokio::time::sleep(Duration::from_millis(100)).await;
                continue;
            }
        };
        let _ = stream.set_nodelay(true);
        if !admit(connected.load(Ordering::Acquire), max) {
            tracing::warn!(
                "the view: {peer} refused, {max} clients already connected (max_clients)"
            );
            tokio::spawn(refuse(stream, max));
            continue;
        }
        connected.fetch_add(1, Ordering::AcqRel);
        let connected = connected.clone();
        tokio::spawn(async move {
            tracing::info!("the view: client {peer} connected");
            match join(stream, sdk).await {
                Ok(()) => tracing::info!("the view: client {peer} left"),
                Err(e) => tracing::info!("the view: client {peer} gone: {e}"),
            }
            connected.fetch_sub(1, Ordering::AcqRel);
        });
    }
}

async fn join(mut client: TcpStream, sdk: SocketAddr) -> std::io::Result<()> {
    let mut server = TcpStream::connect(sdk).await?;
    server.set_nodelay(true)?;
    tokio::io::copy_bidirectional(&mut client, &mut server).await?;
    Ok(())
}

/// Reads the request's head (so that closing does not reset the connection under the answer),
/// answers 503 and closes.
async fn refuse(mut stream: TcpStream, max: u32) {
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 1024];
    let read = async {
        while head.len() < 8192 && !head.windows(4).any(|w| w == b"\r\n\r\n") {
            match stream.read(&mut buf).await {
                Ok(0) | Err(_) => break,
                Ok(n) => head.extend_from_slice(&buf[..n]),
            }
        }
    };
    let _ = tokio::time::timeout(REQUEST_WAIT, read).await;
    let _ = stream.write_all(refusal(max).as_bytes()).await;
    let _ = stream.shutdown().await;
}
