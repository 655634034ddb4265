//! `builtin_interfaces/msg/Time`.

use serde::{Deserialize, Serialize};

const NS_PER_S: i64 = 1_000_000_000;

/// `builtin_interfaces/msg/Time`: seconds plus nanoseconds in `[0, 1e9)`.
///
/// A negative instant is written with a negative `sec` and a non-negative `nanosec`
/// (floor semantics), as ROS 2 does: -1 ns is `{sec: -1, nanosec: 999_999_999}`.
/// The derived ordering is chronological for normalized values.
#[derive(
    Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash,
)]
pub struct Time {
    /// Seconds, valid over all `i32` values.
    pub sec: i32,
    /// Nanoseconds, valid in `[0, 1e9)`.
    pub nanosec: u32,
}

impl Time {
    /// Time zero (the epoch, or the start of a simulation).
    pub const ZERO: Time = Time { sec: 0, nanosec: 0 };
    /// The latest representable time.
    pub const MAX: Time = Time {
        sec: i32::MAX,
        nanosec: 999_999_999,
    };
    /// The earliest representable time.
    pub const MIN: Time = Time {
        sec: i32::MIN,
        nanosec: 0,
    };

    /// A time from its two fields (not normalized).
    pub const fn new(sec: i32, nanosec: u32) -> Time {
        Time { sec, nanosec }
    }

    /// `ns` nanoseconds, with floor semantics for negatives; `None` if the seconds leave `i32`.
    pub fn checked_from_nanos(ns: i64) -> Option<Time> {
        let sec = i32::try_from(ns.div_euclid(NS_PER_S)).ok()?;
        // rem_euclid is in [0, 1e9), so it fits u32.
        let nanosec = ns.rem_euclid(NS_PER_S) as u32;
        Some(Time { sec, nanosec })
    }

    /// `ns` nanoseconds, with floor semantics for negatives (`-1` gives `{-1, 999_999_999}`).
    /// Saturates to [`Time::MIN`] / [`Time::MAX`] outside the `i32` seconds range (years 1901..2038).
    pub fn from_nanos(ns: i64) -> Time {
        Self::checked_from_nanos(ns).unwrap_or(if ns < 0 { Time::MIN } else { Time::MAX })
    }

    /// Total nanoseconds: `sec * 1e9 + nanosec` (exact; cannot overflow `i64`).
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * NS_PER_S + i64::from(self.nanosec)
    }

    /// Seconds as `f64`, rounded to the nearest nanosecond. NaN gives zero; infinities and
    /// out-of-range values saturate.
    pub fn from_sec_f64(s: f64) -> Time {
        // `as` saturates and maps NaN to 0.
        Self::from_nanos((s * 1e9).round() as i64)
    }

    /// Seconds as `f64` (`sec + nanosec·1e-9`). For display and statistics only: DESIGN.md's
    /// lockstep mode derives sample times as `k·σ` from [`Time::as_nanos`], never from this.
    pub fn as_sec_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}
