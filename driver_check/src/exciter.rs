//! The excitation: small, bounded commands, one joint at a time, decided sample by sample (the
//! shape of the laws: a plain struct with a step method, each sample's stamp passed in, no
//! clock read). Phases last a number of answered samples; the stamps are kept for the fit.
//!
//! 1. **Settle**: 0 V until the arm rests (every |q̇| below `rest_velocity_radps` for 0.1 s) or
//!    `rest_timeout_s` passes (an arm under gravity moves at 0 V); its posture then is the one
//!    excited around.
//! 2. **Probe joint 0, then joint 1** (before any feedback: a driver wired otherwise than the
//!    controller assumes would turn the hold into a runaway): open loop, +`excite_v` on the one
//!    joint for `probe_s`, −`excite_v` as long, then 0 V as long. Each joint's velocity change
//!    over the first half less that over the second (a constant drift, gravity, cancels) gives
//!    the response matrix W (joint i's response to joint j's command, rad/s per V). The arm's
//!    inverse inertia is symmetric positive definite, so a driver wired as assumed has W_jj > 0
//!    and det W > 0; swapped names, commands on the other motor or a reversed motor break one,
//!    and the excitation stops there (0 V). See [`Wiring`]. Before that, each joint's velocity
//!    integrated over the probes must match its position's change (deg/s, a flipped sign: the
//!    hold's damping would push instead), else it stops too.
//! 3. **Hold**: for `hold_s`, a proportional-derivative hold of both joints at that posture
//!    (`hold_gain_v_per_rad`, `hold_damping_v_s_per_rad`), until gravity is carried.
//! 4. **Excite joint 0, then joint 1**, `excite_s` each: a square wave of ±`excite_v` with
//!    segment lengths drawn from a fixed sequence (5-30 samples), on top of the hold; each segment is published after a
//!    wait cycling through [`OFFSETS`] (× σ) after its sample arrived, so that a delay that
//!    follows the publication (`on_arrival`) shows.
//! 5. **Limits** (only with `test_limits`, after both joints' excitation; the motor gets more
//!    than its rating, briefly): per joint, on top of the hold, 3 samples of 1.5 ×
//!    `voltage_limit_v` (a driver's limiter clips them), then the hold pushed `excite_v` further
//!    from 0 V, with 5 samples of NaN inside it (the contract: NaN is 0 V). The analysis reads which voltage acted from the
//!    response ([`crate::limits`]).
//! 6. **Watchdog**: one command held for `watchdog_hold_s` (the hold of that moment plus
//!    `excite_v` on joint 0), then nothing published for `watchdog_listen_s`: the driver should
//!    go to 0 V within its ~0.1 s watchdog.
//! 7. **Done**: 0 V.
//!
//! Every command is clipped to ±`max_voltage_v`. From the first excitation sample on, a joint
//! farther than `max_travel_rad` from the posture or faster than `max_velocity_radps` aborts at
//! once: 0 V from that sample on (the shell exits non-zero).

use serde::Serialize;

/// The publication waits, × σ, cycled per segment.
pub const OFFSETS: [f64; 4] = [0.0, 0.05, 0.1, 0.15];
/// Samples at rest that count as resting.
const REST_SAMPLES: usize = 100;

/// The excitation's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ExciteSettings {
    pub sigma_s: f64,
    /// No command exceeds this, V.
    pub max_voltage_v: f64,
    /// The square wave's amplitude, V.
    pub excite_v: f64,
    pub hold_gain_v_per_rad: f64,
    pub hold_damping_v_s_per_rad: f64,
    pub hold_s: f64,
    /// Each of the probe's three parts, s.
    pub probe_s: f64,
    pub max_travel_rad: f64,
    pub max_velocity_radps: f64,
    pub rest_velocity_radps: f64,
    pub rest_timeout_s: f64,
    /// Per joint, s.
    pub excite_s: f64,
    pub watchdog_hold_s: f64,
    /// The controller's `voltage_limit_v`, V (the limiter the driver should have).
    pub voltage_limit_v: f64,
    /// Run the limits phase (over-limit and NaN commands).
    pub test_limits: bool,
    pub watchdog_listen_s: f64,
}

