//! The ROS 2 command line as `ros2 run` and launch files pass it (rcl's `--ros-args` syntax).
//!
//! ros2-client parses none of it (see `notes/ros2-client.md`), so the nodes do it here:
//! everything after `--ros-args` up to an optional `--` (several sections are allowed):
//!
//! | flag | form | effect |
//! |---|---|---|
//! | `-p`, `--param` | `[node:]name:=value` | parameter override, value YAML-typed |
//! | `--params-file` | `FILE` | `node: ros__parameters: {...}` YAML, nested keys flattened with `.` |
//! | `-r`, `--remap` | `[node:]from:=to`, `__node:=name`, `__ns:=/ns` | topic remap, node name, namespace |
//! | `--log-level` | `LEVEL` or `logger:=LEVEL` | stored (`debug`, `info`, `warn`, `error`, `fatal`, `unset`) |
//! | `-e`, `--enclave` | `VALUE` | stored |
//! | `--enable-`/`--disable-rosout-logs`, `...-stdout-logs` | | stored |
//! | `--enable-`/`--disable-external-lib-logs`, `--log-config-file F`, `--log-file-name N` | | accepted, ignored |
//!
//! Anything else inside a section is an error. Arguments outside the sections end up in
//! [`RosArgs::rest`], in order.
//!
//! **Values** are typed as YAML scalars (YAML 1.2 core schema): `1.5` and `.inf` double, `3`
//! integer, `true`/`false` bool, `[1.0, 2.0]` an array, quoted text a string, anything else a
//! string (also `null` and `~` after `-p x:=`, as rcl). An array of integers and doubles mixed is a double array; `[]` is an empty double
//! array, which [`ParamValue::coerce_to`] turns into any declared array type. Unlike rcl (YAML 1.1),
//! `yes`/`no`/`on`/`off` parse as strings; [`ParamValue::coerce_to`] accepts them for a declared
//! bool. A shell removes quotes, so `-p 'x:=[1.0, 2.0]'` and `-p x:="[1.0, 2.0]"` typed in a shell
//! both give a double array; a token that still holds the quotes (`x:="[1.0, 2.0]"` from a launch
//! file) gives the string `[1.0, 2.0]`, as YAML says.
//!
//! **Params files** (rcl's format): top-level keys are node names, `/ns/node`, nested maps of
//! namespaces (`/ns: node: ros__parameters:`), or wildcards (`/**`, `/**/node`, `/ns/*`; `*` is
//! one name token, `**` any number). A key without a leading `/` is taken as absolute, as rcl
//! does (`node` is `/node`). Order of application: for each file in command-line order, the
//! matching sections (wildcards or the node's name) in the order they appear in the file, a
//! later one overriding an earlier one (rclcpp merges them so); then the `-p` overrides in
//! command-line order. The node's name and namespace used for matching are the remapped ones
//! (`-r __node:=`, `-r __ns:=`), wherever they appear. Parameter names are tokens separated by
//! `.`; in a params file a token may hold `/` (rclcpp's
//! `qos_overrides./joint_states.subscription.reliability`, nested keys under `ros__parameters`),
//! after `-p` only after its first character (rcl's lexer).
//!
//! **Node-targeted rules** (`node:from:=to`, `node:name:=value`) apply when `node` is the
//! node's name: for `__node` the default name, for `__ns`, topic remaps and parameters the
//! remapped one (rclcpp remaps the name first, then the namespace with the new name). When
//! several rules match the same name, the first one wins (rcl).

use std::{
    collections::BTreeMap,
    fmt,
    path::{Path, PathBuf},
};

pub use rodr_params::ParamValue;
use ros2_client::ParameterValue;
use serde_yaml::Value;

/// The ros2-client value of `v` (what the parameter services send).
pub fn to_parameter_value(v: ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(b),
        ParamValue::Integer(i) => ParameterValue::Integer(i),
        ParamValue::Double(d) => ParameterValue::Double(d),
        ParamValue::String(s) => ParameterValue::String(s),
        ParamValue::BoolArray(v) => ParameterValue::BooleanArray(v),
        ParamValue::IntegerArray(v) => ParameterValue::IntegerArray(v),
        ParamValue::DoubleArray(v) => ParameterValue::DoubleArray(v),
        ParamValue::StringArray(v) => ParameterValue::StringArray(v),
    }
}

