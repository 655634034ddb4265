//! A node's parameter table: every parameter once, with its default, unit, whether it may change
//! while the node runs, and what it means (ros2_control's generate_parameter_library idea). The
//! declared list, the fixed-after-start rule, the PARAMETERS section of `--help` and the tables
//! of `docs/PARAMETERS.md` all come from it.

use crate::ParamValue;

/// One parameter of a node.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// The ROS parameter name.
    pub name: String,
    /// Its default (and so its type).
    pub default: ParamValue,
    /// Its unit (`s`, `V`, `rad`, ...; empty for none).
    pub unit: &'static str,
    /// Fixed once the node runs: the parameter service refuses a change.
    pub fixed: bool,
    /// What it means, in one sentence or two.
    pub doc: &'static str,
}

/// A node's parameters, in the order `ros2 param list` shows them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamTable {
    specs: Vec<ParamSpec>,
}

impl ParamTable {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a parameter that is fixed after start.
    pub fn fixed(
        self,
        name: &str,
        default: ParamValue,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        self.with(name, default, unit, true, doc)
    }

    /// Adds a parameter that may change while the node runs.
    pub fn dynamic(
        self,
        name: &str,
        default: ParamValue,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        self.with(name, default, unit, false, doc)
    }

    fn with(
        mut self,
        name: &str,
        default: ParamValue,
        unit: &'static str,
        fixed: bool,
        doc: &'static str,
    ) -> Self {
        self.specs.push(ParamSpec {
            name: name.to_owned(),
            default,
            unit,
            fixed,
            doc,
        });
        self
    }

    /// Adds every parameter of `other` (a group several nodes declare).
    pub fn extend(mut self, other: ParamTable) -> Self {
        self.specs.extend(other.specs);
        self
    }

    /// The parameters.
    pub fn specs(&self) -> &[ParamSpec] {
        &self.specs
    }

    /// The declared parameters with their defaults.
    pub fn declared(&self) -> Vec<(String, ParamValue)> {
        self.specs
            .iter()
            .map(|s| (s.name.clone(), s.default.clone()))
            .collect()
    }

    /// The parameter `name`, if the node has it.
    pub fn get(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// Whether `name` is fixed after start (an unknown name is not).
    pub fn is_fixed(&self, name: &str) -> bool {
        self.get(name).is_some_and(|s| s.fixed)
    }

    /// The PARAMETERS section of `--help`: a line per parameter (name, type, default, unit),
    /// its meaning indented below.
    pub fn help(&self) -> String {
        let mut out = String::from(
            "PARAMETERS (ros2 param list/get/set; * = fixed after start; full table: docs/PARAMETERS.md)\n",
        );
        for s in &self.specs {
            let unit = if s.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", s.unit)
            };
            out.push_str(&format!(
                "  {}{} {}  {}{}\n",
                s.name,
                if s.fixed { "*" } else { "" },
                s.default.type_name(),
                s.default,
                unit
            ));
            for line in wrap(s.doc, 90) {
                out.push_str(&format!("      {line}\n"));
            }
        }
        out
    }

    /// The Markdown table of `docs/PARAMETERS.md` for `node`.
    pub fn markdown(&self, node: &str) -> String {
        let mut out = format!(
            "\n## `{node}`\n\n| parameter | type | default | unit | at run time | meaning |\n\
             |---|---|---|---|---|---|\n"
        );
        for s in &self.specs {
            let when = if s.fixed {
                "fixed after start"
            } else {
                "settable"
            };
            out.push_str(&format!(
                "| `{}` | {} | `{}` | {} | {when} | {} |\n",
                s.name,
                s.default.type_name(),
                s.default.to_string().replace('|', "\\|"),
                s.unit,
                s.doc.replace('|', "\\|")
            ));
        }
        out
    }
}

/// `text` in lines of at most `width` characters, broken at spaces.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn table() -> ParamTable {
        ParamTable::new()
            .fixed("sigma_s", ParamValue::Double(0.001), "s", "the sampling period σ")
            .dynamic(
                "limit_v",
                ParamValue::Double(40.0),
                "V",
                "the clip | a long sentence that must be wrapped somewhere before the ninetieth character of its line",
            )
    }

    #[test]
    fn one_table_gives_the_declared_list_the_fixed_rule_help_and_docs() {
        let t = table();
        assert_eq!(
            t.declared(),
            vec![
                ("sigma_s".to_string(), ParamValue::Double(0.001)),
                ("limit_v".to_string(), ParamValue::Double(40.0)),
            ]
        );
        assert!(t.is_fixed("sigma_s"));
        assert!(!t.is_fixed("limit_v"));
        assert!(!t.is_fixed("unknown"));
        let help = t.help();
        assert!(
            help.contains("  sigma_s* double  0.001 s\n      the sampling period σ\n"),
            "{help}"
        );
        assert!(help.lines().all(|l| l.chars().count() <= 100), "{help}");
        let md = t.markdown("node");
        assert!(
            md.contains(
                "| `sigma_s` | double | `0.001` | s | fixed after start | the sampling period σ |"
            ),
            "{md}"
        );
        assert!(md.contains("the clip \\| a long"), "{md}");
    }

    #[test]
    fn wrapping_keeps_every_word() {
        let text = "a bb ccc dddd eeeee";
        let lines = wrap(text, 6);
        assert!(lines.iter().all(|l| l.chars().count() <= 6), "{lines:?}");
        assert_eq!(lines.join(" "), text);
    }
}
