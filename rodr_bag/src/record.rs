//! `rodr-bag record`: DDS topics into an MCAP bag, as received.
//!
//! - Each topic is read with an undecoding reader ([`rodr_ros::RawSubscription`]); the CDR
//!   bytes go into the bag as received. `log_time` = the receive time RustDDS stamps on the
//!   sample (kept non-decreasing per topic, so a topic's order in the bag is its delivery
//!   order), `publish_time` = the writer's source timestamp (else the receive time).
//! - Channels carry `offered_qos_profiles` ([`crate::qos::offered_qos_yaml`]) of the
//!   profile the topic's publishers offer (DESIGN.md's topic table; ros2-client's profiles for
//!   `/parameter_events` and `/rosout`; for topics found with `--all`, reliability and
//!   durability of the discovered writers). The reader uses the same reliability and
//!   durability with a deep history ([`READER_DEPTH`]), so no sample is overwritten in the
//!   reader's cache before it is taken.
//! - The run's context (see [`crate::params`]): a `recording` record at the start, and each
//!   parameter node's values, read over its parameter services as soon as the node answers.
//! - Crash safety: the file is flushed (current chunk closed) about every second; a killed
//!   recorder leaves every flushed chunk readable. SIGINT/SIGTERM ([`std::sync::atomic::AtomicBool`]
//!   stop flag) finish the file with its summary and statistics.
//! - Lost messages: RustDDS numbers each writer's samples from 1; a jump in a writer's sequence
//!   numbers counts the samples missing in between (`lost`; a late sample fills its gap again,
//!   [`SeqCounter`]), and a first sample heard above 1 the samples sent before the recorder
//!   heard the writer (`before_first`). Both, with the errors, also go into the bag's
//!   `recording_end` record ([`params::RECORDING_END`]), which `rodr-bag report` reads.
//! - Names: `--topics` are resolved as rcl resolves them for a node `/rodr_bag_recorder`
//!   (`joint_states` is `/joint_states`, `~/x` is `/rodr_bag_recorder/x`). A requested topic
//!   with no publisher after [`NO_PUBLISHER_WARN`] is warned about; a recording with no message
//!   at all is an error ([`RecordSummary::nothing_recorded`]).
//! - QoS: the readers request no more than the topic's writers offer (DDS's request/offer rule):
//!   `/parameter_events` is read volatile (rclcpp and rclpy offer it volatile, ros2-client
//!   transient local); a topic whose writers are all best effort (a driver's `SensorDataQoS`
//!   `/joint_states`) is read again best effort; any other writer a reader cannot match is
//!   warned about once.
//! - The output is never replaced unless [`RecordOptions::overwrite`] says so.
//!
//! **Start order for a lockstep run**: start the recorder (and the controller) before the
//! plant, and give the plant `-p wait_for_readers:=2`: it starts sample 0 only when its
//! `/joint_states` writer has matched two readers, the controller's and the recorder's, so the
//! recorder sees every sample. (The plant also waits for a `/motor_voltages` writer, which the
//! recorder does not have, so the recorder alone never starts it.) The controller's writers are
//! not waited for by the plant: in a secured domain, where matching follows a handshake per pair
//! of participants, also wait for the recorder's `/motor_voltages: 1 publisher matched` (and
//! the same of `/rodr_controller/reference`) before starting the plant; each change in a topic's
//! matched publishers is logged that way.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rodr_ros::param_client::ParamRead;
use rodr_ros::raw::{timestamp_ns, unix_now_ns as now_ns};
use rodr_ros::security::{check_enclave, SecurityConfig};
use rodr_ros::{qos, ros_args, NodeSpec, RawSubscription, RosNode};
use ros2_client::{
    qos::{Durability, Reliability},
    Name, QosProfile,
};
use rustdds::discovery::DiscoveredWriterData;
use serde::Serialize;

use crate::dds;
use crate::error::{Result, RodrBagError};
use bags::params;
use bags::split::{SplitPolicy, SplitWriter};
use bags::writer::{ChannelId, Compression, WriterOptions};
use bags::BagError;

