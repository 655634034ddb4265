//! A running pair, served live: the view joins the domain as the recorder does (`--ros-args`,
//! `ROS_DOMAIN_ID`, an SROS2 enclave), reads the run's topics undecoded with the recorder's
//! QoS, and passes each message on to the WebSocket clients (behind its channel's rate limit),
//! with the derived error; the controller's parameters are the viewer's parameter panel. Its
//! readers poll and sleep 1 ms when idle, as the recorder's: the pair meets no more
//! back-pressure than from a recorder.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use bags::stream::RunMsg;
use foxglove::websocket::{Parameter, SetParametersResponder, Status};
use foxglove::{Context, WebSocketServerHandle};
use msgs::ParameterEvent;
use rodr_bag::dds;
use rodr_ros::raw::{timestamp_ns, unix_now_ns as now_ns};
use rodr_ros::{ros_args, NodeSpec, ParamValue, RawSubscription, RosError, RosNode};

use crate::derived::{Derived, ERROR_SCHEMA};
use crate::error::ViewError;
use crate::outlet::{send_error, Outlet, ERROR_TOPIC};
use crate::param_client::{NodeParams, Verdict};
use crate::params::{from_viewer, to_viewer, Handoff, ParamRequest};
use crate::reorder::Reorder;
use crate::run_msg::run_msg;
use crate::server::{self, Offer};

/// The view's node name.
pub const VIEW_NODE: &str = "rodr_view";
/// Each reader's keep-last depth: samples wait there while the view is descheduled.
const READER_DEPTH: usize = 4_096;
/// How often `/rodr_view/stats` is sent and the readers' matches are looked at.
const STATS_PERIOD: Duration = Duration::from_secs(1);
/// The run's topics the pairing merges (the reorder buffer's lanes).
const RUN_TOPICS: [&str; 3] = [
    bags::topics::JOINT_STATES,
    bags::topics::MOTOR_VOLTAGES,
    bags::topics::REFERENCE,
];
/// At most this many of the run's messages wait for a silent topic (about a second at 1 kHz).
const REORDER_CAP: usize = 4_096;
/// After this long without a message on the run's topics, the samples already answered go out
/// (the last of a run waits for a later message otherwise).
const RUN_QUIET: Duration = Duration::from_secs(1);
/// How long a set waits for the controller's verdict before the viewer is told it did not come.
const SET_TIMEOUT: Duration = Duration::from_secs(10);

/// What `rodr-view` (without a bag) is told.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    pub address: SocketAddr,
    /// Per-channel limit, messages per second (0: every message).
    pub rate_hz: f64,
    /// Messages queued per client before the oldest are dropped.
    pub client_backlog: usize,
    /// The controller whose parameters the viewer shows and sets, and whose joint names the
    /// derived error uses.
    pub controller_node: String,
    /// The plant (or driver) whose `link.length_m` the derived error uses, if it answers.
    pub plant_node: String,
    /// Read the run's topics reliably (as the recorder does), not best effort.
    pub reliable: bool,
    /// Everything from `--ros-args` on.
    pub ros_args: Vec<String>,
}

struct Reader {
    topic: String,
    sub: RawSubscription,
    matched: usize,
}

struct PendingSet {
    responder: SetParametersResponder,
    /// What was asked, in order: the value sent, or `None` if refused before sending.
    asked: Vec<(String, Option<ParamValue>)>,
    since: Instant,
}

/// The live view: see the module doc.
pub struct Live {
    // Readers and clients before the node and its context.
    readers: Vec<Reader>,
    controller: NodeParams,
    plant: NodeParams,
    outlet: Outlet,
    derived: Option<Derived>,
    /// The run's messages on their way to the pairing, in the order they were sent.
    reorder: Reorder<RunMsg>,
    /// When the pairing last took a message (it is finished after [`RUN_QUIET`] without one).
    last_run_msg: Option<Instant>,
    requests: Receiver<ParamRequest>,
    pending: HashMap<u64, PendingSet>,
    next_tag: u64,
    server: Option<WebSocketServerHandle>,
    address: SocketAddr,
    _node: RosNode,
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Live")
            .field("address", &self.address)
            .field("outlet", &self.outlet)
            .finish_non_exhaustive()
    }
}