/// The value of a ros2-client parameter value; fails for `NotSet` and `ByteArray`, which rodr's
/// parameters never use.
pub fn from_parameter_value(v: ParameterValue) -> Result<ParamValue, String> {
    Ok(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(b),
        ParameterValue::Integer(i) => ParamValue::Integer(i),
        ParameterValue::Double(d) => ParamValue::Double(d),
        ParameterValue::String(s) => ParamValue::String(s),
        ParameterValue::BooleanArray(v) => ParamValue::BoolArray(v),
        ParameterValue::IntegerArray(v) => ParamValue::IntegerArray(v),
        ParameterValue::DoubleArray(v) => ParamValue::DoubleArray(v),
        ParameterValue::StringArray(v) => ParamValue::StringArray(v),
        ParameterValue::NotSet => return Err("a parameter cannot be unset".to_string()),
        ParameterValue::ByteArray(_) => {
            return Err("byte_array parameters are not supported".to_string())
        }
    })
}

/// Where a parameter value came from, for error messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ParamOrigin {
    /// A `-p`/`--param` rule.
    CommandLine,
    /// A `--params-file`.
    File(PathBuf),
}

impl fmt::Display for ParamOrigin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamOrigin::CommandLine => f.write_str("the command line (-p)"),
            ParamOrigin::File(p) => write!(f, "params file {}", p.display()),
        }
    }
}

