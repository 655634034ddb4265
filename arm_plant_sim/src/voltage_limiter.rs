//! The voltage limiter of Assumption 3 (eq. 20): every command to a motor passes through it.
//!
//! A wrapper in the spirit of openrr's safety limits: whatever produced the command, what reaches
//! the motor is finite and within ±limit. A non-finite command becomes 0 V.

use nalgebra::Vector2;

/// Clips each motor voltage to ±`limit_v`; NaN or infinite entries become 0 V.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageLimiter {
    limit_v: f64,
}

/// What the limiter did to one command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Limited {
    /// Entries that were clipped to the limit.
    pub saturated: [bool; 2],
    /// Entries that were not finite and were replaced by 0 V.
    pub non_finite: [bool; 2],
}

impl VoltageLimiter {
    /// A limiter at ±`limit_v` (must be finite and positive; checked by the owners' parameter validation).
    pub fn new(limit_v: f64) -> Self {
        Self {
            limit_v: if limit_v.is_finite() && limit_v > 0.0 {
                limit_v
            } else {
                0.0
            },
        }
    }

    /// The limit, V.
    pub fn limit_v(&self) -> f64 {
        self.limit_v
    }

    /// Applies the limit.
    pub fn apply(&self, command_v: &Vector2<f64>) -> (Vector2<f64>, Limited) {
        let mut out = Vector2::zeros();
        let mut info = Limited::default();
        for i in 0..2 {
            let v = command_v[i];
            if !v.is_finite() {
                info.non_finite[i] = true;
                out[i] = 0.0;
            } else if v > self.limit_v {
                info.saturated[i] = true;
                out[i] = self.limit_v;
            } else if v < -self.limit_v {
                info.saturated[i] = true;
                out[i] = -self.limit_v;
            } else {
                out[i] = v;
            }
        }
        (out, info)
    }
}
