//! The DDS context, configured from the environment as rcl does (DESIGN.md, "Topics").
//!
//! ros2-client reads neither `ROS_DOMAIN_ID` nor the discovery-range variables, so this does:
//!
//! | variable | value | effect |
//! |---|---|---|
//! | `ROS_DOMAIN_ID` | unset/empty: 0; `0..=232` | DDS domain (232 is the largest whose RTPS ports fit in 16 bits); anything else is an error |
//! | `ROS_LOCALHOST_ONLY` (Humble) | `1` | loopback only; wins over the range, as in rcl; other values: off |
//! | `RODR_LOCALHOST_ONLY` | `1` | loopback only (rodr's own switch, for any distro) |
//! | `ROS_AUTOMATIC_DISCOVERY_RANGE` (Iron+) | `SUBNET`, `SYSTEM_DEFAULT`, unset/empty | all interfaces (RustDDS's default) |
//! | | `LOCALHOST` | loopback only |
//! | | `OFF` | loopback only and no SPDP to localhost peers (see below) |
//! | | anything else | error |
//!
//! Loopback only means RustDDS's `with_only_networks([127.0.0.1])`: multicast joins, sends and
//! advertised locators use `lo` only, so nothing leaves the machine. Same-host participants
//! still find each other (RustDDS sends SPDP to the well-known ports on 127.0.0.1).
//!
//! `OFF` in ROS means "discover nobody, not even on this host" (peers only via
//! `ROS_STATIC_PEERS`). RustDDS cannot switch discovery off, so `OFF` is approximated: loopback
//! only and `same_host_loopback(false)`, so no SPDP is sent to localhost peers. On a normal
//! host, `lo` has no MULTICAST flag and such a participant finds nobody; where `lo` does
//! multicast (e.g. the test network namespace), peers on this host are still found. A
//! warning says so. `ROS_STATIC_PEERS` is not supported (a warning says so when it is set).
//!
//! Security (SROS2, `ROS_SECURITY_*` and `--enclave`): [`crate::security`].

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Mutex;

use ros2_client::Context;
use rustdds::{DomainParticipantBuilder, DomainParticipantSecurityConfigFiles, RTPSEntity, GUID};

use crate::security::{self, SecurityConfig, SecurityError};
use crate::{LogLevel, RosError, RosLogger};

/// Largest DDS domain id whose RTPS port numbers fit in 16 bits (7400 + 250·id + ...).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Which networks DDS may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// All interfaces (ROS `SUBNET`, the default).
    Subnet,
    /// Loopback only (ROS `LOCALHOST`, `ROS_LOCALHOST_ONLY=1`, `RODR_LOCALHOST_ONLY=1`).
    Localhost,
    /// ROS `OFF`, approximated as described in the module doc.
    Off,
}

/// DDS settings read from the environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DdsConfig {
    /// DDS domain id.
    pub domain_id: u16,
    /// Which networks DDS may use.
    pub range: DiscoveryRange,
    /// Warnings to print (e.g. about `OFF` or `ROS_STATIC_PEERS`).
    pub warnings: Vec<String>,
}

