//! The controller parameters that fit the measured driver, as a ROS 2 params file for
//! `launch_scripts/hardware.sh --params-file`: every controller parameter of the file the check
//! was given, with those the measurements choose replaced and a comment on each saying which
//! measurement chose it. The nominal motor fields are kept (the law's nominal model is
//! deliberately the motors' data sheet), each with what the excitation said of it.

use std::collections::BTreeMap;

use rodr_params::ParamValue;

use crate::contract::Mode;
use crate::excited::{Excited, ON_ARRIVAL_MAX_S};
use crate::stats::Spread;
use crate::{Received, Verdict};

/// One parameter the check sets, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    pub name: String,
    pub value: ParamValue,
    pub why: String,
}

fn choice(name: &str, value: ParamValue, why: String) -> Choice {
    Choice {
        name: name.to_owned(),
        value,
        why,
    }
}

fn ms(x: f64) -> String {
    format!("{:.3} ms", x * 1e3)
}

/// A delay rounded to 10 µs, within [0, σ].
fn rounded_delay(d: f64, sigma_s: f64) -> f64 {
    ((d * 1e5).round() / 1e5).clamp(0.0, sigma_s)
}

/// `actuation_delay_s` and `lq.design` for the measured contract (README's table); nothing
/// when the joints disagree or the contract is unclear (the given values are kept).
pub fn contract_choices(e: &Excited, sigma_s: f64) -> Vec<Choice> {
    let [Some(a), Some(b)] = &e.joints else {
        return Vec::new();
    };
    if a.mode != b.mode || a.mode == Mode::Unclear {
        return Vec::new();
    }
    let p50 = |r: &crate::contract::JointResponse| r.delays.map_or(r.delay_s, |d| d.p50);
    let (d1, d2) = (p50(a), p50(b));
    let measured = format!(
        "measured {}: delay p50 {} (joint 1), {} (joint 2)",
        a.mode.name(),
        ms(d1),
        ms(d2)
    );
    let d = rounded_delay(d1.max(d2), sigma_s);
    let (delay, design, why) = match a.mode {
        Mode::NextTick => (sigma_s, "delay_augmented", measured),
        Mode::FixedDelay => (d, "delay_augmented", measured),
        Mode::OnArrival if d1.max(d2) <= ON_ARRIVAL_MAX_S => (0.0, "paper", format!(
            "{measured}: within {} the paper's law needs",
            ms(ON_ARRIVAL_MAX_S)
        )),
        _ => (d, "delay_augmented", format!(
            "{measured}: beyond {}, so the law is told the typical delay (a fixed_delay driver would do better)",
            ms(ON_ARRIVAL_MAX_S)
        )),
    };
    vec![
        choice("actuation_delay_s", ParamValue::Double(delay), why.clone()),
        choice("lq.design", ParamValue::String(design.to_owned()), why),
    ]
}

/// `qos.reliability`: best effort when every publisher found offers best effort.
pub fn qos_choice(publishers: usize, best_effort: usize) -> Option<Choice> {
    (publishers > 0).then(|| {
        let (v, why) = if best_effort == publishers {
            ("best_effort", format!("all {publishers} /joint_states publishers offer best effort: a reliable reader would not match them"))
        } else {
            ("reliable", format!("{} of {publishers} /joint_states publishers offer reliable", publishers - best_effort))
        };
        choice("qos.reliability", ParamValue::String(v.to_owned()), why)
    })
}

/// `state_timeout_s`: three times the longest wait the controller saw for a new state (the
/// longest arrival gap plus the p99 stamp-to-arrival age), at least 10σ and at most 0.1 s (the
/// driver's watchdog: a longer timeout would outlive it).
pub fn timeout_choice(samples: &[Received], sigma_s: f64) -> Option<Choice> {
    let gaps: Vec<f64> = samples
        .windows(2)
        .map(|w| (w[1].arrival_ns - w[0].arrival_ns) as f64 * 1e-9)
        .collect();
    let ages: Vec<f64> = samples
        .iter()
        .map(|s| (s.arrival_ns - s.stamp_ns) as f64 * 1e-9)
        .collect();
    let (g, a) = (Spread::of(&gaps)?, Spread::of(&ages)?);
    let t = (3.0 * (g.max + a.p99.max(0.0))).clamp(10.0 * sigma_s, 0.1);
    Some(choice(
        "state_timeout_s",
        ParamValue::Double((t * 1e4).ceil() / 1e4),
        format!(
            "3 × (longest arrival gap {} + p99 stamp age {}), within [10σ, 0.1 s]",
            ms(g.max),
            ms(a.p99)
        ),
    ))
}

/// What the excitation said about each nominal field (kept, never replaced).
pub fn nominal_notes(e: &Excited) -> Vec<(String, String)> {
    let mut inertia = Vec::new();
    let mut speed = Vec::new();
    for f in &e.findings {
        let flagged = f.verdict != Verdict::Pass;
        let note = format!("{}: {}", if flagged { "FLAGGED" } else { "ok" }, f.detail);
        match f.check {
            "motor_inertia" => inertia.push(note),
            "motor_speed" => speed.push(note),
            _ => {}
        }
    }
    let mut out = Vec::new();
    if !inertia.is_empty() {
        out.push(("nominal.rotor_inertia".to_owned(), inertia.join("; ")));
    }
    if !speed.is_empty() {
        for f in ["back_emf", "resistance_ohm", "rotor_damping", "gear_ratio"] {
            out.push((format!("nominal.{f}"), speed.join("; ")));
        }
    }
    out
}