impl ExciteSettings {
    /// Defaults for a period σ and a command bound.
    pub fn new(sigma_s: f64, max_voltage_v: f64) -> Self {
        ExciteSettings {
            sigma_s,
            max_voltage_v,
            excite_v: (0.5 * max_voltage_v).min(2.0),
            hold_gain_v_per_rad: 400.0,
            hold_damping_v_s_per_rad: 5.0,
            hold_s: 1.0,
            probe_s: 0.01,
            max_travel_rad: 0.2,
            max_velocity_radps: 1.0,
            rest_velocity_radps: 0.02,
            rest_timeout_s: 2.0,
            excite_s: 3.0,
            watchdog_hold_s: 0.2,
            voltage_limit_v: max_voltage_v,
            test_limits: false,
            watchdog_listen_s: 0.5,
        }
    }

    fn samples(&self, s: f64) -> usize {
        (s / self.sigma_s).round().max(1.0) as usize
    }
}

/// Where the excitation is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Settle,
    Probe(usize),
    Hold,
    Excite(usize),
    Limits(usize),
    WatchdogHold,
    Silence,
    Done,
    Aborted,
}

/// What to do with one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The command to publish, V, or `None`: publish nothing.
    pub command_v: Option<[f64; 2]>,
    /// How long after the sample arrived to publish it, s.
    pub offset_s: f64,
}

/// One sample and what was done with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub phase: Phase,
    /// The sample's stamp, s (from any origin: only differences are used).
    pub t_s: f64,
    pub q_rad: [f64; 2],
    pub qdot_radps: [f64; 2],
    pub step: Step,
}

/// The excitation's state.
#[derive(Debug, Clone)]
pub struct Exciter {
    s: ExciteSettings,
    phase: Phase,
    in_phase: usize,
    resting: usize,
    posture_rad: [f64; 2],
    did_not_rest: bool,
    segment_left: usize,
    segment: usize,
    level_v: f64,
    seed: u64,
    held_v: [f64; 2],
    /// The log index of each probe's first command.
    probe_start: [usize; 2],
    /// The log index of each limits test's first command.
    limits_start: [Option<usize>; 2],
    wiring: Option<Wiring>,
    velocity_scale: Option<[f64; 2]>,
    abort: Option<String>,
    log: Vec<Row>,
}

