//! A joint's velocity response to its motor voltage, as the law sees it: a motor is two lags in
//! series, the armature's τ_e = L/R and the mechanical τ_m (rotor plus the arm it carries), a
//! gain g (steady-state joint speed per volt) and a bias (gravity, disturbance, friction: what
//! the law books as uncertainty, eq. 24):
//!
//! τ_e ż = g·u(t) − z,   τ_m ω̇ = z − ω + b,
//!
//! with u(t) the command in force at t. Command k (the answer to sample k, taken at t_k)
//! acts from t_k + d_k (the actuation delay) until the next one acts. The response is linear in
//! g, in the initial (z, ω) and in b, so a fit searches only (d, τ_e, τ_m) and solves the rest
//! ([`crate::fit`]). Everything is in the samples' own time: t_k is sample k's stamp, from the
//! trace's start (σ apart for a driver that keeps its period; a sample the check did not answer
//! leaves a gap of 2σ, and the command before it stays in force over both).

/// The two lags, s (τ_e < τ_m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lags {
    pub tau_e_s: f64,
    pub tau_m_s: f64,
}

impl Lags {
    fn rates(&self) -> (f64, f64) {
        (1.0 / self.tau_e_s, 1.0 / self.tau_m_s)
    }

    /// The unit step response ω(t) from rest (a step of g·u = 1 at t = 0).
    pub fn step(&self, t_s: f64) -> f64 {
        if t_s <= 0.0 {
            return 0.0;
        }
        let (a, b) = self.rates();
        1.0 - (b * (-a * t_s).exp() - a * (-b * t_s).exp()) / (b - a)
    }

    /// ω(t) of the free response from z(0) = 1, ω(0) = 0.
    pub fn from_z(&self, t_s: f64) -> f64 {
        let (a, b) = self.rates();
        b * ((-a * t_s).exp() - (-b * t_s).exp()) / (b - a)
    }

    /// ω(t) of the free response from ω(0) = 1.
    pub fn from_omega(&self, t_s: f64) -> f64 {
        (-t_s / self.tau_m_s).exp()
    }

    /// Holds the state [z, ω] for `t_s` with g·u = `drive` (no bias).
    fn hold(&self, x: [f64; 2], drive: f64, t_s: f64) -> [f64; 2] {
        if t_s <= 0.0 {
            return x;
        }
        let (a, b) = self.rates();
        let (ea, eb) = ((-a * t_s).exp(), (-b * t_s).exp());
        let cross = b * (ea - eb) / (b - a);
        let z = ea * x[0] + (1.0 - ea) * drive;
        let w = cross * x[0] + eb * x[1] + drive * (1.0 - (b * ea - a * eb) / (b - a));
        [z, w]
    }
}

/// The velocity at each sample instant `t_s` of the response from rest to the commands `u`
/// (unit gain), command k acting from t_k + `delay_s(k)`, 0 before command 0 acts. A command
/// does not act before the previous one.
pub fn forced(lags: &Lags, t_s: &[f64], u: &[f64], delay_s: impl Fn(usize) -> f64) -> Vec<f64> {
    let n = u.len().min(t_s.len());
    let mut out = Vec::with_capacity(n);
    let mut x = [0.0, 0.0];
    let mut in_force = 0.0;
    // The next command to act and when (s from the trace's start).
    let mut next = 0usize;
    let acts = |j: usize| t_s[j] + delay_s(j);
    for k in 0..n {
        out.push(x[1]);
        let Some(&end) = t_s.get(k + 1) else { break };
        let mut t = t_s[k];
        while next < n && acts(next) < end {
            let at = acts(next).max(t);
            x = lags.hold(x, in_force, at - t);
            t = at;
            in_force = u[next];
            next += 1;
        }
        x = lags.hold(x, in_force, end - t);
    }
    out
}

/// Sample instants σ apart from 0, s.
pub fn regular_instants(sigma_s: f64, n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64 * sigma_s).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAGS: Lags = Lags {
        tau_e_s: 0.0006,
        tau_m_s: 0.007,
    };

    #[test]
    fn the_step_response_starts_flat_and_settles_at_one() {
        assert_eq!(LAGS.step(0.0), 0.0);
        assert!(LAGS.step(1e-6) < 1e-6);
        assert!((LAGS.step(0.2) - 1.0).abs() < 1e-9);
        // The forced response to a step held from rest is the step response.
        let u = vec![1.0; 50];
        let w = forced(&LAGS, &regular_instants(0.001, 50), &u, |_| 0.0003);
        for (k, w) in w.iter().enumerate() {
            let t = k as f64 * 0.001 - 0.0003;
            assert!((w - LAGS.step(t)).abs() < 1e-12, "k {k}: {w}");
        }
    }

    #[test]
    fn a_later_command_shifts_the_response_by_its_delay() {
        let mut u = vec![0.0; 40];
        u[10..].fill(2.0);
        for d in [0.0, 0.0004, 0.001, 0.0013] {
            let w = forced(&LAGS, &regular_instants(0.001, 40), &u, |_| d);
            for (k, w) in w.iter().enumerate() {
                let want = 2.0 * LAGS.step(k as f64 * 0.001 - 0.010 - d);
                assert!((w - want).abs() < 1e-12, "d {d} k {k}: {w} vs {want}");
            }
        }
        // The free responses start where they should.
        assert_eq!(LAGS.from_z(0.0), 0.0);
        assert_eq!(LAGS.from_omega(0.0), 1.0);
        let x = LAGS.hold([1.0, 0.0], 0.0, 0.003);
        assert!((x[1] - LAGS.from_z(0.003)).abs() < 1e-12);
    }

    #[test]
    fn a_skipped_sample_keeps_the_command_before_it_in_force() {
        // Regular samples where command 17 repeats command 16, against the same run with
        // sample 17 missing (the check did not answer it): the same velocities at the rest.
        let mut u: Vec<f64> = (0..40)
            .map(|k| if (k / 5) % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        u[17] = u[16];
        let t = regular_instants(0.001, 40);
        let full = forced(&LAGS, &t, &u, |_| 0.0006);
        let keep = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .enumerate()
                .filter(|(k, _)| *k != 17)
                .map(|(_, x)| *x)
                .collect()
        };
        let gapped = forced(&LAGS, &keep(&t), &keep(&u), |_| 0.0006);
        for (a, b) in keep(&full).iter().zip(&gapped) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }
}
