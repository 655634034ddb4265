//! The joint names: the controller matches `/joint_states` by name (`joint_names`), so every one
//! of its joints must be in the message exactly once; extra joints are ignored, and the order is
//! free (but worth knowing: a driver whose order differs from `joint_names` is fine only because
//! of the match by name).

use crate::{Finding, Verdict};

/// The check of a message's `name` against the controller's `joint_names`.
pub fn check(joint_names: &[String], name: &[String]) -> Finding {
    let missing: Vec<&String> = joint_names.iter().filter(|j| !name.contains(j)).collect();
    let twice: Vec<&String> = joint_names
        .iter()
        .filter(|j| name.iter().filter(|n| n == j).count() > 1)
        .collect();
    if !missing.is_empty() || !twice.is_empty() {
        return Finding::new(
            "joint_names",
            Verdict::Fail,
            format!(
                "the driver sends {name:?}; joint_names {joint_names:?}: missing {missing:?}, \
                 twice {twice:?} (set joint_names to the driver's names, in motor order)"
            ),
        );
    }
    let extra: Vec<&String> = name.iter().filter(|n| !joint_names.contains(n)).collect();
    let in_order: Vec<&String> = name.iter().filter(|n| joint_names.contains(n)).collect();
    let same_order = in_order.iter().copied().eq(joint_names.iter());
    let detail = format!(
        "the driver sends {name:?}: every joint of joint_names once{}{}",
        if extra.is_empty() {
            String::new()
        } else {
            format!("; extra joints {extra:?} are ignored")
        },
        if same_order {
            String::new()
        } else {
            "; in another order than joint_names (matched by name)".to_owned()
        }
    );
    Finding::new("joint_names", Verdict::Pass, detail)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn missing_twice_extra_and_order() {
        let want = v(&["joint1", "joint2"]);
        assert_eq!(
            check(&want, &v(&["joint1", "joint2"])).verdict,
            Verdict::Pass
        );
        let f = check(&want, &v(&["joint2", "gripper", "joint1"]));
        assert_eq!(f.verdict, Verdict::Pass);
        assert!(
            f.detail.contains("gripper") && f.detail.contains("another order"),
            "{}",
            f.detail
        );
        let f = check(&want, &v(&["shoulder", "elbow"]));
        assert_eq!(f.verdict, Verdict::Fail);
        assert!(
            f.detail.contains("missing [\"joint1\", \"joint2\"]"),
            "{}",
            f.detail
        );
        assert_eq!(
            check(&want, &v(&["joint1", "joint1", "joint2"])).verdict,
            Verdict::Fail
        );
    }
}