/// Errors of [`parse`].
#[derive(Debug, thiserror::Error)]
pub enum RosArgsError {
    /// A token inside `--ros-args` that is no known flag.
    #[error(
        "unknown argument '{0}' inside --ros-args (known: -p/--param, -r/--remap, --params-file, \
         --log-level, -e/--enclave, --enable-/--disable-rosout-logs, --enable-/--disable-stdout-logs, \
         --enable-/--disable-external-lib-logs, --log-config-file, --log-file-name; end the ROS \
         arguments with --)"
    )]
    UnknownFlag(String),
    /// A flag at the end of the arguments, without its value.
    #[error("{0} needs a value after it")]
    MissingValue(String),
    /// A `-p`/`-r`/`--log-level` rule that does not have the expected shape.
    #[error("malformed {flag} argument '{arg}': {reason}")]
    MalformedRule {
        /// The flag.
        flag: String,
        /// Its value.
        arg: String,
        /// What is wrong.
        reason: String,
    },
    /// A `-p` value that is no parameter value.
    #[error("parameter '{name}': cannot use value '{value}': {reason}")]
    InvalidValue {
        /// The parameter.
        name: String,
        /// The text after `:=`.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// The default node name given by the program is not a valid ROS node name.
    #[error("invalid node name '{0}': use letters, digits and '_', not starting with a digit")]
    InvalidNodeName(String),
    /// The default namespace given by the program is not a valid absolute namespace.
    #[error("invalid namespace '{0}': use '/' or '/name/...' of valid name tokens")]
    InvalidNamespace(String),
    /// A params file that cannot be read.
    #[error("cannot read params file {}: {source}", path.display())]
    ParamsFileRead {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A params file that is not YAML.
    #[error("params file {} is not valid YAML: {source}", path.display())]
    ParamsFileYaml {
        /// The file.
        path: PathBuf,
        /// The YAML error.
        #[source]
        source: serde_yaml::Error,
    },
    /// A params file whose structure is not `node: ros__parameters: {...}`.
    #[error("params file {}: {reason}", path.display())]
    ParamsFileShape {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A value in a params file that is no parameter value.
    #[error("params file {}: parameter '{name}': {reason}", path.display())]
    ParamsFileValue {
        /// The file.
        path: PathBuf,
        /// The (flattened) parameter name.
        name: String,
        /// What is wrong.
        reason: String,
    },
}

/// The parsed ROS arguments.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// Parameter overrides after params files and `-p` (see the module doc for the order).
    pub params: BTreeMap<String, ParamValue>,
    /// Where each of `params` came from (the last source that set it).
    pub param_origins: BTreeMap<String, ParamOrigin>,
    /// Topic remaps `(from, to)` that apply to this node, in command-line order.
    pub remaps: Vec<(String, String)>,
    /// `__node:=` remap, if any.
    pub node_name: Option<String>,
    /// `__ns:=` remap, if any (absolute).
    pub namespace: Option<String>,
    /// `--log-level LEVEL` (lowercase), if any.
    pub log_level: Option<String>,
    /// `--log-level logger:=LEVEL` rules.
    pub logger_levels: Vec<(String, String)>,
    /// `-e`/`--enclave`, if any.
    pub enclave: Option<String>,
    /// `--enable-rosout-logs` (true) / `--disable-rosout-logs` (false).
    pub rosout_logs: Option<bool>,
    /// `--enable-stdout-logs` / `--disable-stdout-logs`.
    pub stdout_logs: Option<bool>,
    /// The params files, in command-line order.
    pub params_files: Vec<PathBuf>,
    /// Arguments outside `--ros-args` sections, in order.
    pub rest: Vec<String>,
    /// The node's default name, as given to [`parse`].
    pub default_node_name: String,
    /// The node's default namespace (`/` unless given to [`parse_ns`]).
    pub default_namespace: String,
}

impl RosArgs {
    /// The node's name: the `__node` remap or the default.
    pub fn effective_node_name(&self) -> &str {
        self.node_name.as_deref().unwrap_or(&self.default_node_name)
    }

    /// The node's namespace: the `__ns` remap or the default (`/`).
    pub fn effective_namespace(&self) -> &str {
        match (&self.namespace, self.default_namespace.as_str()) {
            (Some(ns), _) => ns,
            (None, "") => "/",
            (None, ns) => ns,
        }
    }

    /// Fully qualified node name, e.g. `/arm/rodr_controller`.
    pub fn fully_qualified_name(&self) -> String {
        join_ns(self.effective_namespace(), self.effective_node_name())
    }

    /// A parameter override, if given.
    pub fn param(&self, name: &str) -> Option<&ParamValue> {
        self.params.get(name)
    }

    /// The fully qualified topic name `name` resolves to: expanded against the node's namespace
    /// (`~` is the node's private namespace), then the first remap rule whose expanded `from`
    /// equals it is applied. E.g. `/joint_states` with `-r joint_states:=/arm/joint_states`
    /// gives `/arm/joint_states`.
    pub fn remap_topic(&self, name: &str) -> String {
        let (ns, node) = (self.effective_namespace(), self.effective_node_name());
        let expanded = expand_name(name, ns, node);
        self.remaps
            .iter()
            .find(|(from, _)| expand_name(from, ns, node) == expanded)
            .map(|(_, to)| expand_name(to, ns, node))
            .unwrap_or(expanded)
    }
}

fn join_ns(ns: &str, name: &str) -> String {
    if ns.ends_with('/') {
        format!("{ns}{name}")
    } else {
        format!("{ns}/{name}")
    }
}

/// Expands a topic name against namespace `ns` and node name `node` (rcl's rules, without
/// `{}` substitutions).
fn expand_name(name: &str, ns: &str, node: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else if name == "~" {
        join_ns(ns, node)
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{}/{rest}", join_ns(ns, node))
    } else {
        join_ns(ns, name)
    }
}

fn is_valid_node_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with(|c: char| c.is_ascii_digit())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn is_valid_namespace(s: &str) -> bool {
    s == "/"
        || (s.starts_with('/') && !s.ends_with('/') && s[1..].split('/').all(is_valid_node_name))
}

fn is_param_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '/'
}

/// A `-p` name: tokens of letters, digits, `_` and `/` (not first) separated by `.`.
fn is_valid_param_name(s: &str) -> bool {
    s.split('.')
        .all(|t| !t.starts_with('/') && !t.is_empty() && t.chars().all(is_param_char))
}

/// A params-file name (nested keys joined with `.`): tokens may also start with `/`.
fn is_valid_file_param_name(s: &str) -> bool {
    s.split('.')
        .all(|t| !t.is_empty() && t.chars().all(is_param_char))
}