/// History depth of the recorder's readers: how many samples of a topic may arrive while the
/// recorder is not taking (about 1.3 s of a lockstep run at 3,000 samples/s, 4 s at 1 kHz) before
/// the oldest untaken one is overwritten (and counted lost). It is also the recorder's memory:
/// RustDDS 0.15.1 keeps the last `depth` samples of each topic in its topic cache after they are
/// taken (`TopicCache::remove_changes_before` trims only beyond the history depth), about 300 bytes
/// each plus the 256 KiB receive buffers their payloads share. At 20,000 the recorder of a lockstep
/// run held 24 MB of taken samples and 11 MB of receive buffers (heaptrack, peak), 55-72 MB RSS.
/// The default of [`RecordOptions::reader_depth`] (`--reader-depth`).
pub const READER_DEPTH: usize = 4_096;
/// The largest `--reader-depth`.
pub const MAX_READER_DEPTH: usize = 1_000_000;
/// How often the file is flushed.
pub const FLUSH_PERIOD: Duration = Duration::from_secs(1);
/// How often a parameter request is sent again while unanswered.
pub const PARAM_RESEND: Duration = Duration::from_millis(500);
/// A requested topic with no publisher this long after the start is warned about.
pub const NO_PUBLISHER_WARN: Duration = Duration::from_secs(5);
/// At the stop, the recorder takes what arrives until nothing has come for this long ...
pub const FINAL_QUIET: Duration = Duration::from_millis(200);
/// ... or this long has passed.
pub const FINAL_DRAIN: Duration = Duration::from_secs(2);
/// How often the heap's free pages go back to the OS ([`rodr_ros::realtime::release_free_heap`]).
pub const HEAP_TRIM_PERIOD: Duration = Duration::from_secs(10);
/// How often discovery is looked at (new topics, writers' QoS).
pub const DISCOVERY_PERIOD: Duration = Duration::from_secs(1);

/// The recorder's node name (its SROS2 enclave is `/rodr/rodr_bag`, launch_scripts/make_keystore.sh).
pub const RECORDER_NODE: &str = "rodr_bag_recorder";

/// What to record.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The bag file.
    pub output: PathBuf,
    /// Topics; empty means the default set ([`dds::default_topics`]).
    pub topics: Vec<String>,
    /// Also every other topic that appears and whose type `msgs` knows.
    pub all: bool,
    /// Nodes whose parameters are stored (fully qualified names).
    pub parameter_nodes: Vec<String>,
    /// Scenario name for the `recording` record.
    pub scenario: Option<String>,
    /// Chunk compression.
    pub compression: Compression,
    /// Stop after this long (seconds), if given.
    pub max_duration_s: Option<f64>,
    /// Replace an existing output file (else it is refused); not for a split bag.
    pub overwrite: bool,
    /// Write a rosbag2 directory split by size or duration ([`crate::split`]) instead of one
    /// file.
    pub split: Option<SplitPolicy>,
    /// ROS arguments (`--ros-args --enclave /rodr/rodr_bag ...`), after the recorder's own.
    pub ros_args: Vec<String>,
    /// History depth of every reader ([`READER_DEPTH`]: slack against loss, and memory),
    /// 1..=[`MAX_READER_DEPTH`].
    pub reader_depth: usize,
}

impl RecordOptions {
    /// The defaults of `rodr-bag record -o output`.
    pub fn new(output: impl Into<PathBuf>) -> Self {
        RecordOptions {
            output: output.into(),
            topics: Vec::new(),
            all: false,
            parameter_nodes: vec![
                params::CONTROLLER_NODE.to_owned(),
                params::PLANT_NODE.to_owned(),
            ],
            scenario: None,
            compression: Compression::Zstd,
            max_duration_s: None,
            overwrite: false,
            split: None,
            ros_args: Vec::new(),
            reader_depth: READER_DEPTH,
        }
    }
}

/// What was recorded (printed as one JSON line at the end).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordSummary {
    /// The bag (a file, or a split bag's directory).
    pub bag: PathBuf,
    /// Files written (1 unless split).
    pub files: usize,
    /// Messages written.
    pub messages: u64,
    /// Messages per topic (every subscribed topic, 0 included).
    pub topics: BTreeMap<String, u64>,
    /// Samples missing per topic (gaps in the writers' sequence numbers); topics without gaps
    /// are left out.
    pub lost: BTreeMap<String, u64>,
    /// Per topic, samples its writers had sent before the recorder heard them (their first
    /// sequence number heard − 1): normal for a writer that ran before the recording started;
    /// for a run started after the recorder, samples missed at the start. Zeros left out.
    pub before_first: BTreeMap<String, u64>,
    /// Nodes whose parameters were stored.
    pub parameters: Vec<String>,
    /// Read or write errors (each also logged).
    pub errors: u64,
    /// Wall time recorded (s).
    pub duration_s: f64,
    /// Requested topics no publisher was discovered for.
    pub no_publisher: Vec<String>,
}

