//! Which command answers which joint state in lockstep, after a resend.
//!
//! A command carries no stamp. When the plant publishes state k again (no answer within
//! `lockstep_timeout_s`), the controller may answer both copies (it repeats its cached, byte-
//! identical answer) or only the second (it never got the first). The plant takes the first
//! answer for k; a later byte-identical command is either that repeat (drop it) or already the
//! answer to k + 1 (e.g. both motors at the limit again). Dropping a real answer costs a
//! timeout and a resend, and the next state's answer then looks like a duplicate too: a run on a
//! saturated stretch crawls at one sample per timeout.
//!
//! The controller publishes `/rodr_controller/reference` stamped t_k after each answer, the
//! repeats included, on its own writer and in order. So when a byte-identical command is next:
//! - more references stamped t_k than answers to k taken → it is a repeat: drop it;
//! - a reference stamped t_{k+1} already here, and no extra t_k one → every repeat's reference
//!   came before it (one writer, in order): the command is the answer to k + 1;
//! - neither yet → wait for the next reference.
//!
//! Without a reference publisher (another controller) the plant keeps the old rule: drop the
//! byte-identical command.

use std::collections::BTreeMap;

/// What a command is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The answer to the state now waiting.
    Answer,
    /// A repeat of the answer to the resent state.
    Duplicate,
    /// Cannot tell until another reference arrives.
    Undecided,
}

/// The resent state whose repeats may still come, and the references seen since.
#[derive(Debug, Default)]
pub struct AnswerTracker {
    /// Repeats that may still come.
    pending: u64,
    /// The answer taken for the resent state.
    answer: Vec<f64>,
    /// The resent state's stamp, ns.
    resent_stamp_ns: i64,
    /// Answers to the resent state taken or dropped so far.
    answers_seen: u64,
    /// References per stamp (ns), pruned to the state last answered (or the resent one) and later.
    references: BTreeMap<i64, u64>,
}

impl AnswerTracker {
    /// State `stamp_ns` was sent `1 + resends` times and answered with `answer`.
    pub fn answered(&mut self, stamp_ns: i64, resends: u64, answer: &[f64]) {
        if resends == 0 {
            // Only later states' references can matter now.
            self.references.retain(|&t, _| t > stamp_ns);
            return;
        }
        self.pending = resends;
        self.answer = answer.to_vec();
        self.resent_stamp_ns = stamp_ns;
        self.answers_seen = 1;
        self.references.retain(|&t, _| t >= stamp_ns);
    }

    /// A reference stamped `stamp_ns` arrived (also before the state's answer is taken: the
    /// reference of the first answer may come while the plant still waits for it).
    pub fn reference(&mut self, stamp_ns: i64) {
        if self.pending == 0 || stamp_ns >= self.resent_stamp_ns {
            *self.references.entry(stamp_ns).or_insert(0) += 1;
        }
    }

    /// Judges `data`, received while the state stamped `waiting_stamp_ns` waits for its answer;
    /// `references` says whether the controller publishes references at all.
    pub fn judge(&mut self, data: &[f64], waiting_stamp_ns: i64, references: bool) -> Verdict {
        if self.pending == 0 {
            return Verdict::Answer;
        }
        if !bits_equal(data, &self.answer) {
            // Commands come in order: a repeat would have come before this other command.
            self.pending = 0;
            return Verdict::Answer;
        }
        let count = |t: i64| self.references.get(&t).copied().unwrap_or(0);
        if !references || count(self.resent_stamp_ns) > self.answers_seen {
            self.pending -= 1;
            self.answers_seen += 1;
            return Verdict::Duplicate;
        }
        if count(waiting_stamp_ns) > 0 {
            // Every repeat's reference came before this one: no repeat is still on its way.
            self.pending = 0;
            return Verdict::Answer;
        }
        Verdict::Undecided
    }

    /// No reference came to decide `judge`'s `Undecided`: fall back to the old rule (a repeat).
    pub fn give_up(&mut self) -> Verdict {
        self.pending = self.pending.saturating_sub(1);
        self.answers_seen += 1;
        Verdict::Duplicate
    }