fn is_valid_topic_name(s: &str) -> bool {
    let body = s
        .strip_prefix("~/")
        .or_else(|| s.strip_prefix('/'))
        .unwrap_or(s);
    s == "~"
        || (!body.is_empty()
            && !body.ends_with('/')
            && body.split('/').all(|t| {
                !t.is_empty()
                    && !t.starts_with(|c: char| c.is_ascii_digit())
                    && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            }))
}

/// A `[node:]lhs:=rhs` rule.
struct Rule {
    node: Option<String>,
    lhs: String,
    rhs: String,
}

fn split_rule(flag: &str, arg: &str) -> Result<Rule, RosArgsError> {
    let bad = |reason: &str| RosArgsError::MalformedRule {
        flag: flag.to_string(),
        arg: arg.to_string(),
        reason: reason.to_string(),
    };
    let (lhs, rhs) = arg
        .split_once(":=")
        .ok_or_else(|| bad("expected name:=value"))?;
    // A node prefix is the text before the first ':' unless that ':' starts "://".
    let (node, lhs) = match lhs.split_once(':') {
        Some((n, rest)) if !rest.starts_with("//") => {
            if !is_valid_node_name(n) {
                return Err(bad(&format!("'{n}' before ':' is not a valid node name")));
            }
            (Some(n.to_string()), rest)
        }
        _ => (None, lhs),
    };
    if lhs.is_empty() {
        return Err(bad("empty name before ':='"));
    }
    Ok(Rule {
        node,
        lhs: lhs.to_string(),
        rhs: rhs.to_string(),
    })
}

const LOG_LEVELS: [&str; 6] = ["unset", "debug", "info", "warn", "error", "fatal"];

fn log_level(flag: &str, arg: &str, level: &str) -> Result<String, RosArgsError> {
    let l = level.to_ascii_lowercase();
    if LOG_LEVELS.contains(&l.as_str()) {
        Ok(l)
    } else {
        Err(RosArgsError::MalformedRule {
            flag: flag.to_string(),
            arg: arg.to_string(),
            reason: format!(
                "unknown level '{level}' (use one of {})",
                LOG_LEVELS.join(", ")
            ),
        })
    }
}

/// A tool's command line split at its first `--ros-args`: the tool's own arguments (with the
/// program name) and everything from `--ros-args` on, which is ROS's, as rcl nodes take it.
pub fn split_at_ros_args(mut argv: Vec<String>) -> (Vec<String>, Vec<String>) {
    let ros = argv
        .iter()
        .position(|a| a == "--ros-args")
        .map(|i| argv.split_off(i))
        .unwrap_or_default();
    (argv, ros)
}

/// A tool's own node (the recorder, the player, the view): `user` (its `--ros-args ...`) after
/// `--ros-args --disable-rosout-logs` and `pre` (e.g. the player's remaps), parsed for node
/// `node_name`. A tool logs to stderr only: its `/rosout` would land in the bags it records.
pub fn tool_args(
    pre: &[String],
    user: &[String],
    node_name: &str,
) -> Result<RosArgs, RosArgsError> {
    let argv: Vec<String> = ["--ros-args", "--disable-rosout-logs"]
        .iter()
        .map(|s| s.to_string())
        .chain(pre.iter().cloned())
        .chain(user.iter().cloned())
        .collect();
    parse(&argv, node_name)
}

/// Parses the arguments after the program name (`std::env::args().skip(1)`); `node_name` is
/// the node's default name, its default namespace is `/`. See the module doc for the syntax
/// and the rules.
pub fn parse(args: &[String], node_name: &str) -> Result<RosArgs, RosArgsError> {
    parse_ns(args, node_name, "/")
}