impl DdsConfig {
    /// Reads the process environment.
    pub fn from_env() -> Result<DdsConfig, RosError> {
        DdsConfig::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads the variables through `get` (for tests and embedding).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<DdsConfig, RosError> {
        let var = |k: &str| {
            get(k)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        let env_err = |var: &str, value: &str, reason: &str| RosError::Env {
            var: var.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        };
        let domain_id = match var("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) => match v.parse::<u16>() {
                Ok(d) if d <= MAX_DOMAIN_ID => d,
                _ => {
                    return Err(env_err(
                        "ROS_DOMAIN_ID",
                        &v,
                        &format!("expected an integer from 0 to {MAX_DOMAIN_ID}"),
                    ))
                }
            },
        };
        let mut warnings = Vec::new();
        let range_var = var("ROS_AUTOMATIC_DISCOVERY_RANGE");
        let range = match range_var.as_deref().map(str::to_ascii_uppercase).as_deref() {
            None | Some("SUBNET") | Some("SYSTEM_DEFAULT") => DiscoveryRange::Subnet,
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some("OFF") => {
                warnings.push(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: RustDDS cannot disable discovery; DDS stays \
                     on loopback and sends no discovery to localhost peers, but peers on this host \
                     may still be found where loopback multicast is enabled"
                        .to_string(),
                );
                DiscoveryRange::Off
            }
            Some(_) => {
                return Err(env_err(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE",
                    range_var.as_deref().unwrap_or_default(),
                    "expected SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT",
                ))
            }
        };
        let one = |k: &str| var(k).as_deref() == Some("1");
        let range = if one("ROS_LOCALHOST_ONLY") || one("RODR_LOCALHOST_ONLY") {
            DiscoveryRange::Localhost
        } else {
            range
        };
        if var("ROS_STATIC_PEERS").is_some() {
            warnings.push("ROS_STATIC_PEERS is not supported by rodr; ignored".to_string());
        }
        Ok(DdsConfig {
            domain_id,
            range,
            warnings,
        })
    }

    /// Does DDS stay on loopback?
    pub fn localhost_only(&self) -> bool {
        self.range != DiscoveryRange::Subnet
    }

    /// The RustDDS participant builder for these settings.
    pub fn participant_builder(&self) -> DomainParticipantBuilder {
        let b = DomainParticipantBuilder::new(self.domain_id);
        match self.range {
            DiscoveryRange::Subnet => b,
            DiscoveryRange::Localhost => b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]),
            DiscoveryRange::Off => b
                .with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)])
                .same_host_loopback(false),
        }
    }
}

/// A ros2-client [`Context`] configured from the environment (see the module doc), with
/// security from `ROS_SECURITY_*` and the root enclave (a tool without `--ros-args`).
pub fn ros_context() -> Result<Context, RosError> {
    ros_context_for("rodr", None)
}

/// A ros2-client [`Context`] configured from the environment for node `name` (for messages)
/// started with `--ros-args --enclave enclave` (if given): DDS settings as in the module doc,
/// SROS2 security as in [`crate::security`]. A security configuration that cannot be used is
/// [`RosError::Security`], before any DDS entity exists.
pub fn ros_context_for(name: &str, enclave: Option<&str>) -> Result<Context, RosError> {
    let cfg = DdsConfig::from_env()?;
    let security = SecurityConfig::from_env(enclave)?;
    context_secured(&cfg, &security, name)
}

/// A ros2-client [`Context`] for `cfg`, unsecured.
pub fn context_with(cfg: &DdsConfig) -> Result<Context, RosError> {
    context_secured(cfg, &SecurityConfig::Disabled, "rodr")
}

/// A ros2-client [`Context`] for `cfg` with `security`: an enabled enclave is checked
/// ([`crate::security::check_enclave`]) and then handed to RustDDS's builtin plugins (as
/// ros2-client's `ContextOptions::enable_security` does, on the participant builder that keeps
/// `cfg`'s networks); RustDDS refusing it is [`RosError::Security`] with its message. Warnings and
/// the enclave in use go to stderr under `name`.
pub fn context_secured(
    cfg: &DdsConfig,
    security: &SecurityConfig,
    name: &str,
) -> Result<Context, RosError> {
    crate::log::install_library_log_from_env();
    let log = RosLogger::stderr_only(name, LogLevel::Info);
    for w in &cfg.warnings {
        log.warn(w);
    }
    let mut builder = cfg.participant_builder();
    let mut secured_dir = None;
    match security {
        SecurityConfig::Disabled => {}
        SecurityConfig::Unsecured { warning } => log.warn(warning),
        SecurityConfig::Enabled {
            enclave,
            dir,
            strategy,
        } => {
            let summary = security::check_enclave(dir, cfg.domain_id)?;
            log.info(&format!(
                "security: enclave {enclave} ({}, {strategy:?}): identity {}, valid until {}",
                dir.display(),
                summary.subject,
                summary.not_after
            ));
            // key.pem is not encrypted (SROS2 writes it so; check_enclave made sure).
            builder = builder.builtin_security(
                DomainParticipantSecurityConfigFiles::with_ros_default_names(dir, String::new()),
            );
            secured_dir = Some(dir.clone());
        }
    }
    let refused = |what: &str, e: String| match &secured_dir {
        Some(dir) => RosError::Security(SecurityError::Refused {
            dir: dir.clone(),
            reason: format!("{what}: {e}"),
        }),
        None => RosError::Dds(format!("{what}: {e}")),
    };
    let dp = builder
        .build()
        .map_err(|e| refused("cannot create the DDS participant", e.to_string()))?;
    if secured_dir.is_some() {
        let mut secured = SECURED.lock().unwrap_or_else(|p| p.into_inner());
        secured.push(dp.guid());
    }
    Context::from_domain_participant(dp)
        .map_err(|e| refused("cannot create the ROS 2 context", e.to_string()))
}

