//! Waiting on DDS readers from a plain thread (the real-time and the lockstep loops): mio
//! readiness of the readers themselves, no async executor or timer in between, and taking what
//! they hold with read errors logged.

use crate::{RateLimitedLog, RosLogger};
use rustdds::mio1::{event::Source, Events, Interest, Poll, Token};
use std::time::{Duration, Instant};

/// A reader's readiness, for one thread to wait on.
#[derive(Debug)]
pub struct ReaderWait {
    poll: Poll,
    events: Events,
    readers: usize,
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
            readers: 1,
        })
    }

    /// Registers another reader: one wait then wakes for either.
    pub fn also(&mut self, reader: &mut impl Source, topic: &str) -> Result<(), String> {
        self.poll
            .registry()
            .register(reader, Token(self.readers), Interest::READABLE)
            .map_err(|e| format!("cannot wait on {topic}: {e}"))?;
        self.readers += 1;
        Ok(())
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

/// A [`ReaderWait`] that spins first where a message is due soon (the lockstep loops: the
/// answer to what was just published comes within a round trip): for up to `spin` after
/// [`SpinWait::expect_soon`], a wait yields the CPU once and returns, so the caller takes again
/// without the wake-up of a readiness wait; the yield leaves the core to the DDS threads that
/// deliver the message. After `spin`, or with `spin` zero, it waits on readiness.
#[derive(Debug)]
pub struct SpinWait {
    wait: ReaderWait,
    spin: Duration,
    spin_until: Option<Instant>,
}

impl SpinWait {
    pub fn new(wait: ReaderWait, spin: Duration) -> Self {
        SpinWait {
            wait,
            spin,
            spin_until: None,
        }
    }

    /// A message is due: spin for up to `spin` from now.
    pub fn expect_soon(&mut self) {
        if !self.spin.is_zero() {
            self.spin_until = Some(Instant::now() + self.spin);
        }
    }

    /// Returns when a reader may hold data: at once (after a yield) while spinning, else on
    /// readiness or after `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> Result<(), String> {
        if let Some(until) = self.spin_until {
            if Instant::now() < until {
                std::thread::yield_now();
                return Ok(());
            }
            self.spin_until = None;
        }
        self.wait.wait(timeout)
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
    take_logged_info(reader, limiter, logger, topic).map(|(m, _)| m)
}

/// [`take_logged`] with the message's DDS info (its source timestamp: when it was published).
pub fn take_logged_info<M: 'static + serde::de::DeserializeOwned>(
    reader: &ros2_client::Subscription<M>,
    limiter: &mut RateLimitedLog,
    logger: &RosLogger,
    topic: &str,
) -> Option<(M, ros2_client::MessageInfo)> {
    match reader.take().transpose()? {
        Ok(taken) => Some(taken),
        Err(e) => {
            let _: Option<()> = limiter.read_ok(logger, topic, Err::<((), ()), _>(e));
            None
        }
    }
}