impl RecordSummary {
    /// Why the recording is empty, if it holds no message at all.
    pub fn nothing_recorded(&self) -> Option<String> {
        if self.messages > 0 {
            return None;
        }
        let topics: Vec<&str> = self.topics.keys().map(String::as_str).collect();
        let mut why = format!("no message arrived on {}", topics.join(", "));
        if !self.no_publisher.is_empty() {
            why.push_str(&format!(
                "; no publisher was seen for {} (check the names with `ros2 topic list` and \
                 ROS_DOMAIN_ID)",
                self.no_publisher.join(", ")
            ));
        }
        Some(why)
    }
}

/// Per writer of a topic, the highest sequence number seen; counts the numbers skipped
/// (`lost`) and, at a writer's first sample, those it sent before (`before_first`). A sample
/// below the highest (delivered late) fills a gap counted before; a repeated one changes
/// nothing.
#[derive(Debug, Default, Clone)]
pub struct SeqCounter {
    highest: HashMap<[u8; 16], i64>,
    /// Samples missing.
    pub lost: u64,
    /// Samples sent before the first one heard.
    pub before_first: u64,
}

impl SeqCounter {
    /// Notes sample `seq` of `writer` (RustDDS numbers a writer's samples from 1).
    pub fn see(&mut self, writer: [u8; 16], seq: i64) {
        let Some(highest) = self.highest.get_mut(&writer) else {
            self.before_first += u64::try_from(seq - 1).unwrap_or(0);
            self.highest.insert(writer, seq);
            return;
        };
        if seq > *highest {
            self.lost += u64::try_from(seq - *highest - 1).unwrap_or(0);
            *highest = seq;
        } else if seq < *highest {
            if self.lost > 0 {
                self.lost -= 1;
            } else {
                self.before_first = self.before_first.saturating_sub(1);
            }
        }
    }
}

struct Recorded {
    topic: String,
    ros_type: String,
    sub: RawSubscription,
    reader_qos: QosProfile,
    channel: ChannelId,
    count: u64,
    last_log_ns: u64,
    seq: SeqCounter,
    /// Writers matched when last looked at (logged on each change).
    matched: usize,
}

fn is_tl(q: &QosProfile) -> bool {
    q.durability == Durability::TransientLocal
}

/// The recorder: see the module doc.
pub struct Recorder {
    // Field order matters: readers and clients are dropped before the node and its context.
    subs: Vec<Recorded>,
    fetches: Vec<ParamRead>,
    writer: Option<SplitWriter>,
    path: PathBuf,
    wanted: Vec<String>,
    all: bool,
    fetched: Vec<String>,
    /// Explicitly requested topics (`--topics`), resolved.
    requested: Vec<String>,
    /// Topics some writer was discovered for.
    published: HashSet<String>,
    /// Writers already warned about (incompatible QoS).
    warned: HashSet<[u8; 16]>,
    no_publisher_checked: bool,
    errors: u64,
    started: Instant,
    reader_depth: usize,
    node: RosNode,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field(
                "topics",
                &self.subs.iter().map(|s| &s.topic).collect::<Vec<_>>(),
            )
            .finish_non_exhaustive()
    }
}

