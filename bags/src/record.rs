//! `rodr-bag record`: DDS topics into an MCAP bag, as received.
//!
//! - Each topic is read with an undecoding reader ([`rodr_ros::RawSubscription`]); the CDR
//!   bytes go into the bag as received. `log_time` = the receive time RustDDS stamps on the
//!   sample (kept non-decreasing per topic, so a topic's order in the bag is its delivery
//!   order), `publish_time` = the writer's source timestamp (else the receive time).
//! - Channels carry `offered_qos_profiles` ([`rodr_ros::qos::offered_qos_yaml`]) of the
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
//!   numbers counts the samples missing in between (`lost`), and a first sample heard above 1
//!   the samples sent before the recorder heard the writer (`before_first`).
//!
//! **Start order for a lockstep run**: start the recorder (and the controller) before the
//! plant, and give the plant `-p wait_for_readers:=2`: it starts sample 0 only when its
//! `/joint_states` writer has matched two readers, the controller's and the recorder's, so the
//! recorder sees every sample. (The plant also waits for a `/motor_voltages` writer, which the
//! recorder does not have, so the recorder alone never starts it.)

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use rodr_ros::{qos, ros_args, NodeSpec, ParamValue, RawSubscription, RosNode};
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
};
use ros2_client::{
    qos::{Durability, Reliability},
    Client, Name, ParameterValue, QosProfile, RmwRequestId, ServiceMapping, ServiceTypeName,
};
use serde::Serialize;

use crate::dds::{self, KnownTopic};
use crate::error::{BagError, Result};
use crate::params::{self, ParamMap};
use crate::writer::{BagWriter, ChannelId, Compression, WriterOptions};

/// History depth of the recorder's readers.
pub const READER_DEPTH: usize = 20_000;
/// How often the file is flushed.
pub const FLUSH_PERIOD: Duration = Duration::from_secs(1);
/// How often a parameter request is sent again while unanswered.
pub const PARAM_RESEND: Duration = Duration::from_millis(500);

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
        }
    }
}

/// What was recorded (printed as one JSON line at the end).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordSummary {
    /// The bag.
    pub bag: PathBuf,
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
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

struct Recorded {
    topic: String,
    sub: RawSubscription,
    channel: ChannelId,
    count: u64,
    last_log_ns: u64,
    lost: u64,
    before_first: u64,
}

/// Reads one node's parameters: `list_parameters`, then `get_parameters`, each request sent
/// again every [`PARAM_RESEND`] until answered (a request sent before the service matched is
/// lost).
struct ParamFetch {
    node: String,
    list: Client<ListParametersRequest, ListParametersResponse>,
    get: Client<GetParametersRequest, GetParametersResponse>,
    names: Option<Vec<String>>,
    sent: Vec<(RmwRequestId, u64)>,
    last_send: Option<Instant>,
    done: bool,
}

/// One node's parameters as read.
struct Fetched {
    params: ParamMap,
    requested_at_ns: u64,
    received_at_ns: u64,
    skipped: Vec<String>,
}

fn service_qos() -> QosProfile {
    qos::joint_states_qos()
}

impl ParamFetch {
    fn new(node: &mut RosNode, fqn: &str) -> Result<Self> {
        let name = |svc: &str| {
            Name::new(fqn, svc).map_err(|e| {
                BagError::Usage(format!("`{fqn}` is not a fully qualified node name: {e}"))
            })
        };
        let n = node.node_mut();
        let list = n
            .create_client::<ListParametersRequest, ListParametersResponse>(
                ServiceMapping::Enhanced,
                &name("list_parameters")?,
                &ServiceTypeName::new("rcl_interfaces", "ListParameters"),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| rodr_ros::RosError::Dds(format!("parameter client for {fqn}: {e}")))?;
        let get = n
            .create_client::<GetParametersRequest, GetParametersResponse>(
                ServiceMapping::Enhanced,
                &name("get_parameters")?,
                &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| rodr_ros::RosError::Dds(format!("parameter client for {fqn}: {e}")))?;
        Ok(ParamFetch {
            node: fqn.to_owned(),
            list,
            get,
            names: None,
            sent: Vec::new(),
            last_send: None,
            done: false,
        })
    }