/// [`parse`] for a node whose default namespace is `namespace` (absolute).
pub fn parse_ns(
    args: &[String],
    node_name: &str,
    namespace: &str,
) -> Result<RosArgs, RosArgsError> {
    if !is_valid_node_name(node_name) {
        return Err(RosArgsError::InvalidNodeName(node_name.to_string()));
    }
    if !is_valid_namespace(namespace) {
        return Err(RosArgsError::InvalidNamespace(namespace.to_string()));
    }
    let mut out = RosArgs {
        default_node_name: node_name.to_string(),
        default_namespace: namespace.to_string(),
        ..RosArgs::default()
    };
    let (param_rules, remap_rules) = scan_sections(args, &mut out)?;
    // Remaps first: the node name and namespace decide which params-file sections apply.
    apply_remaps(&mut out, &remap_rules, node_name)?;
    let fqn = out.fully_qualified_name();
    for path in out.params_files.clone() {
        for (name, value) in load_params_file(&path, &fqn)? {
            out.params.insert(name.clone(), value);
            out.param_origins
                .insert(name, ParamOrigin::File(path.clone()));
        }
    }
    apply_param_rules(&mut out, &param_rules)?;
    Ok(out)
}

/// (flag, argument) of a `-p` or `-r` rule.
type Rules = Vec<(String, String)>;

/// Walks the `--ros-args` sections: the flags that set something directly go into `out`, the
/// `-p` and `-r` rules are returned for later (they need the node's final name); arguments
/// outside the sections go to `out.rest`.
fn scan_sections(args: &[String], out: &mut RosArgs) -> Result<(Rules, Rules), RosArgsError> {
    let mut param_rules: Rules = Vec::new();
    let mut remap_rules: Rules = Vec::new();
    let mut in_ros = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if !in_ros {
            if a == "--ros-args" {
                in_ros = true;
            } else {
                out.rest.push(a.clone());
            }
            continue;
        }
        let mut value = || {
            it.next()
                .cloned()
                .ok_or_else(|| RosArgsError::MissingValue(a.clone()))
        };
        match a.as_str() {
            "--ros-args" => {}
            "--" => in_ros = false,
            "-p" | "--param" => param_rules.push((a.clone(), value()?)),
            "-r" | "--remap" => remap_rules.push((a.clone(), value()?)),
            "--params-file" => out.params_files.push(PathBuf::from(value()?)),
            "--log-level" => set_log_level(out, a, value()?)?,
            "-e" | "--enclave" => out.enclave = Some(value()?),
            "--enable-rosout-logs" => out.rosout_logs = Some(true),
            "--disable-rosout-logs" => out.rosout_logs = Some(false),
            "--enable-stdout-logs" => out.stdout_logs = Some(true),
            "--disable-stdout-logs" => out.stdout_logs = Some(false),
            "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
            "--log-config-file" | "--log-file-name" => {
                value()?;
            }
            _ => return Err(RosArgsError::UnknownFlag(a.clone())),
        }
    }
    Ok((param_rules, remap_rules))
}

/// `--log-level LEVEL` or `--log-level logger:=LEVEL`.
fn set_log_level(out: &mut RosArgs, flag: &str, v: String) -> Result<(), RosArgsError> {
    match v.split_once(":=") {
        Some((logger, level)) if !logger.is_empty() => {
            let level = log_level(flag, &v, level)?;
            out.logger_levels.push((logger.to_string(), level));
        }
        Some(_) => {
            return Err(RosArgsError::MalformedRule {
                flag: flag.to_string(),
                arg: v,
                reason: "empty logger name before ':='".to_string(),
            })
        }
        None => out.log_level = Some(log_level(flag, &v, &v)?),
    }
    Ok(())
}