/// The participants [`context_secured`] built with an enclave, by GUID (a few per
/// process; never removed, a GUID is not reused).
static SECURED: Mutex<Vec<GUID>> = Mutex::new(Vec::new());

/// Whether `ctx`'s participant was built by [`context_secured`] with an enclave: what the
/// participant is, not what the environment says (a program may build a secured context
/// without `ROS_SECURITY_*` set).
pub fn is_secured(ctx: &Context) -> bool {
    let guid = ctx.domain_participant().guid();
    SECURED
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .contains(&guid)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(vars: &[(&str, &str)]) -> Result<DdsConfig, RosError> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        DdsConfig::from_lookup(|k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn defaults() {
        let c = cfg(&[]).unwrap();
        assert_eq!(c.domain_id, 0);
        assert_eq!(c.range, DiscoveryRange::Subnet);
        assert!(!c.localhost_only());
        assert!(c.warnings.is_empty());
        assert_eq!(cfg(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
    }

    #[test]
    fn domain_id() {
        assert_eq!(cfg(&[("ROS_DOMAIN_ID", "42")]).unwrap().domain_id, 42);
        assert_eq!(cfg(&[("ROS_DOMAIN_ID", " 7 ")]).unwrap().domain_id, 7);
        assert_eq!(cfg(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        for bad in ["233", "-1", "abc", "1.5", "70000"] {
            let e = cfg(&[("ROS_DOMAIN_ID", bad)]).unwrap_err();
            assert!(
                matches!(&e, RosError::Env { var, .. } if var == "ROS_DOMAIN_ID"),
                "{bad}"
            );
            assert!(e.to_string().contains(bad), "{e}");
        }
    }

    #[test]
    fn localhost_switches() {
        for vars in [
            [("ROS_LOCALHOST_ONLY", "1")],
            [("RODR_LOCALHOST_ONLY", "1")],
            [("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")],
            [("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost")],
        ] {
            let c = cfg(&vars).unwrap();
            assert_eq!(c.range, DiscoveryRange::Localhost, "{vars:?}");
            assert!(c.localhost_only());
        }
        assert_eq!(
            cfg(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap().range,
            DiscoveryRange::Subnet
        );
        // ROS_LOCALHOST_ONLY=1 wins over SUBNET, as in rcl.
        let c = cfg(&[
            ("ROS_LOCALHOST_ONLY", "1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
        ])
        .unwrap();
        assert_eq!(c.range, DiscoveryRange::Localhost);
    }

    #[test]
    fn range_values() {
        assert_eq!(
            cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT")])
                .unwrap()
                .range,
            DiscoveryRange::Subnet
        );
        let off = cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap();
        assert_eq!(off.range, DiscoveryRange::Off);
        assert!(off.localhost_only());
        assert_eq!(off.warnings.len(), 1);
        let e = cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).unwrap_err();
        assert!(e.to_string().contains("LAN"), "{e}");
        let w = cfg(&[("ROS_STATIC_PEERS", "10.0.0.1")]).unwrap().warnings;
        assert!(w[0].contains("ROS_STATIC_PEERS"));
    }
}
