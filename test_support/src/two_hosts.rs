//! Two "hosts" on this machine: two network namespaces joined by a veth pair (198.18.0.1 and
//! 198.18.0.2, the benchmarking range), optionally with random packet loss in each direction
//! (nftables). Nothing else is in them, so DDS between them runs over that link and nothing
//! leaves it. Removed on drop.

use crate::Proc;
use std::path::Path;
use std::process::Command;

/// The two namespaces; `plant` is 198.18.0.1, `controller` 198.18.0.2.
#[derive(Debug)]
pub struct TwoHosts {
    pub plant: String,
    pub controller: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    run("ip", args)
}

fn run(program: &str, args: &[&str]) -> Result<(), String> {
    let out = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| format!("{program}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{program} {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl TwoHosts {
    /// Creates the pair (`tag` makes the names unique) with `loss_permille` random loss on each
    /// side's output.
    pub fn new(tag: &str, loss_permille: u32) -> Result<TwoHosts, String> {
        let id = std::process::id();
        let hosts = TwoHosts {
            plant: format!("rodr-{tag}-p{id}"),
            controller: format!("rodr-{tag}-c{id}"),
        };
        // Interface names are at most 15 bytes: the pid and a per-process count keep them unique
        // when several tests of one process build their pairs at once.
        static PAIRS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = PAIRS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let (va, vb) = (format!("rp{n}a{id}"), format!("rp{n}b{id}"));
        ip(&["netns", "add", &hosts.plant])?;
        ip(&["netns", "add", &hosts.controller])?;
        ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb])?;
        ip(&["link", "set", &va, "netns", &hosts.plant])?;
        ip(&["link", "set", &vb, "netns", &hosts.controller])?;
        for (ns, dev, addr) in [
            (&hosts.plant, &va, "198.18.0.1/30"),
            (&hosts.controller, &vb, "198.18.0.2/30"),
        ] {
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
            ip(&["-n", ns, "addr", "add", addr, "dev", dev])?;
            ip(&["-n", ns, "link", "set", dev, "up", "multicast", "on"])?;
            ip(&["-n", ns, "route", "add", "224.0.0.0/4", "dev", dev])?;
            if loss_permille > 0 {
                let nft = |rule: &str| run("ip", &["netns", "exec", ns, "nft", rule]);
                nft("add table inet rodr_lossy")?;
                nft("add chain inet rodr_lossy out { type filter hook output priority 0; }")?;
                nft(&format!(
                    "add rule inet rodr_lossy out oifname \"{dev}\" numgen random mod 1000 < {loss_permille} counter drop"
                ))?;
            }
        }
        Ok(hosts)
    }

    /// Starts `program args` in namespace `ns` (DDS on every interface there: lo and the link).
    pub fn spawn(
        ns: &str,
        name: &str,
        program: &Path,
        args: &[&str],
        domain: u32,
        dir: &Path,
    ) -> Proc {
        let program = program.to_string_lossy().into_owned();
        let mut full = vec![
            "netns",
            "exec",
            ns,
            "env",
            "-u",
            "ROS_LOCALHOST_ONLY",
            &program,
        ];
        full.extend_from_slice(args);
        Proc::spawn(name, Path::new("ip"), &full, domain, dir)
    }

    /// Starts dropping every packet namespace `ns` sends (a link that goes dark).
    pub fn blackout(ns: &str) -> Result<(), String> {
        let nft = |rule: &str| run("ip", &["netns", "exec", ns, "nft", rule]);
        nft("add table inet rodr_blackout")?;
        nft("add chain inet rodr_blackout out { type filter hook output priority 0; }")?;
        nft("add rule inet rodr_blackout out oifname != \"lo\" counter drop")
    }

    /// Ends [`TwoHosts::blackout`]; returns the packets it dropped.
    pub fn lift_blackout(ns: &str) -> Result<u64, String> {
        let dropped = counted_drops(ns, "rodr_blackout");
        run(
            "ip",
            &[
                "netns",
                "exec",
                ns,
                "nft",
                "delete table inet rodr_blackout",
            ],
        )?;
        Ok(dropped)
    }

    /// Packets the loss rule of namespace `ns` dropped so far.
    pub fn dropped(ns: &str) -> u64 {
        counted_drops(ns, "rodr_lossy")
    }
}

/// The packet counter of the drop rule in nft table `table` of namespace `ns` (0 if none).
fn counted_drops(ns: &str, table: &str) -> u64 {
    let out = Command::new("ip")
        .args(["netns", "exec", ns, "nft", "list", "table", "inet", table])
        .output();
    let text = out
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    text.split_whitespace()
        .skip_while(|w| *w != "packets")
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        for ns in [&self.plant, &self.controller] {
            let _ = ip(&["netns", "del", ns]);
        }
    }
}