impl Recorder {
    /// Creates the node, the bag, the `recording` record and the readers of the known topics.
    pub fn start(opts: &RecordOptions) -> Result<Recorder> {
        let args = ros_args::tool_args(&[], &opts.ros_args, RECORDER_NODE)
            .map_err(rodr_ros::RosError::from)?;
        if let Some(extra) = args.rest.first() {
            return Err(RodrBagError::usage(format!(
                "`{extra}` after --ros-args: rodr-bag record's own options go before --ros-args"
            )));
        }
        if !(1..=MAX_READER_DEPTH).contains(&opts.reader_depth) {
            return Err(RodrBagError::usage(format!(
                "--reader-depth {}: 1 to {MAX_READER_DEPTH}",
                opts.reader_depth
            )));
        }
        let requested = resolve_topics(&args, &opts.topics)?;
        // Security (SROS2) before the bag and before DDS: an unusable enclave exits 2 and leaves
        // no file behind.
        let dds = rodr_ros::DdsConfig::from_env()?;
        let security =
            SecurityConfig::from_env(args.enclave.as_deref()).map_err(rodr_ros::RosError::from)?;
        if let SecurityConfig::Enabled { dir, .. } = &security {
            check_enclave(dir, dds.domain_id).map_err(rodr_ros::RosError::from)?;
        }
        let writer_opts = WriterOptions {
            compression: opts.compression,
            ..WriterOptions::default()
        };
        // Before any DDS: an existing output is refused at once.
        let writer =
            match opts.split {
                Some(_) if opts.overwrite => return Err(RodrBagError::usage(
                    "--overwrite replaces a single file: a split bag's directory must not exist \
                     or be empty"
                        .to_owned(),
                )),
                Some(policy) => SplitWriter::split(&opts.output, writer_opts, policy)?,
                None => SplitWriter::single_file(&opts.output, writer_opts, opts.overwrite)?,
            };
        // One malloc arena before DDS's threads start: 27 MB instead of 31 MB of RSS in a
        // lockstep run at ~2,500 samples/s (bench/soak.sh; rodr_ros::realtime).
        if let Err(w) = rodr_ros::realtime::limit_malloc_arenas(1) {
            eprintln!("rodr-bag: warning: {w}");
        }
        let ctx = rodr_ros::context_secured(&dds, &security, RECORDER_NODE)?;
        let node = RosNode::new(&ctx, NodeSpec::new(RECORDER_NODE), &args)?;
        let wanted: Vec<String> = if requested.is_empty() {
            dds::default_topics()
                .iter()
                .map(|t| t.name.to_owned())
                .collect()
        } else {
            requested.clone()
        };
        let mut rec = Recorder {
            requested,
            published: HashSet::new(),
            warned: HashSet::new(),
            no_publisher_checked: false,
            node,
            writer: Some(writer),
            path: opts.output.clone(),
            subs: Vec::new(),
            wanted,
            all: opts.all,
            fetches: Vec::new(),
            fetched: Vec::new(),
            errors: 0,
            started: Instant::now(),
            reader_depth: opts.reader_depth,
        };
        let domain = rec.node.node().domain_id();
        let mut meta = BTreeMap::new();
        meta.insert("start_time_ns".to_owned(), now_ns().to_string());
        meta.insert("ros_domain_id".to_owned(), domain.to_string());
        meta.insert("topics".to_owned(), rec.wanted.join(","));
        meta.insert("all_topics".to_owned(), opts.all.to_string());
        meta.insert("parameter_nodes".to_owned(), opts.parameter_nodes.join(","));
        meta.insert(
            "rodr_bag_version".to_owned(),
            env!("CARGO_PKG_VERSION").to_owned(),
        );
        if let Some(s) = &opts.scenario {
            meta.insert("scenario".to_owned(), s.clone());
        }
        rec.bag()?.add_metadata(params::RECORDING, meta)?;
        let known = dds::default_topics();
        for t in rec.wanted.clone() {
            if let Some(k) = known.iter().find(|k| k.name == t) {
                rec.subscribe(k.name, k.ros_type, &k.qos, &k.reader_qos)?;
            }
        }
        for n in &opts.parameter_nodes {
            let f = ParamRead::new(&mut rec.node, n)?;
            rec.fetches.push(f);
        }
        Ok(rec)
    }

    fn bag(&mut self) -> Result<&mut SplitWriter> {
        self.writer.as_mut().ok_or_else(|| {
            RodrBagError::Bag(BagError::Write {
                path: self.path.clone(),
                source: mcap::McapError::AttemptedWriteAfterFailure,
            })
        })
    }

    /// The topics subscribed so far.
    pub fn topics(&self) -> Vec<String> {
        self.subs.iter().map(|s| s.topic.clone()).collect()
    }

    fn subscribe(
        &mut self,
        topic: &str,
        ros_type: &str,
        offered: &QosProfile,
        reader: &QosProfile,
    ) -> Result<()> {
        let reader_qos = dds::deep_reader(reader, self.reader_depth);
        let sub = self.node.raw_subscription(topic, ros_type, &reader_qos)?;
        let yaml = crate::qos::offered_qos_yaml(std::slice::from_ref(offered));
        let channel = self.bag()?.add_channel(topic, ros_type, "", &yaml)?;
        self.subs.push(Recorded {
            topic: topic.to_owned(),
            ros_type: ros_type.to_owned(),
            sub,
            reader_qos,
            channel,
            count: 0,
            last_log_ns: 0,
            seq: SeqCounter::default(),
            matched: 0,
        });
        Ok(())
    }