    /// Advances without blocking; `Some` once the values are in.
    fn poll(&mut self) -> Option<Fetched> {
        if self.done {
            return None;
        }
        // Answers.
        match &self.names {
            None => {
                while let Ok(Some((id, resp))) = self.list.receive_response() {
                    if self.sent.iter().any(|(s, _)| *s == id) {
                        self.names = Some(resp.result.names);
                        self.sent.clear();
                        self.last_send = None;
                        break;
                    }
                }
            }
            Some(names) => {
                while let Ok(Some((id, resp))) = self.get.receive_response() {
                    let Some(&(_, at)) = self.sent.iter().find(|(s, _)| *s == id) else {
                        continue;
                    };
                    if resp.values.len() != names.len() {
                        continue;
                    }
                    let mut params = ParamMap::new();
                    let mut skipped = Vec::new();
                    for (n, v) in names.iter().zip(resp.values) {
                        match ParamValue::try_from(ParameterValue::from(v)) {
                            Ok(v) => {
                                params.insert(n.clone(), v);
                            }
                            Err(_) => skipped.push(n.clone()),
                        }
                    }
                    self.done = true;
                    return Some(Fetched {
                        params,
                        requested_at_ns: at,
                        received_at_ns: now_ns(),
                        skipped,
                    });
                }
            }
        }
        // Requests.
        if self.last_send.is_none_or(|t| t.elapsed() >= PARAM_RESEND) {
            self.last_send = Some(Instant::now());
            let at = now_ns();
            let sent = match &self.names {
                None => self.list.send_request(ListParametersRequest {
                    prefixes: vec![],
                    depth: 0,
                }),
                Some(names) => self.get.send_request(GetParametersRequest {
                    names: names.clone(),
                }),
            };
            if let Ok(id) = sent {
                self.sent.push((id, at));
            }
        }
        None
    }
}

fn is_tl(q: &QosProfile) -> bool {
    q.durability == Durability::TransientLocal
}

