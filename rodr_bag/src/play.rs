//! `rodr-bag play`: republishes a bag's messages over DDS with their recorded timing.
//!
//! - The CDR bytes are sent as stored (no decode/re-encode), on each topic's recorded type, with
//!   the QoS of its `offered_qos_profiles` ([`dds::qos_from_offered`]); `-r old:=new` remaps
//!   (rcl's rules, [`rodr_ros::ros_args`]).
//! - Timing: message i goes out at T0 + (log_time_i − log_time_0) / rate on the monotonic clock,
//!   an absolute deadline per message, so waiting errors never add up (no drift); a late
//!   message is sent at once. `--start-offset S` skips the first S s of the bag; `--loop` starts
//!   again at the end.
//! - `--clock HZ`: `/clock` (`rosgraph_msgs/msg/Clock`) at HZ on wall-clock deadlines, holding
//!   the bag time being played (log_time_0 + elapsed·rate), as `ros2 bag play --clock` does; the
//!   bag's own `/clock` is then not played.
//! - `--wait-for-readers N`: before the first message, wait until the writer of every waited
//!   topic matched N readers (plus a short grace: the reader may not have matched the writer
//!   yet). The waited topics are those given with `--topics`, else every played topic but
//!   [`UNREAD_TOPICS`] (`/rosout`, `/parameter_events`, `/clock`: usually nobody reads them).
//!   `--start-offset` past the bag's end is refused. After the
//!   last message the player waits for the readers' acknowledgements before it leaves, so a
//!   reliable reader gets everything.
//! - A full reliable send window ([`rodr_ros::RosError::WouldBlock`]) is retried for up to 1 s,
//!   then the message counts as failed.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use msgs::{Clock, Time};
use rodr_ros::{qos, raw::RawMessage, ros_args, NodeSpec, RawPublisher, RosError, RosNode};
use ros2_client::QosProfile;
use serde::Serialize;

use crate::dds;
use crate::error::{Result, RodrBagError};
use bags::reader::Bag;
use bags::BagError;

/// The player's node name (its SROS2 enclave is `/rodr/rodr_bag_player`,
/// launch_scripts/make_keystore.sh).
pub const PLAYER_NODE: &str = "rodr_bag_player";

/// How long the writers stay after the last message has been acknowledged.
pub const LINGER_AFTER_LAST: Duration = Duration::from_millis(800);

/// Topics `--wait-for-readers` does not wait on unless named with `--topics`: they usually have
/// no reader.
pub const UNREAD_TOPICS: [&str; 3] = ["/rosout", "/parameter_events", bags::topics::CLOCK];

/// How to play.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    /// Playback speed (2 = twice as fast).
    pub rate: f64,
    /// Start again at the end.
    pub repeat: bool,
    /// Topics to play; empty = all.
    pub topics: Vec<String>,
    /// Skip this much of the bag's start (s).
    pub start_offset_s: f64,
    /// Publish `/clock` at this rate (Hz).
    pub clock_hz: Option<f64>,
    /// Topic remaps `old:=new`.
    pub remaps: Vec<String>,
    /// Readers each writer must match before the first message (0 = do not wait).
    pub wait_for_readers: usize,
    /// How long to wait for them (s).
    pub wait_timeout_s: f64,
    /// Sleep before the first message (s).
    pub delay_s: f64,
    /// ROS arguments after the player's own (`--ros-args --enclave /rodr/rodr_bag_player`,
    /// remaps); security (SROS2) as the nodes take it.
    pub ros_args: Vec<String>,
}

impl Default for PlayOptions {
    fn default() -> Self {
        PlayOptions {
            rate: 1.0,
            repeat: false,
            topics: Vec::new(),
            start_offset_s: 0.0,
            clock_hz: None,
            remaps: Vec::new(),
            wait_for_readers: 0,
            wait_timeout_s: 30.0,
            delay_s: 0.0,
            ros_args: Vec::new(),
        }
    }
}

