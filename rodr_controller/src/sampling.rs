//! The sample index of a stamp, shared by the node's lockstep loop, the offline runner's t_k = k·σ
//! and `rodr-bag replay`: k = round(stamp / σ) in integer nanoseconds (DESIGN.md: never
//! sec + nanosec·1e-9), so all three compute bit-identical sample times.

/// σ in whole nanoseconds (at least 1).
pub fn sigma_ns(sigma_s: f64) -> i64 {
    ((sigma_s * 1e9).round() as i64).max(1)
}

/// k = round(stamp / σ).
pub fn sample_index(stamp_ns: i64, sigma_ns: i64) -> i64 {
    (stamp_ns + sigma_ns / 2).div_euclid(sigma_ns)
}

/// t_k = k·σ, the time the controller is stepped at.
pub fn sample_time_s(k: i64, sigma_s: f64) -> f64 {
    k as f64 * sigma_s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_round_to_the_nearest_sample() {
        assert_eq!(sigma_ns(0.001), 1_000_000);
        assert_eq!(sample_index(0, 1_000_000), 0);
        assert_eq!(sample_index(1_000_000, 1_000_000), 1);
        assert_eq!(sample_index(1_499_999, 1_000_000), 1);
        assert_eq!(sample_index(1_500_000, 1_000_000), 2);
        assert_eq!(sample_index(39_999_000_001, 1_000_000), 39_999);
        assert_eq!(sample_index(-1_000_000, 1_000_000), -1);
        assert_eq!(sample_time_s(40, 0.001), 40.0 * 0.001);
    }
}