/// The recorder: see the module doc.
pub struct Recorder {
    // Field order matters: readers and clients are dropped before the node and its context.
    subs: Vec<Recorded>,
    fetches: Vec<ParamFetch>,
    writer: Option<BagWriter>,
    path: PathBuf,
    wanted: Vec<String>,
    all: bool,
    fetched: Vec<String>,
    gaps: HashMap<(usize, [u8; 16]), i64>,
    errors: u64,
    started: Instant,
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
        let ctx = rodr_ros::ros_context()?;
        let argv: Vec<String> = ["--ros-args", "--disable-rosout-logs"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let args = ros_args::parse(&argv, "rodr_bag_recorder").map_err(rodr_ros::RosError::from)?;
        let node = RosNode::new(&ctx, NodeSpec::new("rodr_bag_recorder"), &args)?;
        let writer = BagWriter::create_with(
            &opts.output,
            WriterOptions {
                compression: opts.compression,
                ..WriterOptions::default()
            },
        )?;
        let wanted: Vec<String> = if opts.topics.is_empty() {
            dds::default_topics()
                .iter()
                .map(|t| t.name.to_owned())
                .collect()
        } else {
            opts.topics.clone()
        };
        let mut rec = Recorder {
            node,
            writer: Some(writer),
            path: opts.output.clone(),
            subs: Vec::new(),
            wanted,
            all: opts.all,
            fetches: Vec::new(),
            fetched: Vec::new(),
            gaps: HashMap::new(),
            errors: 0,
            started: Instant::now(),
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
                rec.subscribe(k.name, k.ros_type, &k.qos)?;
            }
        }
        for n in &opts.parameter_nodes {
            let f = ParamFetch::new(&mut rec.node, n)?;
            rec.fetches.push(f);
        }
        Ok(rec)
    }

    fn bag(&mut self) -> Result<&mut BagWriter> {
        self.writer.as_mut().ok_or_else(|| BagError::Write {
            path: self.path.clone(),
            source: mcap::McapError::AttemptedWriteAfterFailure,
        })
    }

    /// The topics subscribed so far.
    pub fn topics(&self) -> Vec<String> {
        self.subs.iter().map(|s| s.topic.clone()).collect()
    }

    fn subscribe(&mut self, topic: &str, ros_type: &str, offered: &QosProfile) -> Result<()> {
        let reader_qos = dds::deep_reader(offered, READER_DEPTH);
        let sub = self.node.raw_subscription(topic, ros_type, &reader_qos)?;
        let yaml = qos::offered_qos_yaml(offered);
        let channel = self.bag()?.add_channel(topic, ros_type, "", &yaml)?;
        self.subs.push(Recorded {
            topic: topic.to_owned(),
            sub,
            channel,
            count: 0,
            last_log_ns: 0,
            lost: 0,
            before_first: 0,
        });
        Ok(())
    }

    /// Subscribes to wanted (or, with `--all`, any) topics that discovery has found since.
    fn discover(&mut self, log: &mut dyn FnMut(&str)) -> Result<()> {
        let have: Vec<String> = self.topics();
        let missing: Vec<&String> = self.wanted.iter().filter(|w| !have.contains(w)).collect();
        if !self.all && missing.is_empty() {
            return Ok(());
        }
        let ctx = self.node.context().clone();
        let writers = ctx.domain_participant().discovered_writers();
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
            self.subscribe(&name, &ros_type, &q)?;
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
        let mut batch: Vec<(u64, usize, u64, Vec<u8>)> = Vec::new();
        for (i, s) in self.subs.iter_mut().enumerate() {
            loop {
                match s.sub.take() {
                    Ok(Some((raw, info))) => {
                        let recv = info
                            .received_timestamp()
                            .map(|t| u64::try_from(t.to_nanos()).unwrap_or(0))
                            .filter(|&t| t > 0)
                            .unwrap_or_else(now_ns);
                        let log_ns = recv.max(s.last_log_ns);
                        s.last_log_ns = log_ns;
                        let publish_ns = info
                            .source_timestamp()
                            .map(|t| u64::try_from(t.to_nanos()).unwrap_or(0))
                            .filter(|&t| t > 0)
                            .unwrap_or(recv);
                        let key = (i, info.publisher_gid().to_bytes16());
                        let seq = info.sequence_number();
                        match self.gaps.insert(key, seq) {
                            Some(prev) if seq > prev + 1 => s.lost += (seq - prev - 1) as u64,
                            Some(_) => {}
                            // A writer's samples are numbered from 1.
                            None => s.before_first += seq.saturating_sub(1).max(0) as u64,
                        }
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
        // Write in receive-time order (stable: a topic keeps its delivery order).
        batch.sort_by_key(|b| b.0);
        let n = batch.len();
        for (log_ns, i, publish_ns, data) in batch {
            let channel = self.subs[i].channel;
            self.subs[i].count += 1;
            let r = match self.writer.as_mut() {
                Some(w) => w.write_raw(channel, log_ns, publish_ns, &data),
                None => Ok(()),
            };
            if let Err(e) = r {
                self.errors += 1;
                log(&format!("writing {} failed: {e}", self.subs[i].topic));
            }
        }
        n
    }

    fn poll_params(&mut self, log: &mut dyn FnMut(&str)) -> Result<()> {
        let mut done = Vec::new();
        for f in &mut self.fetches {
            if let Some(got) = f.poll() {
                done.push((f.node.clone(), got));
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
            let n = got.params.len();
            self.bag()?.add_metadata(
                &params::record_name(&node),
                params::to_metadata(&got.params),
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
                if let Err(e) = self.bag()?.flush() {
                    self.errors += 1;
                    log(&format!("flushing failed: {e}"));
                }
            }
            if last_discovery.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
                last_discovery = Some(Instant::now());
                self.discover(log)?;
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        // What arrived up to the stop.
        self.drain(log);
        self.poll_params(log)?;
        for f in &self.fetches {
            if !f.done {
                log(&format!(
                    "parameters of {} not stored: the node did not answer",
                    f.node
                ));
            }
        }
        let duration_s = self.started.elapsed().as_secs_f64();
        let writer = self.writer.take();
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
            .filter(|s| s.lost > 0)
            .map(|s| (s.topic.clone(), s.lost))
            .collect();
        let before_first = self
            .subs
            .iter()
            .filter(|s| s.before_first > 0)
            .map(|s| (s.topic.clone(), s.before_first))
            .collect();
        Ok(RecordSummary {
            bag: self.path.clone(),
            messages,
            topics,
            lost,
            before_first,
            parameters: self.fetched.clone(),
            errors: self.errors,
            duration_s,
        })
    }

    /// The bag's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Known topics, for `--help` texts.
pub fn default_topic_names() -> Vec<&'static str> {
    dds::default_topics()
        .iter()
        .map(|t: &KnownTopic| t.name)
        .collect()
}
