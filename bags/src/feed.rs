//! The lockstep answers of a streamed run, by order: the n-th command and reference belong to the
//! n-th answered joint state (see [`crate::recorded`]). A [`Feed`] pulls messages from a
//! [`RunStream`] only as far as the caller asks (the next state, answer n, every message logged
//! up to a time) and forgets answers once they are paired, so it holds the skew between the
//! topics, not the run.

use std::collections::VecDeque;

use msgs::{Float64MultiArray, JointState, ParameterEvent};

use crate::error::Result;
use crate::recorded::Logged;
use crate::stream::{RunCounts, RunMsg, RunStream};

/// One topic's messages by their index in the topic, from `base` on.
#[derive(Debug, Clone)]
struct Indexed<T> {
    items: VecDeque<T>,
    base: usize,
    seen: usize,
}

impl<T> Default for Indexed<T> {
    fn default() -> Self {
        Indexed {
            items: VecDeque::new(),
            base: 0,
            seen: 0,
        }
    }
}

impl<T> Indexed<T> {
    /// Stores the next message if its index is below `cap` (later ones can never be asked for).
    fn push(&mut self, item: T, cap: usize) {
        if self.seen >= self.base && self.seen < cap {
            self.items.push_back(item);
        }
        self.seen += 1;
    }

    fn get(&self, n: usize) -> Option<&T> {
        self.items.get(n.checked_sub(self.base)?)
    }

    fn forget_before(&mut self, n: usize) {
        while self.base < n {
            if self.items.pop_front().is_none() && self.seen < n {
                self.base = n;
                return;
            }
            self.base += 1;
        }
    }
}

/// A lockstep run pulled from its stream on demand (see the module doc).
pub struct Feed<'a> {
    stream: RunStream<'a>,
    counts: RunCounts,
    states: VecDeque<Logged<JointState>>,
    states_taken: u64,
    voltages: Indexed<Logged<Float64MultiArray>>,
    references: Indexed<Logged<JointState>>,
    events: Vec<Logged<ParameterEvent>>,
    events_seen: u64,
    newest_log_ns: Option<u64>,
    state_log_span: Option<(u64, u64)>,
    ended: bool,
    peak_held: usize,
}

impl std::fmt::Debug for Feed<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Feed")
            .field("counts", &self.counts)
            .field("states_queued", &self.states.len())
            .field("voltages_queued", &self.voltages.items.len())
            .field("references_queued", &self.references.items.len())
            .finish()
    }
}

impl<'a> Feed<'a> {
    /// A feed over `stream`.
    pub fn new(stream: RunStream<'a>) -> Self {
        Feed {
            counts: stream.counts(),
            stream,
            states: VecDeque::new(),
            states_taken: 0,
            voltages: Indexed::default(),
            references: Indexed::default(),
            events: Vec::new(),
            events_seen: 0,
            newest_log_ns: None,
            state_log_span: None,
            ended: false,
            peak_held: 0,
        }
    }

    /// Messages per topic in the whole bag.
    pub fn counts(&self) -> RunCounts {
        self.counts
    }

    /// Answers with an index at or above this can never be asked for: each state left gives at
    /// most one answer, and one more command may follow the last (the node's stop command).
    fn cap(&self) -> usize {
        let left = self.counts.states.saturating_sub(self.states_taken) as usize;
        self.voltages.base.max(self.references.base) + left + 2
    }

    /// Reads one more message; `false` at the end of the stream.
    fn pull(&mut self) -> Result<bool> {
        let Some(m) = self.stream.next().transpose()? else {
            self.ended = true;
            return Ok(false);
        };
        let t = m.log_time_ns();
        self.newest_log_ns = Some(self.newest_log_ns.map_or(t, |n| n.max(t)));
        let cap = self.cap();
        match m {
            RunMsg::State(s) => {
                let (first, _) = self.state_log_span.unwrap_or((t, t));
                self.state_log_span = Some((first, t));
                self.states.push_back(s);
            }
            RunMsg::Voltage(v) => self.voltages.push(v, cap),
            RunMsg::Reference(r) => self.references.push(r, cap),
            RunMsg::Event(e) => {
                self.events_seen += 1;
                self.events.push(e);
            }
        }
        let held = self.states.len() + self.voltages.items.len() + self.references.items.len();
        self.peak_held = self.peak_held.max(held);
        Ok(true)
    }

