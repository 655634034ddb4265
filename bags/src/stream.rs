//! A recorded run read as a stream: the run's topics decoded one message at a time, in log-time
//! order, so `report`, `replay` and `plot` keep only what their output needs instead of the
//! whole bag ([`crate::recorded::read`] collects the same stream into memory).

use msgs::{Float64MultiArray, JointState, ParameterEvent};

use crate::error::{BagError, Result};
use crate::reader::{Bag, BagMessage, Messages, ProgressFn};
use crate::run::RunTopics;

/// `/parameter_events`.
pub const PARAMETER_EVENTS: &str = "/parameter_events";

/// A message with its log time.
#[derive(Debug, Clone, PartialEq)]
pub struct Logged<T> {
    /// Receive time (ns).
    pub log_time_ns: u64,
    /// Send time (ns).
    pub publish_time_ns: u64,
    /// The message.
    pub msg: T,
}

/// One message of a run's topics.
#[derive(Debug, Clone, PartialEq)]
pub enum RunMsg {
    /// `/joint_states`.
    State(Logged<JointState>),
    /// `/motor_voltages`.
    Voltage(Logged<Float64MultiArray>),
    /// `/rodr_controller/reference`.
    Reference(Logged<JointState>),
    /// `/parameter_events`.
    Event(Logged<ParameterEvent>),
}

impl RunMsg {
    /// Its receive time (ns).
    pub fn log_time_ns(&self) -> u64 {
        match self {
            RunMsg::State(m) | RunMsg::Reference(m) => m.log_time_ns,
            RunMsg::Voltage(m) => m.log_time_ns,
            RunMsg::Event(m) => m.log_time_ns,
        }
    }
}

/// How many messages each run topic holds (from the opening scan: known before streaming).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunCounts {
    /// Joint states.
    pub states: u64,
    /// Commands.
    pub voltages: u64,
    /// References.
    pub references: u64,
    /// Parameter events.
    pub events: u64,
}

/// The run's messages in log-time order, decoded (see the module doc).
pub struct RunStream<'a> {
    messages: Messages<'a>,
    topics: RunTopics,
    counts: RunCounts,
    progress: ProgressFn<'a>,
    done: u64,
}

impl std::fmt::Debug for RunStream<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunStream")
            .field("counts", &self.counts)
            .field("done", &self.done)
            .finish()
    }
}

fn topic_count(bag: &Bag, topic: &str) -> u64 {
    bag.channels()
        .iter()
        .filter(|c| c.topic == topic)
        .map(|c| c.message_count)
        .sum()
}

fn logged<T: msgs::RosMessage>(m: &BagMessage) -> Result<Logged<T>> {
    Ok(Logged {
        log_time_ns: m.log_time_ns,
        publish_time_ns: m.publish_time_ns,
        msg: m.decode()?,
    })
}

impl<'a> RunStream<'a> {
    /// Opens the stream of `bag`'s run topics (missing topics are empty; no joint states is an
    /// error). `progress(done, total)` counts messages.
    pub fn open(bag: &'a Bag, topics: &RunTopics, progress: ProgressFn<'a>) -> Result<Self> {
        if bag.channel(&topics.joint_states).is_none() {
            return Err(BagError::MissingData(format!(
                "the bag has no {} topic (joint states)",
                topics.joint_states
            )));
        }
        let wanted: Vec<&str> = [
            topics.joint_states.as_str(),
            topics.motor_voltages.as_str(),
            topics.reference.as_str(),
            PARAMETER_EVENTS,
        ]
        .into_iter()
        .filter(|t| bag.channel(t).is_some())
        .collect();
        let counts = RunCounts {
            states: topic_count(bag, &topics.joint_states),
            voltages: topic_count(bag, &topics.motor_voltages),
            references: topic_count(bag, &topics.reference),
            events: topic_count(bag, PARAMETER_EVENTS),
        };
        Ok(RunStream {
            messages: bag.messages_on(&wanted)?,
            topics: topics.clone(),
            counts,
            progress,
            done: 0,
        })
    }

    /// Messages per topic in the whole bag.
    pub fn counts(&self) -> RunCounts {
        self.counts
    }

    fn total(&self) -> u64 {
        let c = self.counts;
        c.states + c.voltages + c.references + c.events
    }

    fn decode(&self, m: &BagMessage) -> Result<RunMsg> {
        let topic: &str = &m.topic;
        Ok(if topic == self.topics.joint_states {
            RunMsg::State(logged(m)?)
        } else if topic == self.topics.motor_voltages {
            RunMsg::Voltage(logged(m)?)
        } else if topic == self.topics.reference {
            RunMsg::Reference(logged(m)?)
        } else {
            RunMsg::Event(logged(m)?)
        })
    }
}

impl Iterator for RunStream<'_> {
    type Item = Result<RunMsg>;

    fn next(&mut self) -> Option<Self::Item> {
        let Some(m) = self.messages.next() else {
            let total = self.total();
            (self.progress)(self.done, total);
            return None;
        };
        self.done += 1;
        if self.done.is_multiple_of(4096) {
            let total = self.total();
            (self.progress)(self.done, total);
        }
        Some(m.and_then(|m| self.decode(&m)))
    }
}
