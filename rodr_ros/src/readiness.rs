//! Waiting on a DDS reader from a plain thread (a real-time loop): mio readiness of the reader
//! itself, no async executor in between, and taking what it holds with read errors logged.

use crate::{RateLimitedLog, RosLogger};
use rustdds::mio1::{event::Source, Events, Interest, Poll, Token};
use std::time::Duration;

/// A reader's readiness, for one thread to wait on.
#[derive(Debug)]
pub struct ReaderWait {
    poll: Poll,
    events: Events,
}

impl ReaderWait {
    /// Registers `reader` (a `ros2_client::Subscription`); `topic` names it in errors.
    pub fn new(reader: &mut impl Source, topic: &str) -> Result<Self, String> {
        let poll = Poll::new().map_err(|e| format!("cannot create a poll for {topic}: {e}"))?;
        poll.registry()
            .register(reader, Token(0), Interest::READABLE)
            .map_err(|e| format!("cannot wait on {topic}: {e}"))?;
        Ok(ReaderWait {
            poll,
            events: Events::with_capacity(4),
        })
    }

    /// Waits until the reader may hold data or `timeout` passes (a signal only ends the wait).
    pub fn wait(&mut self, timeout: Duration) -> Result<(), String> {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(()),
            Err(e) => Err(format!("waiting on a reader failed: {e}")),
        }
    }
}

/// The next message `reader` holds, or `None` when it holds none (or after logging a read
/// error, at most once per period of `limiter`).
pub fn take_logged<M: 'static + serde::de::DeserializeOwned>(
    reader: &ros2_client::Subscription<M>,
    limiter: &mut RateLimitedLog,
    logger: &RosLogger,
    topic: &str,
) -> Option<M> {
    let read = reader.take().transpose()?;
    limiter.read_ok(logger, topic, read)
}