impl Exciter {
    /// An excitation with these settings (checked by the caller).
    pub fn new(s: ExciteSettings) -> Self {
        Exciter {
            s,
            phase: Phase::Settle,
            in_phase: 0,
            resting: 0,
            posture_rad: [0.0; 2],
            did_not_rest: false,
            segment_left: 0,
            segment: 0,
            level_v: 0.0,
            seed: 0x9E37_79B9_7F4A_7C15,
            held_v: [0.0; 2],
            probe_start: [0; 2],
            limits_start: [None; 2],
            wiring: None,
            velocity_scale: None,
            abort: None,
            log: Vec::new(),
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Why it aborted, if it did.
    pub fn abort_reason(&self) -> Option<&str> {
        self.abort.as_deref()
    }

    /// The posture excited around, and whether the arm never came to rest before it.
    pub fn posture(&self) -> ([f64; 2], bool) {
        (self.posture_rad, self.did_not_rest)
    }

    /// The probes' response matrix, once both ran.
    pub fn wiring(&self) -> Option<Wiring> {
        self.wiring
    }

    /// Per joint, the reported velocity integrated over the probes ÷ the position's change over
    /// them (1 for a driver that reports rad/s of the position it reports), once both ran.
    pub fn velocity_scale(&self) -> Option<[f64; 2]> {
        self.velocity_scale
    }

    /// Every sample so far.
    pub fn log(&self) -> &[Row] {
        &self.log
    }

    pub fn settings(&self) -> &ExciteSettings {
        &self.s
    }

    /// The command for the newest sample, stamped `t_s`.
    pub fn step(&mut self, t_s: f64, q_rad: [f64; 2], qdot_radps: [f64; 2]) -> Step {
        let step = self.decide(q_rad, qdot_radps);
        self.log.push(Row {
            phase: self.phase,
            t_s,
            q_rad,
            qdot_radps,
            step,
        });
        step
    }

    fn zero() -> Step {
        Step {
            command_v: Some([0.0; 2]),
            offset_s: 0.0,
        }
    }

    fn enter(&mut self, phase: Phase) {
        self.phase = phase;
        self.in_phase = 0;
    }

    fn decide(&mut self, q: [f64; 2], qdot: [f64; 2]) -> Step {
        if !matches!(self.phase, Phase::Settle | Phase::Done | Phase::Aborted) {
            if let Some(why) = self.crossed(q, qdot) {
                self.abort = Some(self.with_probe_diagnosis(why));
                self.enter(Phase::Aborted);
            }
        }
        self.in_phase += 1;
        match self.phase {
            Phase::Settle => self.settle(q, qdot),
            Phase::Probe(j) => self.probe(j),
            Phase::Hold => self.hold_phase(q, qdot),
            Phase::Excite(j) => self.excite(j, q, qdot),
            Phase::Limits(j) => self.limits(j, q, qdot),
            Phase::WatchdogHold => self.watchdog_hold(q, qdot),
            Phase::Silence => self.silence(),
            Phase::Done | Phase::Aborted => Self::zero(),
        }
    }

    fn crossed(&self, q: [f64; 2], qdot: [f64; 2]) -> Option<String> {
        (0..2).find_map(|j| {
            let travel = (q[j] - self.posture_rad[j]).abs();
            if travel.is_nan() || travel > self.s.max_travel_rad {
                Some(format!(
                    "joint {j} moved {travel:.4} rad from the posture (limit --max-travel-rad {})",
                    self.s.max_travel_rad
                ))
            } else if qdot[j].is_nan() || qdot[j].abs() > self.s.max_velocity_radps {
                Some(format!(
                    "joint {j} reached {:.4} rad/s (limit --max-velocity-radps {})",
                    qdot[j], self.s.max_velocity_radps
                ))
            } else {
                None
            }
        })
    }

    /// An abort during the probes says what the probes saw so far of the velocity (a velocity
    /// in deg/s crosses the velocity limit before the probes end).
    fn with_probe_diagnosis(&self, why: String) -> String {
        if !matches!(self.phase, Phase::Probe(_)) {
            return why;
        }
        match velocity_scale(self.probe_rows()).and_then(velocity_fault) {
            Some(v) => format!("{why}; velocity: {v}"),
            None => why,
        }
    }

    fn settle(&mut self, q: [f64; 2], qdot: [f64; 2]) -> Step {
        let still = qdot.iter().all(|v| v.abs() < self.s.rest_velocity_radps);
        self.resting = if still { self.resting + 1 } else { 0 };
        let timed_out = self.in_phase >= self.s.samples(self.s.rest_timeout_s);
        if self.resting >= REST_SAMPLES || timed_out {
            self.did_not_rest = self.resting < REST_SAMPLES;
            self.posture_rad = q;
            self.enter(Phase::Probe(0));
        }
        Self::zero()
    }

    fn probe(&mut self, j: usize) -> Step {
        let n = self.s.samples(self.s.probe_s);
        let k = self.in_phase - 1;
        if k == 0 {
            self.probe_start[j] = self.log.len();
        }
        let mut v = [0.0; 2];
        v[j] = match k / n {
            0 => self.s.excite_v,
            1 => -self.s.excite_v,
            _ => 0.0,
        };
        if k + 1 >= 3 * n {
            if j == 0 {
                self.enter(Phase::Probe(1));
            } else {
                self.end_probes(n);
            }
        }
        Step {
            command_v: Some(self.clip(v)),
            offset_s: 0.0,
        }
    }

    /// The rows since the first probe began.
    fn probe_rows(&self) -> &[Row] {
        &self.log[self.probe_start[0].min(self.log.len())..]
    }

    fn end_probes(&mut self, n: usize) {
        self.velocity_scale = velocity_scale(self.probe_rows());
        if let Some(why) = self.velocity_scale.and_then(velocity_fault) {
            self.abort = Some(format!("velocity: {why}"));
            self.enter(Phase::Aborted);
            return;
        }
        let w = Wiring::from_probes(&self.log, self.probe_start, n, self.s.excite_v);
        self.wiring = w;
        match w.map(|w| w.fault()) {
            Some(None) => self.enter(Phase::Hold),
            Some(Some(why)) => {
                self.abort = Some(format!("wiring: {why}"));
                self.enter(Phase::Aborted);
            }
            None => {
                self.abort = Some("wiring: the probes' samples are missing".to_owned());
                self.enter(Phase::Aborted);
            }
        }
    }

    fn hold(&self, q: [f64; 2], qdot: [f64; 2]) -> [f64; 2] {
        [0, 1].map(|j| {
            -self.s.hold_gain_v_per_rad * (q[j] - self.posture_rad[j])
                - self.s.hold_damping_v_s_per_rad * qdot[j]
        })
    }

    fn hold_phase(&mut self, q: [f64; 2], qdot: [f64; 2]) -> Step {
        if self.in_phase >= self.s.samples(self.s.hold_s) {
            self.enter(Phase::Excite(0));
        }
        Step {
            command_v: Some(self.clip(self.hold(q, qdot))),
            offset_s: 0.0,
        }
    }

    fn clip(&self, v: [f64; 2]) -> [f64; 2] {
        let m = self.s.max_voltage_v;
        v.map(|x| if x.is_finite() { x.clamp(-m, m) } else { 0.0 })
    }

    /// The next segment length, 5-30 samples (xorshift64: the same sequence every run).
    fn next_length(&mut self) -> usize {
        self.seed ^= self.seed << 13;
        self.seed ^= self.seed >> 7;
        self.seed ^= self.seed << 17;
        5 + (self.seed % 26) as usize
    }

    fn excite(&mut self, j: usize, q: [f64; 2], qdot: [f64; 2]) -> Step {
        if self.segment_left == 0 {
            self.segment_left = self.next_length();
            self.segment += 1;
            self.level_v = if self.segment.is_multiple_of(2) {
                self.s.excite_v
            } else {
                -self.s.excite_v
            };
        }
        self.segment_left -= 1;
        let mut v = self.hold(q, qdot);
        v[j] += self.level_v;
        let offset_s = OFFSETS[self.segment % OFFSETS.len()] * self.s.sigma_s;
        let step = Step {
            command_v: Some(self.clip(v)),
            offset_s,
        };
        if self.in_phase >= self.s.samples(self.s.excite_s) {
            self.segment_left = 0;
            self.enter(match (j, self.s.test_limits) {
                (0, _) => Phase::Excite(1),
                (_, true) => Phase::Limits(0),
                (_, false) => Phase::WatchdogHold,
            });
        }
        step
    }

    /// Where joint `j`'s limits test began in the log, if it ran.
    pub fn limits_start(&self, j: usize) -> Option<usize> {
        self.limits_start[j]
    }

    fn limits(&mut self, j: usize, q: [f64; 2], qdot: [f64; 2]) -> Step {
        let k = self.in_phase - 1;
        if k == 0 {
            self.limits_start[j] = Some(self.log.len());
        }
        let mut v = self.clip(self.hold(q, qdot));
        match LimitsPart::at(k) {
            LimitsPart::Over => v[j] = LIMITS_OVER * self.s.voltage_limit_v,
            LimitsPart::Level => {
                // Away from 0 V by at least excite_v, so that 0 V and the level differ.
                let m = self.s.max_voltage_v;
                v[j] = (v[j] + self.s.excite_v.copysign(v[j])).clamp(-m, m);
            }
            LimitsPart::NotANumber => v[j] = f64::NAN,
            LimitsPart::Hold => {}
        }
        if k + 1 >= LIMITS_SAMPLES {
            self.enter(if j == 0 {
                Phase::Limits(1)
            } else {
                Phase::WatchdogHold
            });
        }
        Step {
            command_v: Some(v),
            offset_s: 0.0,
        }
    }

    fn watchdog_hold(&mut self, q: [f64; 2], qdot: [f64; 2]) -> Step {
        if self.in_phase == 1 {
            let mut v = self.hold(q, qdot);
            v[0] += self.s.excite_v;
            self.held_v = self.clip(v);
        }
        if self.in_phase >= self.s.samples(self.s.watchdog_hold_s) {
            self.enter(Phase::Silence);
        }
        Step {
            command_v: Some(self.held_v),
            offset_s: 0.0,
        }
    }

    fn silence(&mut self) -> Step {
        if self.in_phase >= self.s.samples(self.s.watchdog_listen_s) {
            self.enter(Phase::Done);
        }
        Step {
            command_v: None,
            offset_s: 0.0,
        }
    }
}

/// The over-limit command of the limits test, × `voltage_limit_v`.
pub const LIMITS_OVER: f64 = 1.5;
/// The limits test's samples per joint.
pub const LIMITS_SAMPLES: usize = 88;

/// What the limits test sends at its sample k: the hold (k < 20), 3 samples over the limit, the
/// hold pushed `excite_v` away from 0 V (k ≥ 23) with NaN at k = 53..58.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitsPart {
    Hold,
    Over,
    Level,
    NotANumber,
}

impl LimitsPart {
    pub fn at(k: usize) -> Self {
        match k {
            20..23 => LimitsPart::Over,
            53..58 => LimitsPart::NotANumber,
            23.. => LimitsPart::Level,
            _ => LimitsPart::Hold,
        }
    }
}

/// Per joint: ∫ q̇ dt over `rows` (trapezoids on the stamps) ÷ the position's change over them;
/// `None` when a joint did not move. Integrating the velocity, rather than differentiating the
/// position, keeps encoder quantization out of it.
fn velocity_scale(rows: &[Row]) -> Option<[f64; 2]> {
    let (first, last) = (rows.first()?, rows.last()?);
    let mut out = [0.0; 2];
    for (j, o) in out.iter_mut().enumerate() {
        let integral: f64 = rows
            .windows(2)
            .map(|w| 0.5 * (w[0].qdot_radps[j] + w[1].qdot_radps[j]) * (w[1].t_s - w[0].t_s))
            .sum();
        let moved = last.q_rad[j] - first.q_rad[j];
        if moved == 0.0 || !moved.is_finite() {
            return None;
        }
        *o = integral / moved;
    }
    Some(out)
}

/// What the velocity scales say is wrong, if anything ([`crate::values::scale_fault`], the
/// listening check's rule).
pub fn velocity_fault(scale: [f64; 2]) -> Option<String> {
    (0..2).find_map(|j| {
        let why = crate::values::scale_fault(scale[j])?;
        Some(format!(
            "joint {}'s velocity integrated over the probes is {:.3} × its position's change: {why}",
            j + 1,
            scale[j]
        ))
    })
}

/// The probe's response is read this many samples after each part starts (the actuation
/// delay and the armature's lag).
const PROBE_LAG: usize = 2;

/// The probes' response matrix: `w[i][j]`, joint i's velocity response to joint j's command,
/// rad/s per V.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Wiring {
    pub w: [[f64; 2]; 2],
}

