//! The external disturbance ξ of eq. (6) and section 6: per motor, uniform in [−A, A], a new value every
//! `hold_s`, applied at the motor terminals (the motor sees V − ξ).
//!
//! The values come from ChaCha8 (rand_chacha), seeded with `seed`: the same sequence on every platform.

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Disturbance parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceParams {
    /// A, V; 0 turns the disturbance off.
    pub amplitude_v: f64,
    /// Time each value is held, s.
    pub hold_s: f64,
    /// PRNG seed.
    pub seed: u64,
}

impl Default for DisturbanceParams {
    fn default() -> Self {
        Self {
            amplitude_v: 4.0,
            hold_s: 2.0,
            seed: 0,
        }
    }
}

/// A piecewise-constant random disturbance, generated lazily in time order.
#[derive(Debug, Clone)]
pub struct Disturbance {
    params: DisturbanceParams,
    rng: ChaCha8Rng,
    /// Index of the hold interval whose value is in `value`.
    index: u64,
    value: Vector2<f64>,
}

impl Disturbance {
    /// A disturbance; its first value (interval 0) is drawn now.
    pub fn new(params: DisturbanceParams) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let value = Self::draw(&mut rng, params.amplitude_v);
        Self {
            params,
            rng,
            index: 0,
            value,
        }
    }

    fn draw(rng: &mut ChaCha8Rng, amplitude_v: f64) -> Vector2<f64> {
        let a: f64 = rng.gen_range(-1.0..=1.0);
        let b: f64 = rng.gen_range(-1.0..=1.0);
        Vector2::new(a * amplitude_v, b * amplitude_v)
    }

    /// ξ for the hold interval with index `interval` (non-decreasing between calls).
    pub fn value_in_interval(&mut self, interval: u64) -> Vector2<f64> {
        if self.params.amplitude_v == 0.0 {
            return Vector2::zeros();
        }
        while self.index < interval {
            self.value = Self::draw(&mut self.rng, self.params.amplitude_v);
            self.index += 1;
        }
        self.value
    }

    /// Hold-interval index of a time t_s, with the tiny tolerance that makes t = j·hold land in interval j.
    pub fn interval_of(&self, t_s: f64) -> u64 {
        if t_s <= 0.0 || self.params.hold_s <= 0.0 {
            return 0;
        }
        // ≥ 0 here, so the cast's truncation is the floor (without a libm call per substep).
        (t_s / self.params.hold_s + 1e-9) as u64
    }

    /// ξ at time t_s.
    pub fn at(&mut self, t_s: f64) -> Vector2<f64> {
        let j = self.interval_of(t_s);
        self.value_in_interval(j)
    }
}