    /// Looks at the discovered writers of the subscribed topics: notes which topics have one;
    /// a topic whose writers are all best effort while nothing has arrived on the reliable
    /// reader is read again best effort; any other writer the reader cannot match is warned
    /// about once.
    fn check_writers(&mut self, writers: &[DiscoveredWriterData], log: &mut dyn FnMut(&str)) {
        for i in 0..self.subs.len() {
            let dds_name = dds::dds_topic_name(&self.subs[i].topic);
            let ws: Vec<&DiscoveredWriterData> = writers
                .iter()
                .filter(|w| w.publication_topic_data.topic_name == dds_name)
                .collect();
            if ws.is_empty() {
                continue;
            }
            self.published.insert(self.subs[i].topic.clone());
            let s = &self.subs[i];
            let all_best_effort = ws.iter().all(|w| !writer_reliable(w));
            if dds::is_reliable(&s.reader_qos) && all_best_effort && s.count == 0 {
                let best_effort = s.reader_qos.clone().reliability_best_effort();
                match self
                    .node
                    .raw_subscription(&s.topic, &s.ros_type, &best_effort)
                {
                    Ok(sub) => {
                        log(&format!(
                            "{}: its writers offer best effort: reading it best effort",
                            s.topic
                        ));
                        let s = &mut self.subs[i];
                        s.sub = sub;
                        s.reader_qos = best_effort;
                    }
                    Err(e) => log(&format!("{}: best-effort reader failed: {e}", s.topic)),
                }
                continue;
            }
            let s = &self.subs[i];
            for w in ws {
                let why = dds::incompatible(&s.reader_qos, w);
                let gid = w.publication_topic_data.key.to_bytes();
                if let Some(why) = why.filter(|_| self.warned.insert(gid)) {
                    log(&format!(
                        "warning: {}: a writer offers {why}: its samples are not recorded",
                        s.topic
                    ));
                }
            }
        }
    }

    /// Logs each change in the number of writers a topic's reader has matched: what tells that
    /// a secured writer's samples will arrive (matching waits for the participants' handshake).
    fn check_matched(&mut self, log: &mut dyn FnMut(&str)) {
        for s in &mut self.subs {
            if let Some(n) = s.sub.matched_changed(&mut s.matched) {
                log(&rodr_ros::raw::matched_line(&s.topic, n));
            }
        }
    }

    /// Warns (once, after [`NO_PUBLISHER_WARN`]) about requested topics no writer was seen for.
    fn check_publishers(&mut self, log: &mut dyn FnMut(&str)) {
        if self.no_publisher_checked || self.started.elapsed() < NO_PUBLISHER_WARN {
            return;
        }
        self.no_publisher_checked = true;
        for t in &self.requested {
            if !self.published.contains(t) {
                log(&format!(
                    "warning: no publisher of {t} seen in {} s (check the name with `ros2 topic \
                     list` and ROS_DOMAIN_ID)",
                    NO_PUBLISHER_WARN.as_secs()
                ));
            }
        }
    }

    /// Subscribes to wanted (or, with `--all`, any) topics that discovery has found since, and
    /// checks the writers of the subscribed ones.
    fn discover(&mut self, log: &mut dyn FnMut(&str)) -> Result<()> {
        let ctx = self.node.context().clone();
        let writers = ctx.domain_participant().discovered_writers();
        self.check_writers(&writers, log);
        self.check_matched(log);
        self.check_publishers(log);
        let have: Vec<String> = self.topics();
        let missing: Vec<&String> = self.wanted.iter().filter(|w| !have.contains(w)).collect();
        if !self.all && missing.is_empty() {
            return Ok(());
        }
        let mut found: BTreeMap<String, (String, QosProfile)> = BTreeMap::new();
        for t in ctx.discovered_topics() {
            let (Some(name), Some(ros_type)) = (
                dds::ros_topic_name(&t.name),
                dds::ros_type_name(&t.type_name),
            ) else {
                continue;
            };
            if have.contains(&name) || !(self.all || self.wanted.contains(&name)) {
                continue;
            }
            if msgs::definition_for(&ros_type).is_none() {
                if self.wanted.contains(&name) {
                    log(&format!(
                        "topic {name}: type {ros_type} is not one msgs knows (no definition for the \
                         bag): not recorded"
                    ));
                    self.wanted.retain(|w| *w != name);
                }
                continue;
            }
            // Reliable and transient-local only if every discovered writer offers it.
            let dds_name = &t.name;
            let ws: Vec<_> = writers
                .iter()
                .filter(|w| &w.publication_topic_data.topic_name == dds_name)
                .collect();
            if ws.is_empty() {
                continue;
            }
            let reliable = ws.iter().all(|w| {
                matches!(
                    w.publication_topic_data.reliability,
                    Some(rustdds::policy::Reliability::Reliable { .. })
                )
            });
            let tl = ws.iter().all(|w| {
                matches!(
                    w.publication_topic_data.durability,
                    Some(rustdds::policy::Durability::TransientLocal)
                )
            });
            let mut q = qos::joint_states_qos();
            if !reliable {
                q = q.reliability_best_effort();
            }
            if tl {
                q = q.durability(Durability::TransientLocal);
            }
            found.insert(name, (ros_type, q));
        }
        for (name, (ros_type, q)) in found {
            self.subscribe(&name, &ros_type, &q, &q)?;
            log(&format!(
                "recording {name} ({ros_type}, {}{})",
                if matches!(q.reliability, Reliability::Reliable { .. }) {
                    "reliable"
                } else {
                    "best effort"
                },
                if is_tl(&q) { ", transient local" } else { "" }
            ));
        }
        Ok(())
    }