/// The `-r` rules: the node's name (`__node`), its namespace (`__ns`) and topic remaps, each
/// rule for this node or for every node; the first matching rule wins.
fn apply_remaps(
    out: &mut RosArgs,
    remap_rules: &Rules,
    node_name: &str,
) -> Result<(), RosArgsError> {
    let mut topic_rules = Vec::new();
    // (target node, namespace): matched once the node's name is known.
    let mut ns_rules: Vec<(Option<String>, String)> = Vec::new();
    for (flag, arg) in remap_rules {
        let rule = split_rule(flag, arg)?;
        let bad = |reason: String| RosArgsError::MalformedRule {
            flag: flag.clone(),
            arg: arg.clone(),
            reason,
        };
        if rule.rhs.is_empty() {
            return Err(bad("empty name after ':='".to_string()));
        }
        let targets_us = rule.node.as_deref().is_none_or(|n| n == node_name);
        match rule.lhs.as_str() {
            "__node" | "__name" => {
                if !is_valid_node_name(&rule.rhs) {
                    return Err(bad(format!("'{}' is not a valid node name", rule.rhs)));
                }
                if targets_us && out.node_name.is_none() {
                    out.node_name = Some(rule.rhs);
                }
            }
            "__ns" => {
                if !is_valid_namespace(&rule.rhs) {
                    return Err(bad(format!(
                        "'{}' is not a valid absolute namespace (e.g. /arm)",
                        rule.rhs
                    )));
                }
                ns_rules.push((rule.node, rule.rhs));
            }
            lhs => {
                let from = topic_rule(lhs, &rule.rhs).map_err(bad)?;
                topic_rules.push((rule.node, from, rule.rhs));
            }
        }
    }
    let me = out.effective_node_name().to_string();
    out.namespace = ns_rules
        .into_iter()
        .find(|(n, _)| n.as_deref().is_none_or(|n| n == me))
        .map(|(_, ns)| ns);
    out.remaps = topic_rules
        .into_iter()
        .filter(|(n, _, _)| n.as_deref().is_none_or(|n| n == me))
        .map(|(_, f, t)| (f, t))
        .collect();
    Ok(())
}

/// The topic a topic remap `lhs:=rhs` renames, or why the rule is refused.
fn topic_rule(lhs: &str, rhs: &str) -> Result<String, String> {
    if lhs.starts_with("rosservice://") {
        return Err("service remapping is not supported".to_string());
    }
    let from = lhs.strip_prefix("rostopic://").unwrap_or(lhs).to_string();
    if from.contains('*') || rhs.contains('*') {
        return Err("wildcards in remap rules are not supported".to_string());
    }
    if !is_valid_topic_name(&from) || !is_valid_topic_name(rhs) {
        return Err(
            "topic names are tokens of letters, digits and '_' separated by '/', \
             optionally starting with '/' or '~/'"
                .to_string(),
        );
    }
    Ok(from)
}

/// The `-p` rules for this node (or every node), over the params files' values.
fn apply_param_rules(out: &mut RosArgs, param_rules: &Rules) -> Result<(), RosArgsError> {
    let me = out.effective_node_name().to_string();
    for (flag, arg) in param_rules {
        let rule = split_rule(flag, arg)?;
        if !is_valid_param_name(&rule.lhs) {
            return Err(RosArgsError::MalformedRule {
                flag: flag.clone(),
                arg: arg.clone(),
                reason: format!(
                    "'{}' is not a valid parameter name (tokens of letters, digits, '_' and '/' \
                     (not first) separated by '.')",
                    rule.lhs
                ),
            });
        }
        let value =
            ParamValue::parse_value(&rule.rhs).map_err(|reason| RosArgsError::InvalidValue {
                name: rule.lhs.clone(),
                value: rule.rhs.clone(),
                reason,
            })?;
        if rule.node.as_deref().is_none_or(|n| n == me) {
            out.params.insert(rule.lhs.clone(), value);
            out.param_origins.insert(rule.lhs, ParamOrigin::CommandLine);
        }
    }
    Ok(())
}

/// Does the params-file node pattern `pattern` (absolute, may hold `*`/`**`) match `fqn`?
fn node_pattern_matches(pattern: &str, fqn: &str) -> bool {
    fn token_matches(p: &str, t: &str) -> bool {
        // '*' inside a token matches any run of name characters.
        match p.split_once('*') {
            None => p == t,
            Some((head, tail)) => {
                t.starts_with(head)
                    && (0..=t.len() - head.len()).any(|k| token_matches(tail, &t[head.len() + k..]))
            }
        }
    }
    fn rec(p: &[&str], t: &[&str]) -> bool {
        match p.split_first() {
            None => t.is_empty(),
            Some((&"**", rest)) => (0..=t.len()).any(|k| rec(rest, &t[k..])),
            Some((pt, rest)) => !t.is_empty() && token_matches(pt, t[0]) && rec(rest, &t[1..]),
        }
    }
    let p: Vec<&str> = pattern.trim_start_matches('/').split('/').collect();
    let t: Vec<&str> = fqn.trim_start_matches('/').split('/').collect();
    rec(&p, &t)
}