/// What was played (printed as one JSON line at the end).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlaySummary {
    /// Messages sent per topic (remapped names).
    pub published: BTreeMap<String, u64>,
    /// Messages that could not be sent.
    pub failed: u64,
    /// `/clock` messages sent.
    pub clock_published: u64,
    /// Passes over the bag (more than 1 with `--loop`).
    pub passes: u64,
    /// Wall time from the start of playback to the last message sent (s).
    pub wall_s: f64,
    /// Log-time span played per pass (s).
    pub bag_span_s: f64,
    /// Largest lateness of a message against its deadline (s).
    pub max_late_s: f64,
    /// Whether every reliable reader acknowledged everything at the end.
    pub acknowledged: bool,
}

struct Out {
    topic: String,
    /// Whether `--wait-for-readers` waits on it.
    waited: bool,
    writer: RawPublisher,
    count: u64,
}

/// The played topics (bag names), each once.
fn selected_topics<'b>(bag: &'b Bag, selected: &[usize]) -> Vec<&'b str> {
    let mut t: Vec<&str> = Vec::new();
    for &i in selected {
        let name = bag.channels()[i].topic.as_str();
        if !t.contains(&name) {
            t.push(name);
        }
    }
    t
}

/// The topics `--wait-for-readers` waits on (see the module doc).
fn waited_topics<'b>(played: &[&'b str], requested: &[String]) -> Vec<&'b str> {
    if !requested.is_empty() {
        return played.to_vec();
    }
    let read: Vec<&str> = played
        .iter()
        .copied()
        .filter(|t| !UNREAD_TOPICS.contains(t))
        .collect();
    if read.is_empty() {
        played.to_vec()
    } else {
        read
    }
}

fn check(opts: &PlayOptions) -> Result<()> {
    if !(opts.rate.is_finite() && opts.rate > 0.0) {
        return Err(RodrBagError::usage(format!(
            "--rate {} must be finite and > 0",
            opts.rate
        )));
    }
    if !(opts.start_offset_s.is_finite() && opts.start_offset_s >= 0.0) {
        return Err(RodrBagError::usage(format!(
            "--start-offset {} must be finite and >= 0",
            opts.start_offset_s
        )));
    }
    if let Some(hz) = opts.clock_hz {
        if !(hz.is_finite() && hz > 0.0 && hz <= 10_000.0) {
            return Err(RodrBagError::usage(format!(
                "--clock {hz} must be a rate in Hz in (0, 10000]"
            )));
        }
    }
    if !(opts.delay_s.is_finite() && opts.delay_s >= 0.0) {
        return Err(RodrBagError::usage(format!(
            "--delay {} must be finite and >= 0",
            opts.delay_s
        )));
    }
    Ok(())
}

/// Sleeps until `deadline`, waking every 50 ms to look at `stop`; false if stopped.
fn sleep_until(deadline: Instant, stop: &AtomicBool) -> bool {
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = Instant::now();
        if now >= deadline {
            return true;
        }
        std::thread::sleep((deadline - now).min(Duration::from_millis(50)));
    }
}

fn publish_retrying(w: &RawPublisher, msg: &RawMessage) -> std::result::Result<(), RosError> {
    let give_up = Instant::now() + Duration::from_secs(1);
    loop {
        match w.publish(msg.clone()) {
            Err(RosError::WouldBlock) if Instant::now() < give_up => {
                std::thread::sleep(Duration::from_millis(1))
            }
            r => return r,
        }
    }
}

