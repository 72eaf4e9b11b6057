//! The live view: the `foxglove` profile's channels served over the
//! Foxglove WebSocket protocol while the app runs, so that Foxglove
//! connects to a running simulation (`ws://HOST:PORT`). The server keeps a
//! bounded backlog per client and drops the oldest messages beyond it: a
//! slow or vanished client never stalls the simulation.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use foxglove::{Context, WebSocketServer, WebSocketServerHandle};

use super::foxglove::Channels;

/// The address the live view listens on by default (loopback only).
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:8765";

/// Messages each client may lag behind before the oldest are dropped
/// (about ten seconds of the view's 60 Hz poses and telemetry).
const BACKLOG: usize = 4096;

/// A live view that could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("--foxglove {0}: expected HOST:PORT (a port from 1 to 65535)")]
    Address(String),
    #[error("--foxglove {address}: cannot serve: {reason}")]
    Start { address: String, reason: String },
}

/// `HOST:PORT` as the host and the port.
pub fn parse_address(a: &str) -> Result<(String, u16), LiveError> {
    let bad = || LiveError::Address(a.to_string());
    let (host, port) = a.rsplit_once(':').ok_or_else(bad)?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    let port: u16 = port.parse().map_err(|_| bad())?;
    if host.is_empty() || port == 0 {
        return Err(bad());
    }
    Ok((host.to_string(), port))
}

/// Asks for the scene again when a client subscribes to one of its
/// topics: the cloud and the plan go out once per plan, and a client that
/// connects later would not see them.
#[derive(Default)]
struct SceneWanted(AtomicBool);

impl foxglove::websocket::ServerListener for SceneWanted {
    fn on_subscribe(&self, _client: foxglove::websocket::Client, channel: foxglove::websocket::ChannelView) {
        if matches!(channel.topic(), "/cloud" | "/plan" | "/obstacles") {
            self.0.store(true, Ordering::Relaxed);
        }
    }
}

/// The running server and the channels on its context (made when the
/// first scene comes: `/telemetry`'s schema has the cloud's units).
pub struct LiveServer {
    ctx: Arc<Context>,
    handle: Mutex<Option<WebSocketServerHandle>>,
    channels: Mutex<Option<(Vec<String>, Channels)>>,
    wanted: Arc<SceneWanted>,
    pub address: String,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "LiveServer({})", self.address)
    }
}

impl LiveServer {
    /// Listen on `address` (`HOST:PORT`); a port in use is an error.
    pub fn start(address: &str) -> Result<Arc<Self>, LiveError> {
        let (host, port) = parse_address(address)?;
        let ctx = Context::new();
        let wanted = Arc::new(SceneWanted::default());
        let handle = WebSocketServer::new()
            .name("bto-sim")
            .listener(wanted.clone())
            // The clients' clock is the simulation's (`time`).
            .capabilities([foxglove::websocket::Capability::Time])
            .bind(host, port)
            .context(&ctx)
            .message_backlog_size(BACKLOG)
            .start_blocking()
            .map_err(|e| LiveError::Start { address: address.to_string(), reason: e.to_string() })?;
        Ok(Arc::new(Self {
            ctx,
            handle: Mutex::new(Some(handle)),
            channels: Mutex::new(None),
            wanted,
            address: address.to_string(),
        }))
    }

    /// Run `f` on the channels for telemetry `columns` (made, or made
    /// again when the columns change with another cloud's units).
    pub fn with(&self, columns: &[String], f: impl FnOnce(&Channels)) {
        let Ok(mut guard) = self.channels.lock() else { return };
        if guard.as_ref().is_none_or(|(c, _)| c != columns) {
            match Channels::new(&self.ctx, columns, true) {
                Ok(ch) => *guard = Some((columns.to_vec(), ch)),
                Err(_) => return,
            }
        }
        if let Some((_, ch)) = guard.as_ref() {
            f(ch);
        }
    }

    /// Whether a client subscribed to the scene's topics since the last
    /// call (the scene should go out again).
    pub fn scene_wanted(&self) -> bool {
        self.wanted.0.swap(false, Ordering::Relaxed)
    }

    /// Tell the clients the simulated time (their playback clock).
    pub fn time(&self, t: f64) {
        if let Ok(h) = self.handle.lock()
            && let Some(h) = h.as_ref()
        {
            h.broadcast_time(super::nanos(t));
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(h) = self.handle.get_mut().ok().and_then(|h| h.take()) {
            let _ = h.stop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_host_and_port() {
        assert_eq!(parse_address("127.0.0.1:8765").unwrap(), ("127.0.0.1".into(), 8765));
        assert_eq!(parse_address("[::1]:9000").unwrap(), ("::1".into(), 9000));
        for bad in ["8765", "host:", ":80", "host:0", "host:70000", "host:x"] {
            assert!(parse_address(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_taken_port_is_an_error_not_a_panic() {
        let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = held.local_addr().unwrap().port();
        let e = LiveServer::start(&format!("127.0.0.1:{port}")).expect_err("the port is taken");
        assert!(e.to_string().starts_with(&format!("--foxglove 127.0.0.1:{port}: cannot serve")), "{e}");
    }
}
