//! The lag a law may be told: the rule that turns what is known of the actuator (a fixed
//! actuation delay d and the armature's electrical time constant τ = L/R) into one equivalent
//! dead time λ within a period, and the one place that tells a law's parameters λ.
//!
//! Neither the paper's nominal model (eq. 9-18) nor RTOMNDR's has the armature's inductance: a
//! voltage step at t_k + d reaches the torque through the current's first-order lag,
//! i(t) = (V/R)(1 − e^(−(t − t_k − d)/τ)). Both lag-aware designs (RODR's `lq.design:
//! delay_augmented`, RTOMNDR's three-step deadbeat) model the command as acting as
//! (1 − δ)V_k + δV_{k-1}, a two-tap model with δ = λ/σ. The rule fixes λ from d, τ and σ alone,
//! before any run: the two-tap model is matched to the sampled actuator at DC (both give one
//! period's worth) and at the Nyquist frequency z = −1, where a loop that cancels its input's
//! dynamics is most sensitive. With c_n the step's deficit in period n against an instant step
//! (c_0 = d + τ(1 − b), c_n = τ b aⁿ⁻¹(1 − a) for n ≥ 1, a = e^(−σ/τ), b = e^(−(σ−d)/τ)), the
//! match is λ = Σ (−1)ⁿ c_n = d + τ(1 − b) − τ b (1 − a)/(1 + a); for d = 0, λ = τ tanh(σ/2τ).
//!
//! Why not the first period's deficit c_0 alone (τ(1 − e^(−σ/τ)) = 0.50 ms for Table 2's
//! motors): a lag alone drives c_0/σ towards 1 as τ grows, through δ = 1/2, where the two-tap
//! model's gain at z = −1, 1 − 2δ, vanishes while the armature's is 0.17σ. Measured on the
//! paper's arm, RODR designed on δ = 0.499 breaks into a growing oscillation at z ≈ −1 within
//! 0.3 s (and is fine at δ = 0.49 and 0.6; `rodr-offline --known-lag 0.000499 --json`). With the
//! matched λ the two-tap model's gain at z = −1, σ − 2λ, equals the armature's by construction,
//! and λ stays below σ/2 for every τ when d = 0 (0.415 ms for Table 2's motors).

use crate::params::{ControllerParams, LqDesign};

/// λ = d + τ(1 − b) − τ b (1 − a)/(1 + a), capped at σ, s: the lag of the two-tap model matched
/// to an actuation delay `delay_s` followed by a first-order lag `tau_s`, sampled at `sigma_s`
/// (module doc). `tau_s` = 0 gives d; d = 0 gives τ tanh(σ/2τ).
pub fn equivalent_dead_time_s(tau_s: f64, sigma_s: f64, delay_s: f64) -> f64 {
    if tau_s <= 0.0 {
        return delay_s.min(sigma_s);
    }
    let a = (-sigma_s / tau_s).exp();
    let b = (-(sigma_s - delay_s).max(0.0) / tau_s).exp();
    (delay_s + tau_s * (1.0 - b) - tau_s * b * (1.0 - a) / (1.0 + a)).min(sigma_s)
}

impl ControllerParams {
    /// Tells the law a known lag λ (s, 0 ≤ λ ≤ σ), the same knowledge for every law: RODR books
    /// the last period's input as V_{k-2} over λ and V_{k-1} after it and designs its LQ gain on
    /// the model that knows it (`delay_augmented`; the paper's design when λ = 0); RTOMNDR's
    /// estimate and deadbeat use it (`rtomndr.lag_s`). PD ignores it.
    pub fn know_lag(&mut self, lag_s: f64) {
        self.actuation_delay_s = lag_s;
        self.rtomndr_lag_s = lag_s;
        self.lq_design = if lag_s > 0.0 {
            LqDesign::DelayAugmented
        } else {
            LqDesign::Paper
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-period integrals of the current's response to one period's pulse, by
    /// quadrature of i(t) itself (not of the closed form).
    fn pulse_response(tau_s: f64, sigma_s: f64, delay_s: f64, periods: usize) -> Vec<f64> {
        let per = 20_000;
        let h = sigma_s / per as f64;
        let (mut i, mut out) = (0.0f64, Vec::new());
        for n in 0..periods {
            let mut sum = 0.0;
            for j in 0..per {
                let t = (n * per + j) as f64 * h + 0.5 * h;
                let v = if (delay_s..delay_s + sigma_s).contains(&t) {
                    1.0
                } else {
                    0.0
                };
                // exact step of di/dt = (v − i)/τ over h at the midpoint's input
                let i_next = v + (i - v) * (-h / tau_s).exp();
                sum += 0.5 * (i + i_next) * h;
                i = i_next;
            }
            out.push(sum);
        }
        out
    }

    #[test]
    fn the_rule_matches_the_sampled_actuator_at_dc_and_at_nyquist() {
        for (tau, d) in [
            (0.000625, 0.0),
            (0.000625, 0.0003),
            (0.003, 0.0),
            (0.0001, 0.0007),
        ] {
            let sigma = 0.001;
            let lam = equivalent_dead_time_s(tau, sigma, d);
            let h = pulse_response(tau, sigma, d, 60);
            let dc: f64 = h.iter().sum();
            let nyquist: f64 = h
                .iter()
                .enumerate()
                .map(|(n, x)| if n % 2 == 0 { *x } else { -x })
                .sum();
            // the two-tap model (1 − δ) + δ z⁻¹: DC σ, Nyquist σ(1 − 2δ)
            assert!((dc - sigma).abs() < 1e-8, "{dc}");
            assert!(
                (nyquist - sigma * (1.0 - 2.0 * lam / sigma)).abs() < 1e-8,
                "{tau} {d}: {nyquist} {lam}"
            );
        }
        // Table 2's motor: τ = 1 mH / 1.6 Ω = 0.625 ms, σ = 1 ms: τ tanh(σ/2τ).
        let lam = equivalent_dead_time_s(0.000625, 0.001, 0.0);
        assert!((lam - 0.000625 * (0.8f64).tanh()).abs() < 1e-15, "{lam}");
        // Below σ/2 for any lag alone; a delay alone is itself; capped at σ.
        assert!(equivalent_dead_time_s(1.0, 0.001, 0.0) < 0.0005);
        assert_eq!(equivalent_dead_time_s(0.0, 0.001, 0.0004), 0.0004);
        assert!(equivalent_dead_time_s(0.01, 0.001, 0.001) <= 0.001);
    }

    #[test]
    fn a_known_lag_reaches_both_laws_and_the_design() {
        let mut p = ControllerParams::default();
        p.know_lag(0.0005);
        assert_eq!(
            (p.actuation_delay_s, p.rtomndr_lag_s, p.lq_design),
            (0.0005, 0.0005, LqDesign::DelayAugmented)
        );
        p.know_lag(0.0);
        assert_eq!(p.lq_design, LqDesign::Paper);
        assert!(p.validate().is_ok());
    }
}
