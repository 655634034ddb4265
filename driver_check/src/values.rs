//! Positions and velocities: finite and present for every joint of `joint_names`, and the
//! velocity the driver reports against the derivative of the position it reports. The law's
//! error E_k (eq. 16) holds both, in rad and rad/s: a velocity in deg/s, with the wrong sign or
//! from the other joint feeds the LQ term and the time-delay estimate a motion that is not there.

use crate::{Finding, Received, Verdict};

/// Below this RMS speed of the position's derivative a joint is at rest: its velocity cannot be
/// checked from listening (the excitation does), rad/s.
const AT_REST_RADPS: f64 = 0.01;
/// The check of a joint at rest while listening (its velocity unchecked; the excitation's probes
/// check it).
pub const AT_REST: &str = "velocity_at_rest";
/// The fitted velocity scale must lie within this factor of 1.
const SCALE_TOLERANCE: f64 = 1.25;

/// The value checks: one finding for finiteness, one per joint for its velocity.
pub fn check(samples: &[Received], joint_names: &[String]) -> Vec<Finding> {
    let mut series: Vec<Vec<(i64, f64, f64)>> = vec![Vec::new(); joint_names.len()];
    let mut unusable = 0usize;
    for s in samples {
        let mut row = Vec::with_capacity(joint_names.len());
        for j in joint_names {
            let i = s.name.iter().position(|n| n == j);
            match i.and_then(|i| Some((*s.position.get(i)?, *s.velocity.get(i)?))) {
                Some((q, v)) if q.is_finite() && v.is_finite() => row.push((s.stamp_ns, q, v)),
                _ => break,
            }
        }
        if row.len() == joint_names.len() {
            for (j, r) in row.into_iter().enumerate() {
                series[j].push(r);
            }
        } else {
            unusable += 1;
        }
    }
    let mut out = vec![Finding::new(
        "values",
        if unusable > 0 {
            Verdict::Fail
        } else {
            Verdict::Pass
        },
        format!(
            "{unusable} of {} joint states with a missing or non-finite position or velocity",
            samples.len()
        ),
    )];
    let derivatives: Vec<Vec<(f64, f64)>> = series.iter().map(|s| derivative_pairs(s)).collect();
    for j in 0..joint_names.len() {
        out.push(velocity(joint_names, j, &derivatives));
    }
    out
}

/// (d/dt of the position by central differences over the stamps, the reported velocity) at each
/// inner sample.
fn derivative_pairs(s: &[(i64, f64, f64)]) -> Vec<(f64, f64)> {
    s.windows(3)
        .filter_map(|w| {
            let dt = (w[2].0 - w[0].0) as f64 * 1e-9;
            (dt > 0.0).then(|| ((w[2].1 - w[0].1) / dt, w[1].2))
        })
        .collect()
}

/// The least-squares scale a in v ≈ a·dq/dt, and the RMS of dq/dt.
fn fit(pairs: &[(f64, f64)]) -> Option<(f64, f64)> {
    let dd: f64 = pairs.iter().map(|(d, _)| d * d).sum();
    if pairs.is_empty() || dd == 0.0 {
        return None;
    }
    let dv: f64 = pairs.iter().map(|(d, v)| d * v).sum();
    Some((dv / dd, (dd / pairs.len() as f64).sqrt()))
}

/// The residual of v ≈ dq/dt, relative to |v|.
fn misfit(v: &[f64], d: &[f64]) -> f64 {
    let r: f64 = v.iter().zip(d).map(|(v, d)| (v - d).powi(2)).sum();
    let n: f64 = v.iter().map(|v| v * v).sum::<f64>().max(1e-300);
    (r / n).sqrt()
}

/// Joint `j`'s velocity against its position's derivative (and the other joints').
fn velocity(names: &[String], j: usize, derivatives: &[Vec<(f64, f64)>]) -> Finding {
    let check = "velocity";
    let name = &names[j];
    if derivatives[j].is_empty() {
        return Finding::new(
            check,
            Verdict::Warn,
            format!("{name}: too few samples to check the velocity"),
        );
    }
    let (a, rms) = fit(&derivatives[j]).unwrap_or((0.0, 0.0));
    if rms < AT_REST_RADPS {
        return Finding::new(
            AT_REST,
            Verdict::Warn,
            format!(
                "{name}: at rest (|dq/dt| RMS {rms:.2e} rad/s): velocity unchecked while listening"
            ),
        );
    }
    let v: Vec<f64> = derivatives[j].iter().map(|p| p.1).collect();
    let own: Vec<f64> = derivatives[j].iter().map(|p| p.0).collect();
    let figure = format!("{name}: velocity ≈ {a:.3} × d(position)/dt (|dq/dt| RMS {rms:.3} rad/s)");
    for (other, d) in derivatives.iter().enumerate() {
        let d: Vec<f64> = d.iter().map(|p| p.0).collect();
        if other != j && d.len() == v.len() && misfit(&v, &d) < 0.5 * misfit(&v, &own) {
            return Finding::new(
                check,
                Verdict::Fail,
                format!(
                    "{figure}: it follows {}'s position instead of its own",
                    names[other]
                ),
            );
        }
    }
    match scale_fault(a) {
        None => Finding::new(check, Verdict::Pass, figure),
        Some(why) => Finding::new(check, Verdict::Fail, format!("{figure}: {why}")),
    }
}

