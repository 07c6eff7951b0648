//! The live Foxglove WebSocket server of one daemon: the official SDK's server on its own
//! context (so that two daemons in one process never share channels), bound to the configured
//! address. The SDK keeps a bounded backlog per client and drops what a slow client cannot take.

use std::net::SocketAddr;
use std::sync::Arc;

use foxglove::messages::FrameTransform;
use foxglove::{Channel, Context, WebSocketServerHandle};

use super::channels::CameraChannels;

/// Messages kept per client before the oldest are dropped.
pub const CLIENT_BACKLOG: usize = 256;

/// The server could not start.
#[derive(Debug, thiserror::Error)]
#[error("foxglove server on {addr}: {reason}")]
pub struct ServerError {
    pub addr: String,
    pub reason: String,
}

/// A running server and its context.
pub struct LiveServer {
    ctx: Arc<Context>,
    tf: Arc<Channel<FrameTransform>>,
    handle: WebSocketServerHandle,
    addr: SocketAddr,
}

impl LiveServer {
    /// Starts a server on `addr` (port 0: any free port) named `name`, on the current tokio
    /// runtime.
    pub async fn start(addr: SocketAddr, name: &str) -> Result<Self, ServerError> {
        let ctx = Context::new();
        let handle = ctx
            .websocket_server()
            .name(name)
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(CLIENT_BACKLOG)
            .start()
            .await
            .map_err(|e| ServerError {
                addr: addr.to_string(),
                reason: e.to_string(),
            })?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        let tf = CameraChannels::tf_channel(&ctx);
        Ok(Self {
            ctx,
            tf,
            handle,
            addr,
        })
    }

    /// The address it listens on (the real port when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// A camera's channels on this server.
    pub fn camera(&self, robot: &str, camera: &str) -> CameraChannels {
        CameraChannels::new(&self.ctx, &self.tf, robot, camera)
    }

    /// Stops the server and waits for its client tasks.
    pub async fn stop(self) {
        self.handle.stop().wait().await;
    }
}