    /// Takes and writes what has arrived; the number of messages written.
    fn drain(&mut self, log: &mut dyn FnMut(&str)) -> usize {
        let mut batch: Vec<Taken> = Vec::new();
        for (i, s) in self.subs.iter_mut().enumerate() {
            loop {
                match s.sub.take() {
                    Ok(Some((raw, info))) => {
                        let recv = timestamp_ns(info.received_timestamp()).unwrap_or_else(now_ns);
                        let log_ns = recv.max(s.last_log_ns);
                        s.last_log_ns = log_ns;
                        let publish_ns = timestamp_ns(info.source_timestamp()).unwrap_or(recv);
                        s.seq
                            .see(info.publisher_gid().to_bytes16(), info.sequence_number());
                        batch.push((log_ns, i, publish_ns, raw.to_cdr_bytes()));
                    }
                    Ok(None) => break,
                    Err(e) => {
                        self.errors += 1;
                        log(&format!("reading {} failed: {e}", s.topic));
                        break;
                    }
                }
            }
        }
        let n = batch.len();
        let Some(writer) = self.writer.as_mut() else {
            return n;
        };
        let channels: Vec<ChannelId> = self.subs.iter().map(|s| s.channel).collect();
        let mut counts: Vec<u64> = self.subs.iter().map(|s| s.count).collect();
        let mut write = |c, log, publish, data: &[u8]| writer.write_raw(c, log, publish, data);
        for (i, e) in write_batch(&mut write, &channels, &mut counts, batch) {
            self.errors += 1;
            log(&format!("writing {} failed: {e}", self.subs[i].topic));
        }
        for (s, c) in self.subs.iter_mut().zip(counts) {
            s.count = c;
        }
        n
    }