/// What the view reads: the recorder's topics but `/clock` (the joint states carry the samples'
/// times; a viewer needs no second 1 kHz stream).
fn view_topics() -> Vec<dds::KnownTopic> {
    dds::default_topics()
        .into_iter()
        .filter(|t| t.name != bags::topics::CLOCK)
        .collect()
}

/// A topic's reader: the recorder's QoS for the run's topics with `reliable`, else best effort
/// for them (a best-effort reader sends no acknowledgement a writer could wait for: the view
/// cannot hold the pair back, at the price of what the network drops); `/parameter_events` and
/// `/rosout` always as the recorder reads them.
fn reader_qos(t: &dds::KnownTopic, reliable: bool) -> ros2_client::QosProfile {
    let q = dds::deep_reader(&t.reader_qos, READER_DEPTH);
    if reliable || RUN_TOPICS.iter().all(|r| *r != t.name) {
        q
    } else {
        q.reliability_best_effort()
    }
}

/// The view's node: its `--ros-args` (remaps, an SROS2 enclave, checked before DDS starts).
fn node(opts: &LiveOptions) -> Result<RosNode, ViewError> {
    let args = ros_args::tool_args(&[], &opts.ros_args, VIEW_NODE).map_err(RosError::from)?;
    if let Some(extra) = args.rest.first() {
        return Err(ViewError::Usage(format!(
            "`{extra}` after --ros-args: rodr-view's own options go before --ros-args"
        )));
    }
    let ctx = rodr_ros::ros_context_for(VIEW_NODE, args.enclave.as_deref())?;
    Ok(RosNode::new(&ctx, NodeSpec::new(VIEW_NODE), &args)?)
}

impl Live {
    /// Joins the domain, subscribes, and starts the server.
    pub fn start(opts: &LiveOptions) -> Result<Live, ViewError> {
        // The server first: a port in use is refused before anything joins the domain.
        let ctx = Context::new();
        let mut outlet = Outlet::new(&ctx, opts.rate_hz)?;
        let (handoff, requests) = Handoff::new();
        let offer = Offer {
            backlog: opts.client_backlog,
            params: Some(handoff),
            listener: None,
            playback: None,
        };
        let server = server::start(&ctx, opts.address, offer)?;
        let mut node = node(opts)?;
        let mut readers = Vec::new();
        for t in view_topics() {
            let qos = reader_qos(&t, opts.reliable);
            let sub = node.raw_subscription(t.name, t.ros_type, &qos)?;
            outlet.add_ros(t.name, t.ros_type)?;
            readers.push(Reader {
                topic: t.name.to_owned(),
                sub,
                matched: 0,
            });
        }
        outlet.add_json(ERROR_TOPIC, "rodr_view/Error", ERROR_SCHEMA)?;
        let controller = NodeParams::new(&mut node, &opts.controller_node)?;
        let plant = NodeParams::new(&mut node, &opts.plant_node)?;
        Ok(Live {
            readers,
            controller,
            plant,
            outlet,
            derived: None,
            reorder: Reorder::new(RUN_TOPICS.len(), REORDER_CAP),
            last_run_msg: None,
            requests,
            pending: HashMap::new(),
            next_tag: 0,
            address: server_address(&server, opts.address),
            server: Some(server),
            _node: node,
        })
    }

    /// Where clients connect.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Serves until `stop` is set.
    pub fn run(mut self, stop: &AtomicBool, log: &mut dyn FnMut(&str)) -> Result<(), ViewError> {
        let mut last_stats = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            let n = self.drain();
            self.poll_params(log);
            if self.last_run_msg.is_some_and(|t| t.elapsed() >= RUN_QUIET) {
                self.last_run_msg = None;
                self.flush_run();
            }
            if last_stats.elapsed() >= STATS_PERIOD {
                last_stats = Instant::now();
                self.outlet.send_stats(now_ns());
                self.log_matches(log);
            }
            if n == 0 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        if let Some(s) = self.server.take() {
            s.stop().wait_blocking();
        }
        Ok(())
    }