enum Node {
    Leaf(ParamValue, Option<String>),
    Map(BTreeMap<String, Node>),
}

fn insert(
    tree: &mut BTreeMap<String, Node>,
    path: &[&str],
    value: ParamValue,
    why: Option<String>,
) {
    match path {
        [] => {}
        [last] => {
            tree.insert((*last).to_owned(), Node::Leaf(value, why));
        }
        [first, rest @ ..] => {
            let entry = tree
                .entry((*first).to_owned())
                .or_insert_with(|| Node::Map(BTreeMap::new()));
            if let Node::Leaf(..) = entry {
                *entry = Node::Map(BTreeMap::new());
            }
            if let Node::Map(m) = entry {
                insert(m, rest, value, why);
            }
        }
    }
}

fn render_tree(tree: &BTreeMap<String, Node>, indent: usize, out: &mut String) {
    for (key, node) in tree {
        let pad = " ".repeat(indent);
        match node {
            Node::Leaf(v, why) => {
                if let Some(why) = why {
                    out.push_str(&format!("{pad}# {}\n", why.replace('\n', " ")));
                }
                out.push_str(&format!("{pad}{key}: {v}\n"));
            }
            Node::Map(m) => {
                out.push_str(&format!("{pad}{key}:\n"));
                render_tree(m, indent + 2, out);
            }
        }
    }
}

/// The params file: `values` (every controller parameter as given) with `choices` replacing
/// theirs, `notes` commenting others, under `rodr_controller: ros__parameters:`.
pub fn render(
    values: &BTreeMap<String, ParamValue>,
    choices: &[Choice],
    notes: &[(String, String)],
    header: &str,
) -> String {
    let mut tree = BTreeMap::new();
    for (name, value) in values {
        let note = notes
            .iter()
            .find(|n| &n.0 == name)
            .map(|n| format!("kept: {}", n.1));
        insert(
            &mut tree,
            &name.split('.').collect::<Vec<_>>(),
            value.clone(),
            note,
        );
    }
    for c in choices {
        let path: Vec<&str> = c.name.split('.').collect();
        insert(
            &mut tree,
            &path,
            c.value.clone(),
            Some(format!("rodr-driver-check: {}", c.why)),
        );
    }
    let mut out = String::new();
    for line in header.lines() {
        out.push_str(&format!("# {line}\n"));
    }
    out.push_str("rodr_controller:\n  ros__parameters:\n");
    render_tree(&tree, 4, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_nests_dotted_names_and_comments_what_was_chosen() {
        let mut values = BTreeMap::new();
        values.insert("sigma_s".to_owned(), ParamValue::Double(0.001));
        values.insert("lq.design".to_owned(), ParamValue::String("paper".into()));
        values.insert(
            "nominal.rotor_inertia".to_owned(),
            ParamValue::DoubleArray(vec![2e-4, 2e-4]),
        );
        let choices = [choice(
            "lq.design",
            ParamValue::String("delay_augmented".into()),
            "measured fixed_delay".into(),
        )];
        let notes = [("nominal.rotor_inertia".to_owned(), "ok: within".to_owned())];
        let text = render(&values, &choices, &notes, "written by a test");
        assert!(
            text.starts_with("# written by a test\nrodr_controller:\n  ros__parameters:\n"),
            "{text}"
        );
        assert!(text.contains("    lq:\n      # rodr-driver-check: measured fixed_delay\n      design: \"delay_augmented\"\n"), "{text}");
        assert!(
            text.contains("      # kept: ok: within\n      rotor_inertia: [0.0002, 0.0002]\n"),
            "{text}"
        );
        assert!(text.contains("    sigma_s: 0.001\n"), "{text}");
        let parsed: Result<serde_yaml::Value, _> = serde_yaml::from_str(&text);
        assert!(parsed.is_ok(), "{text}");
        assert_eq!(rounded_delay(0.000_614_9, 0.001), 0.000_61);
        assert_eq!(rounded_delay(0.0011, 0.001), 0.001);
    }

    #[test]
    fn the_state_timeout_follows_the_longest_wait_within_its_bounds() {
        let samples: Vec<Received> = (0..100)
            .map(|k| Received {
                stamp_ns: k * 1_000_000,
                arrival_ns: k * 1_000_000 + 200_000 + if k == 50 { 4_000_000 } else { 0 },
                name: vec![],
                position: vec![],
                velocity: vec![],
            })
            .collect();
        let c = timeout_choice(&samples, 0.001);
        // Longest gap 5 ms (the late sample), p99 age 0.2 ms (one late of 100): 3 × 5.2 ms.
        assert_eq!(c.map(|c| c.value), Some(ParamValue::Double(0.0156)));
        assert!(qos_choice(0, 0).is_none());
        assert_eq!(
            qos_choice(2, 2).map(|c| c.value),
            Some(ParamValue::String("best_effort".into()))
        );
        assert_eq!(
            qos_choice(2, 1).map(|c| c.value),
            Some(ParamValue::String("reliable".into()))
        );
    }
}
