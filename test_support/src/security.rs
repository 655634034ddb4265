//! Shared by the SROS2 tests: keystores from `launch_scripts/make_keystore.sh`, the
//! `ROS_SECURITY_*` environment, and processes started with an enclave.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::{bin, root, Proc};

/// A keystore from launch_scripts/make_keystore.sh (with `extra` arguments) in `dir/name`.
pub fn keystore(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let ks = dir.join(name);
    let out = std::process::Command::new("bash")
        .arg(root().join("launch_scripts/make_keystore.sh"))
        .arg(&ks)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    ks
}

/// `ROS_SECURITY_*` for `ks`, Enforce.
pub fn enforce(ks: &Path) -> Vec<(&'static str, String)> {
    vec![
        ("ROS_SECURITY_ENABLE", "true".into()),
        ("ROS_SECURITY_STRATEGY", "Enforce".into()),
        ("ROS_SECURITY_KEYSTORE", ks.display().to_string()),
    ]
}

pub fn env_refs<'a>(env: &'a [(&'static str, String)]) -> Vec<(&'static str, &'a str)> {
    env.iter().map(|(k, v)| (*k, v.as_str())).collect()
}

/// Where a process runs: its domain, scratch folder and environment.
#[derive(Debug, Clone, Copy)]
pub struct At<'a> {
    pub domain: u32,
    pub dir: &'a Path,
    pub env: &'a [(&'static str, String)],
}

/// `program` (a workspace binary, or rodr-bag with `pre` before `--ros-args`) with the enclave
/// `/rodr/<enclave>`, `params` as `-p`, and `at.env`.
pub fn secured(
    name: &str,
    program: &Path,
    pre: &[&str],
    enclave: &str,
    params: &[&str],
    at: &At,
) -> Proc {
    let enclave = format!("/rodr/{enclave}");
    let mut args: Vec<&str> = pre.to_vec();
    args.extend(["--ros-args", "--enclave", &enclave]);
    for p in params {
        args.extend(["-p", p]);
    }
    Proc::spawn_env(name, program, &args, at.domain, at.dir, &env_refs(at.env))
}

/// The workspace node `program` with the enclave `/rodr/<enclave>` and `params` as `-p`.
pub fn secured_node(name: &str, program: &str, enclave: &str, params: &[&str], at: &At) -> Proc {
    secured(name, &bin(program), &[], enclave, params, at)
}

/// Stops each with SIGINT; each must exit 0 within 30 s.
pub fn stop_all(procs: &mut [&mut Proc]) {
    for p in procs.iter_mut() {
        let s = p.interrupt(Duration::from_secs(30));
        assert!(s.success(), "{} exited with {s:?}: {}", p.name, p.stderr());
    }
}

/// Each loaded an enclave (its log says so).
pub fn assert_enclave_loaded(procs: &[&Proc]) {
    for p in procs {
        assert!(
            p.stderr().contains("security: enclave /rodr/"),
            "{} did not load its enclave: {}",
            p.name,
            p.stderr()
        );
    }
}
