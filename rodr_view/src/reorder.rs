//! Messages of several readers put back into the order they were sent: each reader hands over
//! its own topic's samples, so a pass over the readers can take a joint state before the command
//! that caused it, and a reliable reader's repair can hold one topic back for a while. A merge by
//! the writers' source timestamps (one clock: the nodes run on one machine, or with synchronized
//! clocks): each reader (a lane) delivers its writer's samples in order, so once every lane has
//! delivered a message sent at or after t, nothing sent before t is still to come, and the held
//! messages up to t go out oldest first. A lane that falls silent (a node stopped) holds the
//! rest back until the caller says the run went quiet ([`Reorder::pop_any`]); at most `cap`
//! messages are held, the oldest going out first beyond that.

use std::collections::BTreeMap;

/// The reorder buffer (see the module doc).
#[derive(Debug, Clone)]
pub struct Reorder<T> {
    held: BTreeMap<(u64, u64), T>,
    /// The newest send time each lane delivered (`None`: nothing yet).
    newest_ns: Vec<Option<u64>>,
    cap: usize,
    seq: u64,
}

impl<T> Reorder<T> {
    /// For `lanes` readers, holding at most `cap` messages.
    pub fn new(lanes: usize, cap: usize) -> Reorder<T> {
        Reorder {
            held: BTreeMap::new(),
            newest_ns: vec![None; lanes],
            cap,
            seq: 0,
        }
    }

    /// A message of lane `lane`, sent at `sent_ns`.
    pub fn push(&mut self, lane: usize, sent_ns: u64, item: T) {
        self.seq += 1;
        if let Some(n) = self.newest_ns.get_mut(lane) {
            *n = Some(n.map_or(sent_ns, |n| n.max(sent_ns)));
        }
        self.held.insert((sent_ns, self.seq), item);
    }

    /// Up to when every lane has delivered, ns.
    fn watermark(&self) -> Option<u64> {
        self.newest_ns
            .iter()
            .copied()
            .try_fold(u64::MAX, |m, n| Some(m.min(n?)))
    }

    /// The next message in send order, once nothing sent before it can still come (or the
    /// buffer is full).
    pub fn pop_ready(&mut self) -> Option<T> {
        let (&(t, _), _) = self.held.first_key_value()?;
        let ready = self.held.len() > self.cap || self.watermark().is_some_and(|w| t <= w);
        if !ready {
            return None;
        }
        self.held.pop_first().map(|(_, v)| v)
    }

    /// The next message in send order, whatever is still to come (the run went quiet).
    pub fn pop_any(&mut self) -> Option<T> {
        self.held.pop_first().map(|(_, v)| v)
    }

    /// Messages held.
    pub fn len(&self) -> usize {
        self.held.len()
    }

    /// Whether none is held.
    pub fn is_empty(&self) -> bool {
        self.held.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STATES: usize = 0;
    const COMMANDS: usize = 1;

    #[test]
    fn a_state_taken_before_its_command_goes_out_after_it() {
        let mut r = Reorder::new(2, 100);
        // Taken in this order (the state reader first), sent in the other.
        r.push(STATES, 105, "state k+1");
        assert_eq!(r.pop_ready(), None, "no command seen yet");
        r.push(COMMANDS, 100, "command k");
        assert_eq!(r.pop_ready(), Some("command k"));
        assert_eq!(
            r.pop_ready(),
            None,
            "a command sent before 105 may still come"
        );
        r.push(COMMANDS, 112, "command k+1");
        assert_eq!(r.pop_ready(), Some("state k+1"));
        assert_eq!(r.pop_ready(), None);
        assert_eq!(r.pop_any(), Some("command k+1"));
        assert!(r.is_empty());
    }

    #[test]
    fn a_lane_held_back_by_a_repair_holds_the_others() {
        let mut r = Reorder::new(2, 100);
        r.push(COMMANDS, 10, "c0");
        for t in [11, 21, 31] {
            r.push(STATES, t, "s");
        }
        assert_eq!(r.pop_ready(), Some("c0"));
        assert_eq!(r.pop_ready(), None, "commands 20 and 30 are late, not lost");
        r.push(COMMANDS, 20, "c1");
        r.push(COMMANDS, 30, "c2");
        let out: Vec<_> = std::iter::from_fn(|| r.pop_ready()).collect();
        assert_eq!(out, ["s", "c1", "s", "c2"]);
        assert_eq!(r.len(), 1);
    }

    #[test]
    fn a_silent_lane_holds_no_more_than_the_cap() {
        let mut r = Reorder::new(2, 3);
        for t in 0..5 {
            r.push(STATES, t, t);
        }
        let out: Vec<_> = std::iter::from_fn(|| r.pop_ready()).collect();
        assert_eq!(out, [0, 1]);
        assert_eq!(r.len(), 3);
    }
}