    fn drain(&mut self) -> usize {
        let mut n = 0;
        for i in 0..self.readers.len() {
            while let Ok(Some((raw, info))) = self.readers[i].sub.take() {
                n += 1;
                let t = now_ns();
                let sent = timestamp_ns(info.source_timestamp()).unwrap_or(t);
                let bytes = raw.to_cdr_bytes();
                let topic = self.readers[i].topic.clone();
                self.outlet.send(&topic, &bytes, t, t);
                self.derive(&topic, &bytes, sent);
            }
        }
        n
    }

    /// The pairing takes the run's messages by the time they were sent (`sent_ns`), through the
    /// reorder buffer; the derived samples go out stamped with the time they are computed.
    fn derive(&mut self, topic: &str, bytes: &[u8], sent_ns: u64) {
        if topic == bags::stream::PARAMETER_EVENTS {
            self.note_event(bytes);
            return;
        }
        if self.derived.is_none() {
            return;
        }
        let (Some(lane), Some(Ok(m))) = (
            RUN_TOPICS.iter().position(|t| *t == topic),
            run_msg(topic, bytes, sent_ns),
        ) else {
            return;
        };
        self.reorder.push(lane, sent_ns, m);
        self.last_run_msg = Some(Instant::now());
        while let Some(m) = self.reorder.pop_ready() {
            self.pair(&m);
        }
    }

    fn pair(&mut self, m: &RunMsg) {
        let t = now_ns();
        if let Some(d) = self.derived.as_mut() {
            let outlet = &mut self.outlet;
            d.push(m, &mut |s| send_error(outlet, &s, t, t));
        }
    }

    fn flush_run(&mut self) {
        while let Some(m) = self.reorder.pop_any() {
            self.pair(&m);
        }
        let t = now_ns();
        if let Some(d) = self.derived.as_mut() {
            let outlet = &mut self.outlet;
            d.flush_quiet(&mut |s| send_error(outlet, &s, t, t));
        }
    }

    fn note_event(&mut self, bytes: &[u8]) {
        let Ok(e) = msgs::from_cdr::<ParameterEvent>(bytes) else {
            return;
        };
        if e.node != self.controller.node() {
            return;
        }
        let mut shown = Vec::new();
        for p in e.new_parameters.iter().chain(&e.changed_parameters) {
            if let Some(v) = bags::params::from_msg(&p.value) {
                if let (ParamValue::Double(lim), Some(d)) = (&v, self.derived.as_mut()) {
                    if p.name == "voltage_limit_v" {
                        d.set_voltage_limit(*lim);
                    }
                }
                shown.push(to_viewer(&p.name, &v));
                self.controller.note_change(&p.name, v);
            }
        }
        if let Some(s) = &self.server {
            s.publish_parameter_values(shown);
        }
    }

    fn log_matches(&mut self, log: &mut dyn FnMut(&str)) {
        for r in &mut self.readers {
            if let Some(n) = r.sub.matched_changed(&mut r.matched) {
                log(&rodr_ros::raw::matched_line(&r.topic, n));
            }
        }
    }

    fn poll_params(&mut self, log: &mut dyn FnMut(&str)) {
        if self.controller.poll_read() {
            log(&format!("parameters of {} read", self.controller.node()));
        }
        if self.plant.poll_read() {
            log(&format!("parameters of {} read", self.plant.node()));
        }
        if self.derived.is_none() {
            self.derived = self.make_derived();
        }
        while let Ok(r) = self.requests.try_recv() {
            match r {
                ParamRequest::Get { names, responder } => responder.respond(self.shown(&names)),
                ParamRequest::Set { params, responder } => self.start_set(params, responder),
            }
        }
        for (tag, verdicts) in self.controller.poll_sets() {
            self.finish_set(tag, &verdicts);
        }
        let late: Vec<u64> = self
            .pending
            .iter()
            .filter(|(_, p)| p.since.elapsed() >= SET_TIMEOUT)
            .map(|(&t, _)| t)
            .collect();
        for tag in late {
            let verdicts = self.pending[&tag]
                .asked
                .iter()
                .map(|(n, _)| (n.clone(), Err("the node did not answer".to_owned())))
                .collect::<Vec<_>>();
            self.finish_set(tag, &verdicts);
        }
    }

