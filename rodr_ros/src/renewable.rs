//! A publisher that renews its DDS writer when its reliable send window stays full.
//!
//! RustDDS keeps a reader of a peer that died (SIGKILL, power loss) matched until the peer's
//! participant lease ends (50 s, fixed in RustDDS 0.15); the reliable writer cannot drop that
//! reader's unacknowledged samples, so ~8 s later (8,192 samples at 1 kHz) every publish fails, for
//! every reader. A fresh writer starts with an empty window: after `stuck_after` failed publishes
//! in a row the owner of the node creates one and hands it over with [`RenewablePublisher::renew`].
//! The peer's replacement then gets data again within the matching time, at the cost of a short
//! gap every ~8 s until the dead reader's lease ends.

use crate::RosError;
use ros2_client::Publisher;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::Mutex;

/// See the module doc.
pub struct RenewablePublisher<M: serde::Serialize> {
    inner: Mutex<Publisher<M>>,
    stuck_after: u32,
    would_block_streak: AtomicU32,
    renew_requested: AtomicBool,
    renewals: AtomicU64,
}

impl<M: serde::Serialize> std::fmt::Debug for RenewablePublisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenewablePublisher")
            .field("stuck_after", &self.stuck_after)
            .field("renewals", &self.renewals.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl<M: serde::Serialize> RenewablePublisher<M> {
    /// Wraps `publisher`; a renewal is requested after `stuck_after` refused publishes in a row.
    pub fn new(publisher: Publisher<M>, stuck_after: u32) -> Self {
        Self {
            inner: Mutex::new(publisher),
            stuck_after: stuck_after.max(1),
            would_block_streak: AtomicU32::new(0),
            renew_requested: AtomicBool::new(false),
            renewals: AtomicU64::new(0),
        }
    }

    /// Publishes without blocking (the writers use `WhenFull::Fail`); counts refusals.
    pub fn publish(&self, message: M) -> Result<(), RosError> {
        let guard = self
            .inner
            .lock()
            .map_err(|_| RosError::Write("publisher lock poisoned".into()))?;
        let result = crate::write_result(guard.publish(message));
        drop(guard);
        match &result {
            Err(RosError::WouldBlock) => {
                let n = self.would_block_streak.fetch_add(1, Ordering::Relaxed) + 1;
                if n >= self.stuck_after {
                    self.renew_requested.store(true, Ordering::Release);
                }
            }
            _ => self.would_block_streak.store(0, Ordering::Relaxed),
        }
        result
    }

    /// `f` of the writer in use (e.g. its matched-reader count).
    pub fn with<R>(&self, f: impl FnOnce(&Publisher<M>) -> R) -> R {
        match self.inner.lock() {
            Ok(guard) => f(&guard),
            Err(poisoned) => f(&poisoned.into_inner()),
        }
    }

    /// True when the writer looks stuck and a new one should be handed over.
    pub fn renew_requested(&self) -> bool {
        self.renew_requested.load(Ordering::Acquire)
    }

    /// Replaces the DDS writer.
    pub fn renew(&self, publisher: Publisher<M>) {
        if let Ok(mut guard) = self.inner.lock() {
            *guard = publisher;
        }
        self.would_block_streak.store(0, Ordering::Relaxed);
        self.renew_requested.store(false, Ordering::Release);
        self.renewals.fetch_add(1, Ordering::Relaxed);
    }

    /// Renewals so far.
    pub fn renewals(&self) -> u64 {
        self.renewals.load(Ordering::Relaxed)
    }
}

/// What [`publish_renewing`] did: refused publishes, and whether the writer was renewed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Published {
    pub failures: u64,
    pub renewed: bool,
}

/// Publishes `message`; where the send window is full and `publisher` asks for a renewal, renews
/// the writer as [`renew_if_stuck`] does and publishes once more on the fresh one (lockstep: the
/// message must not wait for the next tick).
pub fn publish_renewing<M: msgs::Publishable + Clone>(
    node: &mut crate::RosNode,
    publisher: &RenewablePublisher<M>,
    topic: &str,
    qos: &ros2_client::QosProfile,
    message: &M,
) -> Published {
    let mut out = Published {
        failures: 0,
        renewed: false,
    };
    if publisher.publish(message.clone()).is_ok() {
        return out;
    }
    out.failures = 1;
    out.renewed = renew_if_stuck(node, publisher, topic, qos);
    if out.renewed && publisher.publish(message.clone()).is_err() {
        out.failures += 1;
    }
    out
}

/// If `publisher` asks for it, creates a fresh writer for `topic` on `node` and hands it over,
/// with a warning on the node's log; true when it did. Call it from the thread that owns the
/// node, between ticks.
pub fn renew_if_stuck<M: msgs::Publishable>(
    node: &mut crate::RosNode,
    publisher: &RenewablePublisher<M>,
    topic: &str,
    qos: &ros2_client::QosProfile,
) -> bool {
    if !publisher.renew_requested() {
        return false;
    }
    match node.publisher::<M>(topic, qos) {
        Ok(fresh) => {
            publisher.renew(fresh);
            node.logger().warn(&format!(
                "{topic}: the send window stayed full (a matched reader stopped acknowledging: a peer \
                 that died stays matched until its lease ends); renewed the writer ({} so far)",
                publisher.renewals()
            ));
            true
        }
        Err(e) => {
            node.logger()
                .error(&format!("{topic}: cannot renew the writer: {e}"));
            false
        }
    }
}