/// Plays `bag` until its end (or forever with `repeat`, or until `stop`). `progress(done,
/// total)` counts the messages of the current pass; `log` gets notes for stderr.
pub fn play(
    bag: &Bag,
    opts: &PlayOptions,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(u64, u64),
    log: &mut dyn FnMut(&str),
) -> Result<PlaySummary> {
    check(opts)?;
    let selected = select_channels(bag, opts, log)?;
    let (first_ns, last_ns) = time_range(bag, &selected, opts)?;
    let waited = waited_topics(&selected_topics(bag, &selected), &opts.topics);
    let (ctx, mut node) = player_node(opts)?;
    let outs = open_writers(bag, &selected, &waited, &ctx, &mut node)?;
    let clock = match opts.clock_hz {
        Some(hz) => Some((
            node.publisher::<Clock>(bags::topics::CLOCK, &qos::clock_qos())?,
            Duration::from_secs_f64(1.0 / hz),
        )),
        None => None,
    };
    wait_for_readers(&outs, opts, stop)?;
    if opts.delay_s > 0.0 {
        sleep_until(Instant::now() + Duration::from_secs_f64(opts.delay_s), stop);
    }
    let Some(first_ns) = first_ns else {
        log("nothing to play");
        return Ok(PlaySummary {
            published: BTreeMap::new(),
            failed: 0,
            clock_published: 0,
            passes: 0,
            wall_s: 0.0,
            bag_span_s: 0.0,
            max_late_s: 0.0,
            acknowledged: true,
        });
    };
    let t0_ns = first_ns.saturating_add((opts.start_offset_s * 1e9).round() as u64);
    let started = Instant::now();
    let mut playback = Playback {
        opts,
        stop,
        outs,
        clock,
        t0_ns,
        failed: 0,
        clock_published: 0,
        passes: 0,
        max_late: Duration::ZERO,
        started,
        last_sent: started,
    };
    playback.run(bag, &selected, progress, log)?;
    let bag_span_s = last_ns.map_or(0.0, |l| l.saturating_sub(t0_ns) as f64 * 1e-9);
    Ok(playback.finish(node, bag_span_s))
}

/// The channels to play (indices in `bag.channels()`): the asked-for topics, or all, but the
/// bag's own /clock with `--clock` and channels that are not CDR.
fn select_channels(bag: &Bag, opts: &PlayOptions, log: &mut dyn FnMut(&str)) -> Result<Vec<usize>> {
    for t in &opts.topics {
        if bag.channel(t).is_none() {
            return Err(BagError::NoSuchTopic(t.clone()).into());
        }
    }
    let mut selected: Vec<usize> = Vec::new();
    for (i, c) in bag.channels().iter().enumerate() {
        if !opts.topics.is_empty() && !opts.topics.contains(&c.topic) {
            continue;
        }
        if opts.clock_hz.is_some() && c.topic == bags::topics::CLOCK {
            log("--clock: the bag's own /clock is not played");
            continue;
        }
        if c.message_encoding != "cdr" || c.ros_type.is_empty() {
            log(&format!(
                "{}: encoding `{}` is not cdr: not played",
                c.topic, c.message_encoding
            ));
            continue;
        }
        selected.push(i);
    }
    Ok(selected)
}

/// The first and last log times of the selected channels; refuses a `--start-offset` past the
/// end.
fn time_range(
    bag: &Bag,
    selected: &[usize],
    opts: &PlayOptions,
) -> Result<(Option<u64>, Option<u64>)> {
    let channels = || selected.iter().map(|&i| &bag.channels()[i]);
    let first_ns = channels().filter_map(|c| c.first_log_time_ns).min();
    let last_ns = channels().filter_map(|c| c.last_log_time_ns).max();
    if let (Some(first), Some(last)) = (first_ns, last_ns) {
        let span_s = last.saturating_sub(first) as f64 * 1e-9;
        if opts.start_offset_s > span_s {
            return Err(RodrBagError::usage(format!(
                "--start-offset {} s is past the end of the bag ({span_s:.3} s of messages to play)",
                opts.start_offset_s
            )));
        }
    }
    Ok((first_ns, last_ns))
}

/// The player's DDS context and node, from its `--ros-args` (remaps, SROS2 enclave: the context
/// checks the enclave before DDS starts).
fn player_node(opts: &PlayOptions) -> Result<(ros2_client::Context, RosNode)> {
    let remaps: Vec<String> = opts
        .remaps
        .iter()
        .flat_map(|r| ["-r".to_owned(), r.clone()])
        .collect();
    let args = ros_args::tool_args(&remaps, &opts.ros_args, PLAYER_NODE).map_err(RosError::from)?;
    if let Some(extra) = args.rest.first() {
        return Err(RodrBagError::usage(format!(
            "`{extra}` after --ros-args: rodr-bag play's own options go before --ros-args"
        )));
    }
    let ctx = rodr_ros::ros_context_for(PLAYER_NODE, args.enclave.as_deref())?;
    let node = RosNode::new(&ctx, NodeSpec::new(PLAYER_NODE), &args)?;
    Ok((ctx, node))
}