/// The parameters of `path` that apply to node `fqn`, in application order.
fn load_params_file(path: &Path, fqn: &str) -> Result<Vec<(String, ParamValue)>, RosArgsError> {
    let text = std::fs::read_to_string(path).map_err(|source| RosArgsError::ParamsFileRead {
        path: path.to_path_buf(),
        source,
    })?;
    let doc: Value =
        serde_yaml::from_str(&text).map_err(|source| RosArgsError::ParamsFileYaml {
            path: path.to_path_buf(),
            source,
        })?;
    let shape = |reason: String| RosArgsError::ParamsFileShape {
        path: path.to_path_buf(),
        reason,
    };
    let Value::Mapping(top) = &doc else {
        return Err(shape(
            "expected a map of node names to 'ros__parameters' sections at the top".to_string(),
        ));
    };

    // (node pattern, its ros__parameters map), in file order.
    let mut sections: Vec<(String, &serde_yaml::Mapping)> = Vec::new();
    fn walk<'a>(
        prefix: &str,
        map: &'a serde_yaml::Mapping,
        sections: &mut Vec<(String, &'a serde_yaml::Mapping)>,
        shape: &dyn Fn(String) -> RosArgsError,
    ) -> Result<(), RosArgsError> {
        static EMPTY: std::sync::OnceLock<serde_yaml::Mapping> = std::sync::OnceLock::new();
        for (k, v) in map {
            let Some(k) = k.as_str() else {
                return Err(shape(format!("key {k:?} under '{prefix}' is not a name")));
            };
            if k == "ros__parameters" {
                if prefix.is_empty() {
                    return Err(shape(
                        "'ros__parameters' at the top, without a node name \
                                      above it"
                            .to_string(),
                    ));
                }
                match v {
                    Value::Mapping(m) => sections.push((prefix.to_string(), m)),
                    Value::Null => sections.push((
                        prefix.to_string(),
                        EMPTY.get_or_init(serde_yaml::Mapping::new),
                    )),
                    _ => {
                        return Err(shape(format!(
                            "'ros__parameters' of '{prefix}' must be a map of names to values"
                        )))
                    }
                }
                continue;
            }
            let name = format!("{}/{}", prefix, k.trim_matches('/'));
            match v {
                Value::Mapping(m) if !m.is_empty() => walk(&name, m, sections, shape)?,
                _ => {
                    return Err(shape(format!(
                        "node section '{name}' has no 'ros__parameters' (expected \
                         '{}:\\n  ros__parameters:\\n    name: value')",
                        k
                    )))
                }
            }
        }
        Ok(())
    }
    walk("", top, &mut sections, &shape)?;
    if sections.is_empty() {
        return Err(shape("no node sections".to_string()));
    }

    let mut out = Vec::new();
    for (_, params) in sections
        .into_iter()
        .filter(|(pattern, _)| node_pattern_matches(pattern, fqn))
    {
        flatten(path, "", params, &mut out)?;
    }
    Ok(out)
}

fn flatten(
    path: &Path,
    prefix: &str,
    map: &serde_yaml::Mapping,
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), RosArgsError> {
    for (k, v) in map {
        let key = match k {
            Value::String(s) => s.clone(),
            Value::Number(n) => n.to_string(),
            Value::Bool(b) => b.to_string(),
            other => {
                return Err(RosArgsError::ParamsFileShape {
                    path: path.to_path_buf(),
                    reason: format!("parameter key {other:?} under '{prefix}' is not a name"),
                })
            }
        };
        let name = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        let bad = |reason: String| RosArgsError::ParamsFileValue {
            path: path.to_path_buf(),
            name: name.clone(),
            reason,
        };
        if !is_valid_file_param_name(&name) {
            return Err(bad("not a valid parameter name".to_string()));
        }
        match v {
            Value::Mapping(m) => flatten(path, &name, m, out)?,
            other => out.push((name.clone(), ParamValue::from_yaml(other).map_err(bad)?)),
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
#[path = "ros_args_tests.rs"]
mod tests;
