//! The channels the view serves: the run's ROS topics as `cdr` with their `ros2msg` schemas,
//! the derived ones as JSON, each behind its [`RateLimit`]; `/rodr_view/stats` says what each
//! limit let through and held back. The server drops messages for a client that does not keep
//! up (its bounded queue per client), never blocking the caller.

use std::collections::BTreeMap;
use std::sync::Arc;

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema};
use serde::Serialize;

use crate::derived::ErrorSample;
use crate::error::ViewError;
use crate::rate::RateLimit;

/// The derived error channel.
pub const ERROR_TOPIC: &str = "/rodr_view/error";
/// The view's own counts.
pub const STATS_TOPIC: &str = "/rodr_view/stats";

const STATS_SCHEMA: &str = r#"{"type":"object","properties":{"channels":{"type":"array","items":{"type":"object","properties":{"topic":{"type":"string"},"passed":{"type":"integer"},"dropped":{"type":"integer"}}}}}}"#;

struct Slot {
    channel: Arc<RawChannel>,
    limit: RateLimit,
}

/// One channel's counts, as `/rodr_view/stats` sends them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelCounts {
    pub topic: String,
    pub passed: u64,
    pub dropped: u64,
}

/// The channels and their limits.
pub struct Outlet {
    ctx: Arc<Context>,
    rate_hz: f64,
    slots: BTreeMap<String, Slot>,
    stats: Arc<RawChannel>,
}

impl std::fmt::Debug for Outlet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Outlet")
            .field("rate_hz", &self.rate_hz)
            .field("topics", &self.slots.keys().collect::<Vec<_>>())
            .finish()
    }
}

fn build(
    ctx: &Arc<Context>,
    topic: &str,
    encoding: &str,
    schema: Schema,
) -> Result<Arc<RawChannel>, ViewError> {
    ChannelBuilder::new(topic)
        .context(ctx)
        .message_encoding(encoding)
        .schema(schema)
        .build_raw()
        .map_err(|e| ViewError::Server(format!("channel {topic}: {e}")))
}

impl Outlet {
    /// Channels in `ctx` (the server's), each at most `rate_hz` messages per second (0: all).
    pub fn new(ctx: &Arc<Context>, rate_hz: f64) -> Result<Outlet, ViewError> {
        let stats = build(
            ctx,
            STATS_TOPIC,
            "json",
            Schema::new(
                "rodr_view/Stats",
                "jsonschema",
                STATS_SCHEMA.as_bytes().to_vec(),
            ),
        )?;
        Ok(Outlet {
            ctx: ctx.clone(),
            rate_hz,
            slots: BTreeMap::new(),
            stats,
        })
    }

    /// Whether `topic` has a channel.
    pub fn has(&self, topic: &str) -> bool {
        self.slots.contains_key(topic)
    }

    /// A ROS topic's channel: CDR with the type's message definition (`ros2msg`).
    pub fn add_ros(&mut self, topic: &str, ros_type: &str) -> Result<(), ViewError> {
        let definition = msgs::definition_for(ros_type)
            .ok_or_else(|| ViewError::Server(format!("{topic}: no definition of {ros_type}")))?;
        let schema = Schema::new(ros_type, "ros2msg", definition.as_bytes().to_vec());
        self.add(topic, "cdr", schema)
    }

    /// A JSON channel with its JSON schema.
    pub fn add_json(&mut self, topic: &str, name: &str, schema: &str) -> Result<(), ViewError> {
        let schema = Schema::new(name, "jsonschema", schema.as_bytes().to_vec());
        self.add(topic, "json", schema)
    }

    fn add(&mut self, topic: &str, encoding: &str, schema: Schema) -> Result<(), ViewError> {
        if !self.has(topic) {
            let channel = build(&self.ctx, topic, encoding, schema)?;
            let limit = RateLimit::per_second(self.rate_hz);
            self.slots.insert(topic.to_owned(), Slot { channel, limit });
        }
        Ok(())
    }

    /// Sends `data` (logged at `log_time_ns`) on `topic` if its limit lets it through at
    /// `now_ns` (the wall clock: what the clients receive per second, whatever a bag's speed);
    /// `false` if held back or unknown.
    pub fn send(&mut self, topic: &str, data: &[u8], log_time_ns: u64, now_ns: u64) -> bool {
        let Some(slot) = self.slots.get_mut(topic) else {
            return false;
        };
        if !slot.limit.admit(now_ns) {
            return false;
        }
        slot.channel
            .log_with_meta(data, PartialMetadata::with_log_time(log_time_ns));
        true
    }

    /// Whether the limit of `topic` lets a message through at `now_ns` (for a derived sample,
    /// serialized only when it goes out).
    pub fn admit(&mut self, topic: &str, now_ns: u64) -> bool {
        self.slots
            .get_mut(topic)
            .is_some_and(|s| s.limit.admit(now_ns))
    }

    /// Sends on `topic` without asking its limit (already asked by [`Outlet::admit`]).
    pub fn send_admitted(&self, topic: &str, data: &[u8], log_time_ns: u64) {
        if let Some(s) = self.slots.get(topic) {
            s.channel
                .log_with_meta(data, PartialMetadata::with_log_time(log_time_ns));
        }
    }

    /// Every channel's counts.
    pub fn counts(&self) -> Vec<ChannelCounts> {
        self.slots
            .iter()
            .map(|(t, s)| ChannelCounts {
                topic: t.clone(),
                passed: s.limit.passed,
                dropped: s.limit.dropped,
            })
            .collect()
    }

    /// Sends the counts on `/rodr_view/stats`.
    pub fn send_stats(&self, log_time_ns: u64) {
        let body = serde_json::json!({ "channels": self.counts() });
        self.stats.log_with_meta(
            body.to_string().as_bytes(),
            PartialMetadata::with_log_time(log_time_ns),
        );
    }

    /// Restarts every limit (a seek).
    pub fn restart_limits(&mut self) {
        for s in self.slots.values_mut() {
            let (p, d) = (s.limit.passed, s.limit.dropped);
            s.limit = RateLimit::per_second(self.rate_hz);
            s.limit.passed = p;
            s.limit.dropped = d;
        }
    }
}

/// A derived sample on [`ERROR_TOPIC`], if its limit lets it through at `now_ns` (serialized
/// only then).
pub fn send_error(outlet: &mut Outlet, s: &ErrorSample, log_time_ns: u64, now_ns: u64) {
    if outlet.admit(ERROR_TOPIC, now_ns) {
        if let Ok(body) = serde_json::to_vec(s) {
            outlet.send_admitted(ERROR_TOPIC, &body, log_time_ns);
        }
    }
}