    /// The derived channel's pairing, once the controller's joint names are known (the plant's
    /// link lengths if it answered, else the defaults).
    fn make_derived(&self) -> Option<Derived> {
        let names = match self.controller.values()?.get("joint_names")? {
            ParamValue::StringArray(n) if n.len() == 2 => n.clone(),
            _ => return None,
        };
        let l = match self.plant.values().and_then(|v| v.get("link.length_m")) {
            Some(ParamValue::DoubleArray(l)) if l.len() == 2 => [l[0], l[1]],
            _ => bags::run::DEFAULT_LINK_LENGTHS,
        };
        let limit_v = match self.controller.values()?.get("voltage_limit_v")? {
            ParamValue::Double(v) => *v,
            _ => return None,
        };
        Some(Derived::new(&names, l, limit_v))
    }

    /// The controller's parameters named (all when `names` is empty), as last known.
    fn shown(&self, names: &[String]) -> Vec<Parameter> {
        let Some(values) = self.controller.values() else {
            return Vec::new();
        };
        values
            .iter()
            .filter(|(n, _)| names.is_empty() || names.contains(n))
            .map(|(n, v)| to_viewer(n, v))
            .collect()
    }

    fn status(&self, s: Status) {
        if let Some(server) = &self.server {
            server.publish_status(s);
        }
    }

    fn start_set(&mut self, params: Vec<Parameter>, responder: SetParametersResponder) {
        let mut asked = Vec::new();
        let mut send = Vec::new();
        for p in &params {
            let current = self.controller.values().and_then(|v| v.get(&p.name));
            match from_viewer(p, current) {
                Ok(v) => {
                    asked.push((p.name.clone(), Some(v.clone())));
                    send.push((p.name.clone(), v));
                }
                Err(why) => {
                    self.status(Status::error(format!("{}: {why}", self.controller.node())));
                    asked.push((p.name.clone(), None));
                }
            }
        }
        let tag = self.next_tag;
        self.next_tag += 1;
        let pending = PendingSet {
            responder,
            asked,
            since: Instant::now(),
        };
        self.pending.insert(tag, pending);
        if send.is_empty() {
            self.finish_set(tag, &[]);
        } else if let Err(e) = self.controller.request_set(send, tag) {
            self.status(Status::error(e));
            self.finish_set(tag, &[]);
        }
    }

    /// Answers a set: each parameter's value afterwards; every refusal is also a status message
    /// with the controller's reason.
    fn finish_set(&mut self, tag: u64, verdicts: &[Verdict]) {
        let Some(p) = self.pending.remove(&tag) else {
            return;
        };
        let mut answer = Vec::new();
        for (name, sent) in p.asked {
            let verdict = verdicts.iter().find(|(n, _)| *n == name).map(|(_, v)| v);
            match (sent, verdict) {
                (Some(v), Some(Ok(()))) => {
                    self.controller.note_change(&name, v.clone());
                    answer.push(to_viewer(&name, &v));
                }
                (sent, verdict) => {
                    if let (Some(_), Some(Err(why))) = (sent, verdict) {
                        self.status(Status::error(format!(
                            "{}: {name} refused: {why}",
                            self.controller.node()
                        )));
                    }
                    answer.extend(self.shown(std::slice::from_ref(&name)));
                }
            }
        }
        p.responder.respond(answer);
    }
}

/// The address the server listens on (the port the OS chose for port 0).
fn server_address(s: &WebSocketServerHandle, asked: SocketAddr) -> SocketAddr {
    SocketAddr::new(asked.ip(), s.port())
}