/// What a reported velocity `a` × the position's derivative says is wrong, if anything (a
/// scale within [`SCALE_TOLERANCE`] of 1 is right). The listening check and the excitation's
/// probes read their scales with it.
pub fn scale_fault(a: f64) -> Option<&'static str> {
    const DEG: f64 = 180.0 / std::f64::consts::PI;
    if (1.0 / SCALE_TOLERANCE..=SCALE_TOLERANCE).contains(&a) {
        None
    } else if (a.abs() - 1.0).abs() < SCALE_TOLERANCE - 1.0 && a < 0.0 {
        Some("the sign is flipped")
    } else if (a / DEG - 1.0).abs() < 0.2 {
        Some("the velocity is in deg/s (the position in rad)")
    } else if (a * DEG - 1.0).abs() < 0.2 {
        Some("the position is in degrees or the velocity in rad per 57 s")
    } else {
        Some("the velocity is not the position's derivative")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2 s at 1 kHz of q_i = 0.5 sin(2π 0.5 t + i), the velocity as `vel` makes it.
    fn run(vel: impl Fn(usize, f64) -> [f64; 2]) -> Vec<Received> {
        (0..2000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let w = std::f64::consts::TAU * 0.5;
                let q = [0.5 * (w * t).sin(), 0.5 * (w * t + 1.0).sin()];
                Received {
                    stamp_ns: k as i64 * 1_000_000,
                    arrival_ns: k as i64 * 1_000_000 + 200_000,
                    name: vec!["joint1".into(), "joint2".into()],
                    position: q.to_vec(),
                    velocity: vel(k, t).to_vec(),
                }
            })
            .collect()
    }

    fn true_v(t: f64) -> [f64; 2] {
        let w = std::f64::consts::TAU * 0.5;
        [0.5 * w * (w * t).cos(), 0.5 * w * (w * t + 1.0).cos()]
    }

    fn names() -> Vec<String> {
        vec!["joint1".into(), "joint2".into()]
    }

    fn joint1(f: &[Finding]) -> &Finding {
        &f[1]
    }

    #[test]
    fn a_correct_velocity_passes_and_each_fault_is_named() {
        let f = check(&run(|_, t| true_v(t)), &names());
        assert!(f.iter().all(|f| f.verdict == Verdict::Pass), "{f:?}");
        let f = check(&run(|_, t| true_v(t).map(f64::to_degrees)), &names());
        assert_eq!(joint1(&f).verdict, Verdict::Fail);
        assert!(joint1(&f).detail.contains("deg/s"), "{}", joint1(&f).detail);
        let f = check(&run(|_, t| true_v(t).map(|v| -v)), &names());
        assert!(joint1(&f).detail.contains("sign"), "{}", joint1(&f).detail);
        let f = check(&run(|_, t| [true_v(t)[1], true_v(t)[0]]), &names());
        assert!(
            joint1(&f).detail.contains("joint2's position"),
            "{}",
            joint1(&f).detail
        );
        let f = check(
            &run(|k, t| if k == 7 { [f64::NAN, 0.0] } else { true_v(t) }),
            &names(),
        );
        assert_eq!(f[0].verdict, Verdict::Fail, "{}", f[0].detail);
        assert!(f[0].detail.starts_with("1 of 2000"), "{}", f[0].detail);
    }

    #[test]
    fn a_joint_at_rest_is_a_warning_not_a_pass() {
        let mut s = run(|_, t| true_v(t));
        for r in &mut s {
            r.position[0] = 0.3;
            r.velocity[0] = 0.0;
        }
        let f = check(&s, &names());
        assert_eq!(joint1(&f).verdict, Verdict::Warn, "{}", joint1(&f).detail);
        assert_eq!(joint1(&f).check, AT_REST);
        assert!(
            joint1(&f).detail.contains("at rest"),
            "{}",
            joint1(&f).detail
        );
        assert_eq!(f[2].verdict, Verdict::Pass, "{}", f[2].detail);
    }
}
