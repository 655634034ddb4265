//! The Foxglove WebSocket server: where it listens and what it offers.

use std::net::SocketAddr;
use std::sync::Arc;

use foxglove::websocket::{Capability, ServerListener};
use foxglove::{Context, WebSocketServer, WebSocketServerHandle};

use crate::error::ViewError;
use crate::params::Handoff;

/// The default address: loopback only, Foxglove's usual port.
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:8765";

/// The default of `--client-backlog`: outgoing messages queued per client before the oldest
/// are dropped (the SDK's bound, what keeps a client that does not read from growing the view).
pub const BACKLOG_PER_CLIENT: usize = 1024;

/// `HOST:PORT` as an address, or why not.
pub fn parse_address(s: &str) -> Result<SocketAddr, ViewError> {
    s.parse().map_err(|_| {
        ViewError::Usage(format!(
            "--address {s}: not HOST:PORT (e.g. {DEFAULT_ADDRESS})"
        ))
    })
}

/// What the server offers besides the channels.
pub struct Offer {
    /// Messages queued per client.
    pub backlog: usize,
    pub params: Option<Handoff>,
    pub listener: Option<Arc<dyn ServerListener>>,
    /// A bag's time range (ns): playback control.
    pub playback: Option<(u64, u64)>,
}

impl std::fmt::Debug for Offer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Offer")
            .field("params", &self.params.is_some())
            .field("playback", &self.playback)
            .finish_non_exhaustive()
    }
}

/// Starts the server on `addr` for the channels of `ctx`.
pub fn start(
    ctx: &Arc<Context>,
    addr: SocketAddr,
    offer: Offer,
) -> Result<WebSocketServerHandle, ViewError> {
    let mut caps = Vec::new();
    let mut s = WebSocketServer::new()
        .name("rodr-view")
        .context(ctx)
        .bind(addr.ip().to_string(), addr.port())
        .message_backlog_size(offer.backlog);
    if let Some(p) = offer.params {
        s = s.parameter_handler(Arc::new(p));
    }
    if let Some(l) = offer.listener {
        s = s.listener(l);
    }
    if let Some((a, z)) = offer.playback {
        caps.push(Capability::PlaybackControl);
        caps.push(Capability::Time);
        s = s.playback_time_range(a, z);
    }
    s.capabilities(caps)
        .start_blocking()
        .map_err(|e| ViewError::Server(format!("cannot listen on {addr}: {e}")))
}