    /// The next joint state, in recorded order; `None` after the last.
    pub fn next_state(&mut self) -> Result<Option<Logged<JointState>>> {
        while self.states.is_empty() && self.pull()? {}
        let s = self.states.pop_front();
        if s.is_some() {
            self.states_taken += 1;
        }
        Ok(s)
    }

    /// Command `n` (0 = the first recorded), if the bag has it.
    pub fn voltage(&mut self, n: usize) -> Result<Option<&Logged<Float64MultiArray>>> {
        while n >= self.voltages.seen && (n as u64) < self.counts.voltages && self.pull()? {}
        Ok(self.voltages.get(n))
    }

    /// Reference `n`, if the bag has it.
    pub fn reference(&mut self, n: usize) -> Result<Option<&Logged<JointState>>> {
        while n >= self.references.seen && (n as u64) < self.counts.references && self.pull()? {}
        Ok(self.references.get(n))
    }

    /// Answers before `n` are paired: they are dropped (and not stored when they arrive).
    pub fn forget_answers_before(&mut self, n: usize) {
        self.voltages.forget_before(n);
        self.references.forget_before(n);
    }

    /// Reads on until every message logged at or before `log_time_ns` is in (only while
    /// parameter events are left: they are what a caller waits for).
    pub fn read_events_until(&mut self, log_time_ns: u64) -> Result<()> {
        while self.events_seen < self.counts.events
            && self.newest_log_ns.is_none_or(|n| n <= log_time_ns)
            && self.pull()?
        {}
        Ok(())
    }

    /// The parameter events received since the last call, in log order.
    pub fn take_events(&mut self) -> Vec<Logged<ParameterEvent>> {
        std::mem::take(&mut self.events)
    }

    /// Reads the rest of the stream, keeping events and the answers still wanted; joint states
    /// are dropped (`next_state` gives no more).
    pub fn read_to_end(&mut self) -> Result<()> {
        self.states_taken = self.counts.states;
        while self.pull()? {
            self.states.clear();
        }
        Ok(())
    }

    /// Commands recorded after the first `answers` that no state explains (all but one 0 V stop
    /// command: [`crate::recorded::unexplained_commands`]). Reads as far as it needs.
    pub fn unexplained_commands(&mut self, answers: usize) -> Result<usize> {
        let extra = (self.counts.voltages as usize).saturating_sub(answers);
        let stop = extra == 1
            && self
                .voltage(answers)?
                .is_some_and(|v| v.msg.data.iter().all(|x| *x == 0.0));
        Ok(if stop { 0 } else { extra })
    }

    /// Receive times of the first and the last joint state read so far.
    pub fn state_log_span(&self) -> Option<(u64, u64)> {
        self.state_log_span
    }

    /// The most states and answers held at once (what the feed's memory grows with).
    pub fn peak_held(&self) -> usize {
        self.peak_held
    }

    /// Whether the stream is read to its end.
    pub fn ended(&self) -> bool {
        self.ended
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexed_keeps_what_may_be_asked_for() {
        let mut ix = Indexed::default();
        for i in 0..5 {
            ix.push(i, 4);
        }
        assert_eq!(
            (ix.get(0), ix.get(3), ix.get(4)),
            (Some(&0), Some(&3), None)
        );
        ix.forget_before(2);
        assert_eq!((ix.get(1), ix.get(2)), (None, Some(&2)));
        // Forgotten before they arrive: not stored.
        ix.forget_before(7);
        ix.push(5, 100);
        ix.push(6, 100);
        ix.push(7, 100);
        assert_eq!((ix.get(6), ix.get(7)), (None, Some(&7)));
        assert_eq!(ix.items.len(), 1);
    }
}