    /// Repeats that may still come.
    pub fn pending(&self) -> u64 {
        self.pending
    }
}

fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMIT: [f64; 2] = [40.0, -40.0];

    #[test]
    fn a_repeat_shown_by_its_reference_is_dropped() {
        let mut t = AnswerTracker::default();
        t.answered(5, 1, &LIMIT);
        t.reference(5);
        t.reference(5);
        assert_eq!(t.judge(&LIMIT, 6, true), Verdict::Duplicate);
        assert_eq!(t.pending(), 0);
        // The next identical command is the answer to the state now waiting.
        assert_eq!(t.judge(&LIMIT, 6, true), Verdict::Answer);
    }

    #[test]
    fn an_identical_answer_to_the_next_state_is_kept() {
        // The controller never got the first copy of state 5: one reference stamped 5.
        let mut t = AnswerTracker::default();
        t.answered(5, 1, &LIMIT);
        t.reference(5);
        assert_eq!(t.judge(&LIMIT, 6, true), Verdict::Undecided);
        t.reference(6);
        assert_eq!(t.judge(&LIMIT, 6, true), Verdict::Answer);
        assert_eq!(t.pending(), 0);
    }

    #[test]
    fn without_references_the_identical_command_is_dropped() {
        let mut t = AnswerTracker::default();
        t.answered(5, 1, &LIMIT);
        assert_eq!(t.judge(&LIMIT, 6, false), Verdict::Duplicate);
        assert_eq!(t.judge(&LIMIT, 6, false), Verdict::Answer);
    }

    #[test]
    fn another_command_ends_the_repeats_and_no_resend_means_no_repeat() {
        let mut t = AnswerTracker::default();
        t.answered(5, 0, &LIMIT);
        assert_eq!(t.judge(&LIMIT, 6, true), Verdict::Answer);
        t.answered(7, 2, &LIMIT);
        assert_eq!(t.judge(&[1.0, 2.0], 8, true), Verdict::Answer);
        // Commands come in order: after another command, no repeat of 7's answer can follow.
        assert_eq!(t.pending(), 0);
        assert_eq!(t.judge(&LIMIT, 9, true), Verdict::Answer);
        t.answered(7, 2, &LIMIT);
        // Two repeats, both shown by references.
        for _ in 0..3 {
            t.reference(7);
        }
        assert_eq!(t.judge(&LIMIT, 8, true), Verdict::Duplicate);
        assert_eq!(t.judge(&LIMIT, 8, true), Verdict::Duplicate);
        assert_eq!(t.judge(&LIMIT, 8, true), Verdict::Answer);
    }

    #[test]
    fn a_reference_that_came_before_the_answer_was_taken_counts() {
        let mut t = AnswerTracker::default();
        t.answered(4, 0, &LIMIT);
        // Both references of state 5 arrive while the plant still waits (the resend's too).
        t.reference(5);
        t.reference(5);
        t.answered(5, 1, &LIMIT);
        assert_eq!(t.judge(&LIMIT, 6, true), Verdict::Duplicate);
        // Late references of old states are pruned at the next answer.
        t.reference(3);
        t.answered(6, 0, &LIMIT);
        assert!(t.references.keys().all(|&s| s > 6));
    }

    #[test]
    fn giving_up_drops_as_before() {
        let mut t = AnswerTracker::default();
        t.answered(5, 1, &LIMIT);
        assert_eq!(t.judge(&LIMIT, 6, true), Verdict::Undecided);
        assert_eq!(t.give_up(), Verdict::Duplicate);
        assert_eq!(t.pending(), 0);
    }

    #[test]
    fn minus_zero_is_not_plus_zero() {
        let mut t = AnswerTracker::default();
        t.answered(5, 1, &[0.0, 0.0]);
        assert_eq!(t.judge(&[-0.0, 0.0], 6, true), Verdict::Answer);
    }
}