    /// Drains until nothing has come for [`FINAL_QUIET`] (at most [`FINAL_DRAIN`]).
    fn drain_until_quiet(&mut self, log: &mut dyn FnMut(&str)) {
        let start = Instant::now();
        let mut last_data = Instant::now();
        while start.elapsed() < FINAL_DRAIN && last_data.elapsed() < FINAL_QUIET {
            if self.drain(log) > 0 {
                last_data = Instant::now();
            } else {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }

    /// The `recording_end` record: per topic the messages, samples lost and sent before the
    /// first heard; the errors.
    fn end_record(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        for s in &self.subs {
            m.insert(format!("messages.{}", s.topic), s.count.to_string());
            m.insert(format!("lost.{}", s.topic), s.seq.lost.to_string());
            m.insert(
                format!("before_first.{}", s.topic),
                s.seq.before_first.to_string(),
            );
        }
        m.insert("errors".to_owned(), self.errors.to_string());
        m
    }

    fn poll_params(&mut self, log: &mut dyn FnMut(&str)) -> Result<()> {
        let mut done = Vec::new();
        for f in &mut self.fetches {
            if let Some(got) = f.poll() {
                done.push((f.node().to_owned(), got));
            }
        }
        for (node, got) in done {
            let mut info = BTreeMap::new();
            info.insert("node".to_owned(), node.clone());
            info.insert(
                "requested_at_ns".to_owned(),
                got.requested_at_ns.to_string(),
            );
            info.insert("received_at_ns".to_owned(), got.received_at_ns.to_string());
            if !got.skipped.is_empty() {
                info.insert("not_recorded".to_owned(), got.skipped.join(","));
            }
            let n = got.values.len();
            self.bag()?.add_metadata(
                &params::record_name(&node),
                params::to_metadata(&got.values),
            )?;
            self.bag()?
                .add_metadata(&params::fetch_record_name(&node), info)?;
            log(&format!("parameters of {node}: {n} values stored"));
            self.fetched.push(node);
        }
        Ok(())
    }

    /// Records until `stop` is set (or `max_duration` passed); then finishes the file.
    pub fn run(
        mut self,
        stop: &AtomicBool,
        max_duration: Option<Duration>,
        log: &mut dyn FnMut(&str),
    ) -> Result<RecordSummary> {
        let mut last_flush = Instant::now();
        let mut last_discovery: Option<Instant> = None;
        let mut last_trim = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed)
                || max_duration.is_some_and(|d| self.started.elapsed() >= d)
            {
                break;
            }
            let n = self.drain(log);
            self.poll_params(log)?;
            if last_flush.elapsed() >= FLUSH_PERIOD {
                last_flush = Instant::now();
                match self.bag()?.flush() {
                    Ok(Some(next)) => log(&format!("split: now writing {}", next.display())),
                    Ok(None) => {}
                    Err(e) => {
                        self.errors += 1;
                        log(&format!("flushing failed: {e}"));
                    }
                }
            }
            if last_trim.elapsed() >= HEAP_TRIM_PERIOD {
                last_trim = Instant::now();
                rodr_ros::realtime::release_free_heap();
            }
            if last_discovery.is_none_or(|t| t.elapsed() >= DISCOVERY_PERIOD) {
                last_discovery = Some(Instant::now());
                self.discover(log)?;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        // What arrived up to the stop, including samples the readers acknowledged but had not
        // handed over yet.
        self.drain_until_quiet(log);
        self.poll_params(log)?;
        for f in &self.fetches {
            if !f.done() {
                log(&format!(
                    "parameters of {} not stored: the node did not answer",
                    f.node()
                ));
            }
        }
        let duration_s = self.started.elapsed().as_secs_f64();
        let end = self.end_record();
        if let Err(e) = self.bag()?.add_metadata(params::RECORDING_END, end) {
            self.errors += 1;
            log(&format!(
                "writing the {} record failed: {e}",
                params::RECORDING_END
            ));
        }
        let writer = self.writer.take();
        let files = writer.as_ref().map_or(0, SplitWriter::file_count);
        let messages = match writer {
            Some(w) => w.finish()?.messages,
            None => 0,
        };
        let topics = self
            .subs
            .iter()
            .map(|s| (s.topic.clone(), s.count))
            .collect();
        let lost = self
            .subs
            .iter()
            .filter(|s| s.seq.lost > 0)
            .map(|s| (s.topic.clone(), s.seq.lost))
            .collect();
        let before_first = self
            .subs
            .iter()
            .filter(|s| s.seq.before_first > 0)
            .map(|s| (s.topic.clone(), s.seq.before_first))
            .collect();
        Ok(RecordSummary {
            bag: self.path.clone(),
            files,
            messages,
            topics,
            lost,
            before_first,
            parameters: self.fetched.clone(),
            errors: self.errors,
            duration_s,
            no_publisher: self
                .requested
                .iter()
                .filter(|t| !self.published.contains(*t))
                .cloned()
                .collect(),
        })
    }

    /// The bag's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// `--topics` resolved as rcl resolves names for the recorder's node; an invalid name is a
/// usage error.
fn resolve_topics(args: &ros_args::RosArgs, topics: &[String]) -> Result<Vec<String>> {
    let mut out: Vec<String> = Vec::new();
    for t in topics {
        let full = args.remap_topic(t);
        Name::parse(&full)
            .map_err(|e| BagError::Usage(format!("--topics {t}: not a valid topic name: {e}")))?;
        if !out.contains(&full) {
            out.push(full);
        }
    }
    Ok(out)
}

fn writer_reliable(w: &DiscoveredWriterData) -> bool {
    matches!(
        w.publication_topic_data.reliability,
        Some(rustdds::policy::Reliability::Reliable { .. })
    )
}

/// One message taken: log time, index of its topic, publish time, CDR bytes.
type Taken = (u64, usize, u64, Vec<u8>);

/// Writes `batch` in receive-time order (stable: a topic keeps its delivery order); a message
/// counts for its topic (`counts[i]`) only once written. Returns the failed writes.
/// Writes one message: (channel, log time ns, publish time ns, CDR bytes).
type WriteRaw<'a> = dyn FnMut(ChannelId, u64, u64, &[u8]) -> bags::Result<()> + 'a;

fn write_batch(
    write_raw: &mut WriteRaw<'_>,
    channels: &[ChannelId],
    counts: &mut [u64],
    mut batch: Vec<Taken>,
) -> Vec<(usize, BagError)> {
    batch.sort_by_key(|b| b.0);
    let mut failed = Vec::new();
    for (log_ns, i, publish_ns, data) in batch {
        match write_raw(channels[i], log_ns, publish_ns, &data) {
            Ok(()) => counts[i] += 1,
            Err(e) => failed.push((i, e)),
        }
    }
    failed
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use bags::writer::BagWriter;
    use std::io::{Seek, Write};

    const W: [u8; 16] = [7; 16];

    fn counted(seqs: &[i64]) -> (u64, u64) {
        let mut c = SeqCounter::default();
        for &s in seqs {
            c.see(W, s);
        }
        (c.lost, c.before_first)
    }

    #[test]
    fn sequence_gaps_count_missing_samples_and_reordering_fills_them() {
        assert_eq!(counted(&[1, 2, 3]), (0, 0));
        assert_eq!(counted(&[1, 2, 5]), (2, 0));
        // Delivered out of order, nothing missing: the older one must not lower the highest.
        assert_eq!(counted(&[1, 3, 2, 4]), (0, 0));
        assert_eq!(counted(&[1, 4, 2, 5]), (1, 0));
        // A repeated sample is no gap and fills none.
        assert_eq!(counted(&[1, 3, 3, 4]), (1, 0));
        // The first sample heard is the writer's 10th.
        assert_eq!(counted(&[10, 11]), (0, 9));
        // Two writers are counted apart.
        let mut c = SeqCounter::default();
        for (w, s) in [([1; 16], 1), ([2; 16], 1), ([1; 16], 2), ([2; 16], 2)] {
            c.see(w, s);
        }
        assert_eq!((c.lost, c.before_first), (0, 0));
    }

    /// A stream that accepts `left` bytes, then fails every write.
    struct FailingAfter {
        left: usize,
        inner: std::io::Cursor<Vec<u8>>,
    }

    impl Write for FailingAfter {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if buf.len() > self.left {
                return Err(std::io::Error::other("disk full"));
            }
            self.left -= buf.len();
            self.inner.write(buf)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for FailingAfter {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            self.inner.seek(pos)
        }
    }

    #[test]
    fn a_message_counts_only_once_written() {
        let stream = FailingAfter {
            left: 4096,
            inner: std::io::Cursor::new(Vec::new()),
        };
        let opts = WriterOptions {
            compression: Compression::None,
            chunk_size: 200,
            ..WriterOptions::default()
        };
        let mut w = BagWriter::new(stream, "failing.mcap", opts).unwrap();
        let c = w
            .add_channel_for::<msgs::Clock>(
                "/clock",
                &crate::qos::offered_qos_yaml(&[qos::clock_qos()]),
            )
            .unwrap();
        let cdr = msgs::to_cdr(&msgs::Clock::default()).unwrap();
        let batch: Vec<Taken> = (0..100u64).map(|k| (k, 0, k, cdr.clone())).collect();
        let mut counts = vec![0u64];
        let mut write = |c, log, publish, data: &[u8]| w.write_raw(c, log, publish, data);
        let failed = write_batch(&mut write, &[c], &mut counts, batch);
        assert!(!failed.is_empty(), "the stream fills up");
        assert_eq!(counts[0] + failed.len() as u64, 100);
        assert_eq!(counts[0], w.message_count());
    }

    #[test]
    fn requested_topics_resolve_as_rcl_does() {
        let argv = vec!["--ros-args".to_owned()];
        let args = ros_args::parse(&argv, "rodr_bag_recorder").unwrap();
        let t = |names: &[&str]| {
            let v: Vec<String> = names.iter().map(|s| s.to_string()).collect();
            resolve_topics(&args, &v)
        };
        assert_eq!(
            t(&["joint_states", "/motor_voltages", "~/x", "joint_states"]).unwrap(),
            ["/joint_states", "/motor_voltages", "/rodr_bag_recorder/x"]
        );
        assert!(matches!(
            t(&["bad name"]),
            Err(RodrBagError::Bag(BagError::Usage(_)))
        ));
    }

    #[test]
    fn an_empty_recording_says_why() {
        let mut s = RecordSummary {
            bag: PathBuf::from("x.mcap"),
            files: 1,
            messages: 0,
            topics: BTreeMap::from([("/jointstates".to_owned(), 0)]),
            lost: BTreeMap::new(),
            before_first: BTreeMap::new(),
            parameters: vec![],
            errors: 0,
            duration_s: 1.0,
            no_publisher: vec!["/jointstates".to_owned()],
        };
        let why = s.nothing_recorded().unwrap();
        assert!(
            why.contains("no publisher was seen for /jointstates"),
            "{why}"
        );
        s.messages = 1;
        assert_eq!(s.nothing_recorded(), None);
    }
}