/// One raw writer per selected channel, with the QoS its publishers offered.
fn open_writers(
    bag: &Bag,
    selected: &[usize],
    waited: &[&str],
    ctx: &ros2_client::Context,
    node: &mut RosNode,
) -> Result<BTreeMap<usize, Out>> {
    let mut outs: BTreeMap<usize, Out> = BTreeMap::new();
    for &i in selected {
        let c = &bag.channels()[i];
        let q: QosProfile = dds::qos_from_offered(c.offered_qos_profiles());
        let topic = node.topic(&c.topic, &c.ros_type, &q)?;
        let writer = RawPublisher::new(ctx, &topic, &q)?;
        outs.insert(
            i,
            Out {
                topic: node.resolve_topic(&c.topic),
                waited: waited.contains(&c.topic.as_str()),
                writer,
                count: 0,
            },
        );
    }
    Ok(outs)
}

/// `--wait-for-readers N`: until every waited-on writer has N matched readers, or the timeout.
fn wait_for_readers(
    outs: &BTreeMap<usize, Out>,
    opts: &PlayOptions,
    stop: &AtomicBool,
) -> Result<()> {
    if opts.wait_for_readers == 0 || outs.is_empty() {
        return Ok(());
    }
    let until = Instant::now() + Duration::from_secs_f64(opts.wait_timeout_s.max(0.0));
    while !stop.load(Ordering::Relaxed) {
        let short: Vec<&Out> = outs
            .values()
            .filter(|o| o.waited && o.writer.matched_readers() < opts.wait_for_readers)
            .collect();
        if short.is_empty() {
            // The readers may not have matched the writers yet (each side matches on its own).
            std::thread::sleep(Duration::from_millis(300));
            break;
        }
        if Instant::now() >= until {
            let names: Vec<&str> = short.iter().map(|o| o.topic.as_str()).collect();
            return Err(RodrBagError::NoReaders(format!(
                "--wait-for-readers {}: not matched within {} s on {}",
                opts.wait_for_readers,
                opts.wait_timeout_s,
                names.join(", ")
            )));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// Playing: the writers, the optional /clock, and the counts.
struct Playback<'a> {
    opts: &'a PlayOptions,
    stop: &'a AtomicBool,
    outs: BTreeMap<usize, Out>,
    /// `--clock`: the /clock writer and its tick period.
    clock: Option<(ros2_client::Publisher<Clock>, Duration)>,
    /// The bag time played at the start of each pass, ns.
    t0_ns: u64,
    failed: u64,
    clock_published: u64,
    passes: u64,
    max_late: Duration,
    started: Instant,
    last_sent: Instant,
}

impl Playback<'_> {
    /// The passes over the bag (one, or until stopped with `--repeat`).
    fn run(
        &mut self,
        bag: &Bag,
        selected: &[usize],
        progress: &mut dyn FnMut(u64, u64),
        log: &mut dyn FnMut(&str),
    ) -> Result<()> {
        let topics = selected_topics(bag, selected);
        let total: u64 = selected
            .iter()
            .map(|&i| bag.channels()[i].message_count)
            .sum();
        loop {
            self.passes += 1;
            if !self.pass(bag, &topics, total, progress, log)? {
                break;
            }
            progress(total, total);
            if !self.opts.repeat || self.stop.load(Ordering::Relaxed) {
                break;
            }
        }
        Ok(())
    }

    /// One pass: every message at its recorded time (scaled by `--rate`) from `t0_ns` on, with
    /// /clock ticks between. False when stopped.
    fn pass(
        &mut self,
        bag: &Bag,
        topics: &[&str],
        total: u64,
        progress: &mut dyn FnMut(u64, u64),
        log: &mut dyn FnMut(&str),
    ) -> Result<bool> {
        let pass_start = Instant::now();
        let mut ticks = 0u64;
        let mut done = 0u64;
        for m in bag.messages_on(topics)? {
            let m = m?;
            done += 1;
            if done.is_multiple_of(256) {
                progress(done, total);
            }
            if !self.outs.contains_key(&m.channel) || m.log_time_ns < self.t0_ns {
                continue;
            }
            let due = pass_start
                + Duration::from_secs_f64(
                    (m.log_time_ns - self.t0_ns) as f64 * 1e-9 / self.opts.rate,
                );
            if !self.publish_clock_until(pass_start, &mut ticks, due)
                || !sleep_until(due, self.stop)
            {
                return Ok(false);
            }
            self.max_late = self.max_late.max(Instant::now() - due);
            self.send(m.channel, &m.data, log);
            self.last_sent = Instant::now();
        }
        Ok(true)
    }

    /// `--clock`: the /clock ticks due up to `until` (bag time, integer nanoseconds: epoch times
    /// do not fit an f64's 53 bits). False when stopped.
    fn publish_clock_until(
        &mut self,
        pass_start: Instant,
        ticks: &mut u64,
        until: Instant,
    ) -> bool {
        let Some((c, period)) = self.clock.as_ref() else {
            return true;
        };
        let period = *period;
        loop {
            let due = pass_start + period * u32::try_from(*ticks).unwrap_or(u32::MAX);
            if due > until {
                return true;
            }
            if !sleep_until(due, self.stop) {
                return false;
            }
            let played = ((due - pass_start).as_nanos() as f64 * self.opts.rate).round() as u64;
            let bag_ns = self.t0_ns.saturating_add(played);
            let stamp = Time::from_nanos(i64::try_from(bag_ns).unwrap_or(i64::MAX));
            match rodr_ros::write_result(c.publish(Clock { clock: stamp })) {
                Ok(()) => self.clock_published += 1,
                Err(_) => self.failed += 1,
            }
            *ticks += 1;
        }
    }

    /// Sends one recorded message on its channel's writer; the first failures are logged.
    fn send(&mut self, channel: usize, data: &[u8], log: &mut dyn FnMut(&str)) {
        let Some(out) = self.outs.get_mut(&channel) else {
            return;
        };
        let sent = RawMessage::from_cdr_bytes(data)
            .map_err(|e| e.to_string())
            .and_then(|raw| publish_retrying(&out.writer, &raw).map_err(|e| e.to_string()));
        match sent {
            Ok(()) => out.count += 1,
            Err(e) => {
                self.failed += 1;
                if self.failed <= 5 {
                    log(&format!("{}: not sent: {e}", out.topic));
                }
            }
        }
    }

    /// Waits for the readers' acknowledgements (and a moment more), then closes the writers and
    /// the node.
    fn finish(self, node: RosNode, bag_span_s: f64) -> PlaySummary {
        let wall_s = self
            .last_sent
            .saturating_duration_since(self.started)
            .as_secs_f64();
        let acknowledged = self
            .outs
            .values()
            .filter(|o| o.count > 0)
            .all(|o| o.writer.wait_for_acknowledgments(Duration::from_secs(3)));
        if self.outs.values().any(|o| o.count > 0) {
            // A writer that leaves at once can still lose its last sample at a reader that has
            // acknowledged it (seen here with RustDDS); stay a moment, as the plant does.
            std::thread::sleep(LINGER_AFTER_LAST);
        }
        let mut published = BTreeMap::new();
        for o in self.outs.values() {
            *published.entry(o.topic.clone()).or_insert(0) += o.count;
        }
        let summary = PlaySummary {
            published,
            failed: self.failed,
            clock_published: self.clock_published,
            passes: self.passes,
            wall_s,
            bag_span_s,
            max_late_s: self.max_late.as_secs_f64(),
            acknowledged,
        };
        drop(self.outs);
        drop(self.clock);
        node.shutdown();
        summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readers_are_awaited_on_the_topics_that_have_them() {
        let played = ["/joint_states", "/rosout", "/clock", "/parameter_events"];
        assert_eq!(waited_topics(&played, &[]), ["/joint_states"]);
        // Named with --topics: waited on, whatever they are.
        let asked = vec!["/rosout".to_owned(), "/clock".to_owned()];
        assert_eq!(
            waited_topics(&["/rosout", "/clock"], &asked),
            ["/rosout", "/clock"]
        );
        // Only such topics in the bag: all of them.
        assert_eq!(waited_topics(&["/rosout"], &[]), ["/rosout"]);
    }
}