impl Wiring {
    /// From the probes that started at log rows `start`, parts of `n` samples at ±`v`.
    fn from_probes(log: &[Row], start: [usize; 2], n: usize, v: f64) -> Option<Wiring> {
        let mut w = [[0.0; 2]; 2];
        for (j, &s) in start.iter().enumerate() {
            let at = |m: usize| log.get(s + m * n + PROBE_LAG).map(|r| r.qdot_radps);
            let (a, b, c) = (at(0)?, at(1)?, at(2)?);
            for i in 0..2 {
                w[i][j] = ((b[i] - a[i]) - (c[i] - b[i])) / (2.0 * v);
            }
        }
        Some(Wiring { w })
    }

    pub fn det(&self) -> f64 {
        self.w[0][0] * self.w[1][1] - self.w[0][1] * self.w[1][0]
    }

    /// The matrix and its determinant, as the findings print them.
    pub fn describe(&self) -> String {
        let w = &self.w;
        format!(
            "W = [[{:.3e}, {:.3e}], [{:.3e}, {:.3e}]] rad/s per V (row: joint moved, column: joint commanded), det {:.3e}",
            w[0][0], w[0][1], w[1][0], w[1][1], self.det()
        )
    }

    /// What is wrong with the wiring, if anything.
    pub fn fault(&self) -> Option<String> {
        let w = &self.w;
        let figure = self.describe();
        if !w.iter().flatten().all(|x| x.is_finite()) {
            return Some(format!("{figure}: not finite"));
        }
        if self.det() <= 0.0 {
            return Some(format!(
                "{figure}: det W <= 0, as with the joint names swapped, commands applied to the other motor or one motor's sign reversed"
            ));
        }
        (0..2).find(|&j| w[j][j] <= 0.0).map(|j| {
            format!(
                "{figure}: a positive voltage on joint {} drives it backwards (both motors' signs reversed?)",
                j + 1
            )
        })
    }
}

/// The log as CSV: one row per sample (`command` empty where nothing was published).
pub fn csv(rows: &[Row]) -> String {
    let mut out = String::from("phase,t_s,q1_rad,q2_rad,qdot1_radps,qdot2_radps,v1,v2,wait_s\n");
    for r in rows {
        let (v1, v2) = r
            .step
            .command_v
            .map_or((String::new(), String::new()), |v| {
                (v[0].to_string(), v[1].to_string())
            });
        out.push_str(&format!(
            "{:?},{},{},{},{},{},{v1},{v2},{}\n",
            r.phase,
            r.t_s,
            r.q_rad[0],
            r.q_rad[1],
            r.qdot_radps[0],
            r.qdot_radps[1],
            r.step.offset_s
        ));
    }
    out
}
