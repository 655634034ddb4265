//! `launch_scripts/study_slurm.sh` on a real Slurm: a one-host cluster (munged, slurmctld and
//! slurmd as root, on loopback, in this test's own directory and ports; stopped at the end) runs
//! a study as 4 shards and the merge; the merged rows equal a single machine's run byte for byte.
//! A shard cancelled with `scancel` leaves the merge undone (Slurm cancels it) and `rodr-study
//! merge` refuses the three shards, naming the missing one, until `--only` resubmits it.
//! Needs Debian's slurmctld, slurmd, munge and slurm-client (installed by .ci/install_deps.sh)
//! and root; skipped otherwise, unless RODR_SLURM_TESTS=required. The cluster runs in a network
//! namespace of its own, joined by a veth pair to a second one that the test creates
//! ([`test_support::two_hosts`]): Slurm 22.05 resolves no address in a loopback-only namespace
//! (getaddrinfo's AI_ADDRCONFIG wants a non-loopback address), and nothing it listens on is
//! reachable from outside the two. Its processes enter it with `nsenter --net` (not `ip netns
//! exec`, whose remount of /sys leaves slurmd without its cgroup plugin).

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const NODE: &str = "rodrnode";

/// The cluster's daemons, killed when dropped, and its namespaces (deleted after them).
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<Child>,
    netns: String,
    _hosts: test_support::two_hosts::TwoHosts,
}

/// `program` inside the network namespace `netns`.
fn in_netns(netns: &str, program: &str) -> Command {
    let mut c = Command::new("nsenter");
    c.arg(format!("--net=/run/netns/{netns}")).arg(program);
    c
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for d in &mut self.daemons {
            let _ = d.kill();
            let _ = d.wait();
        }
    }
}

fn available() -> bool {
    let required = std::env::var("RODR_SLURM_TESTS").is_ok_and(|v| v == "required");
    let tools = [
        "slurmctld",
        "slurmd",
        "munged",
        "sbatch",
        "squeue",
        "scancel",
        "scontrol",
        "nsenter",
    ];
    let missing: Vec<&str> = tools
        .iter()
        .copied()
        .filter(|t| {
            !Command::new("sh")
                .args(["-c", &format!("command -v {t}")])
                .stdout(Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
        })
        .collect();
    // Root: the daemons run as SlurmUser=root.
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    if missing.is_empty() && root {
        return true;
    }
    let why = format!("missing {missing:?}, root {root}");
    assert!(
        !required,
        "RODR_SLURM_TESTS=required but the Slurm test cannot run: {why}"
    );
    eprintln!("skipped: a one-host Slurm needs its daemons and root ({why})");
    false
}

fn wait_until(what: &str, timeout: Duration, f: impl FnMut() -> bool) {
    assert!(
        test_support::wait_until(timeout, f),
        "timed out waiting for {what}"
    );
}

fn start(dir: &Path) -> Cluster {
    let hosts = test_support::two_hosts::TwoHosts::new("slurm", 0).unwrap();
    let netns = hosts.plant.clone();
    let m = dir.join("munge");
    std::fs::create_dir_all(&m).unwrap();
    std::fs::create_dir_all(dir.join("state")).unwrap();
    std::fs::create_dir_all(dir.join("spool")).unwrap();
    let key: Vec<u8> = (0..1024u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::fs::write(m.join("munge.key"), key).unwrap();
    let chmod = |p: &Path, mode: &str| {
        assert!(Command::new("chmod")
            .arg(mode)
            .arg(p)
            .status()
            .unwrap()
            .success());
    };
    chmod(&m, "700");
    chmod(&m.join("munge.key"), "600");
    // munged wants every directory on its socket's path executable for all.
    let run = dir.join("run");
    std::fs::create_dir_all(&run).unwrap();
    for p in [dir.parent().unwrap_or(dir), dir, &run] {
        chmod(p, "755");
    }
    let socket = run.join("munge.socket");
    let conf = dir.join("slurm.conf");
    let d = dir.display();
    let host = Command::new("hostname").output().unwrap();
    let host = String::from_utf8_lossy(&host.stdout).trim().to_string();
    std::fs::write(
        &conf,
        format!(
            "ClusterName=rodrtest\nSlurmctldHost={host}(127.0.0.1)\nSlurmUser=root\n\
             SlurmdUser=root\nSlurmctldPort=26817\nSlurmdPort=26818\nAuthType=auth/munge\n\
             AuthInfo=socket={}\nCredType=cred/munge\nStateSaveLocation={d}/state\n\
             SlurmdSpoolDir={d}/spool\nSlurmctldPidFile={d}/slurmctld.pid\n\
             SlurmdPidFile={d}/slurmd.pid\nSlurmctldLogFile={d}/slurmctld.log\n\
             SlurmdLogFile={d}/slurmd.log\nProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\nSchedulerType=sched/builtin\nSelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core\nReturnToService=2\nMpiDefault=none\n\
             JobCompType=jobcomp/none\nAccountingStorageType=accounting_storage/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             NodeName={NODE} NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN\n\
             PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            socket.display()
        ),
    )
    .unwrap();
    let log = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let spawn = |cmd: &mut Command, name: &str| {
        cmd.stdout(log(&format!("{name}.out")))
            .stderr(log(&format!("{name}.err")))
            .spawn()
            .unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let mut cluster = Cluster {
        dir: dir.to_path_buf(),
        conf: conf.clone(),
        daemons: Vec::new(),
        netns: netns.clone(),
        _hosts: hosts,
    };
    cluster.daemons.push(spawn(
        in_netns(&netns, "munged")
            .arg("-F")
            .arg(format!("--key-file={}", m.join("munge.key").display()))
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--pid-file={}", m.join("munged.pid").display()))
            .arg(format!("--log-file={}", m.join("munged.log").display()))
            .arg(format!("--seed-file={}", m.join("munged.seed").display())),
        "munged",
    ));
    wait_until("munged's socket", Duration::from_secs(30), || {
        socket.exists()
    });
    cluster.daemons.push(spawn(
        in_netns(&netns, "slurmctld")
            .args(["-D", "-i", "-f"])
            .arg(&conf),
        "slurmctld",
    ));
    cluster.daemons.push(spawn(
        in_netns(&netns, "slurmd")
            .args(["-D", "-N", NODE, "-f"])
            .arg(&conf),
        "slurmd",
    ));
    wait_until("the node to be idle", Duration::from_secs(90), || {
        cluster.run("sinfo", &["-h", "-o", "%T"]).contains("idle")
    });
    cluster
}

impl Cluster {
    fn command(&self, program: &str) -> Command {
        let mut c = in_netns(&self.netns, program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn run(&self, program: &str, args: &[&str]) -> String {
        let o = self.command(program).args(args).output().unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// `study_slurm.sh ARGS`: the array's and the merge's job ids.
    fn submit(&self, args: &[&str]) -> (String, String) {
        let script = test_support::root().join("launch_scripts/study_slurm.sh");
        let o = self
            .command("bash")
            .arg(script)
            .args(args)
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(
            o.status.success(),
            "{out}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let id = |what: &str| {
            out.lines()
                .find_map(|l| l.strip_prefix(what))
                .map(|s| s.trim().to_string())
                .unwrap_or_else(|| panic!("no `{what}` in {out}"))
        };
        (id("array "), id("merge "))
    }

    fn wait_idle(&self) {
        wait_until("the queue to empty", Duration::from_secs(180), || {
            self.run("squeue", &["-h"]).trim().is_empty()
        });
    }

    fn logs(&self) -> String {
        ["slurmctld.log", "slurmd.log"]
            .iter()
            .map(|f| std::fs::read_to_string(self.dir.join(f)).unwrap_or_default())
            .collect::<Vec<_>>()
            .join("\n")
    }
}

fn study_binary() -> PathBuf {
    test_support::root().join("target/release/rodr-study")
}

#[test]
fn a_study_on_slurm_merges_into_the_single_runs_rows_and_a_cancelled_shard_blocks_the_merge() {
    if !available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("slurm.yaml");
    std::fs::write(
        &study,
        "name: slurm\naxes:\n  controller: [rodr, pd]\n  inductance_h: [0.0005, 0.001, 0.002]\n  \
         duration_s: 2\n  seed: {from: 0, to: 3}\n",
    )
    .unwrap();
    let single = tmp.path().join("single");
    let s = Command::new(study_binary())
        .arg(&study)
        .arg("--out")
        .arg(&single)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let cluster = start(&tmp.path().join("cluster"));
    let st = study.to_str().unwrap();

    // Four shards and the merge.
    let out = tmp.path().join("run");
    cluster.submit(&[st, "4", out.to_str().unwrap()]);
    cluster.wait_idle();
    for f in ["rows.csv", "rows.jsonl"] {
        let merged = std::fs::read(out.join("merged").join(f))
            .unwrap_or_else(|e| panic!("merged {f}: {e}\n{}", cluster.logs()));
        assert!(
            merged == std::fs::read(single.join(f)).unwrap(),
            "{f} differs"
        );
    }

    // Held, shard 2 cancelled, then released: the merge never runs.
    let out = tmp.path().join("cancelled");
    let o = out.to_str().unwrap();
    let (array, merge) = cluster.submit(&[st, "4", o, "--hold"]);
    cluster.run("scancel", &[&format!("{array}_2")]);
    cluster.run("scontrol", &["release", &array]);
    cluster.run("scontrol", &["release", &merge]);
    cluster.wait_idle();
    assert!(
        !out.join("merged").exists(),
        "the merge ran without shard 2"
    );
    let three: Vec<PathBuf> = [0, 1, 3]
        .iter()
        .map(|k| out.join(format!("shard-{k}")))
        .collect();
    let r = Command::new(study_binary())
        .arg("merge")
        .args(&three)
        .arg("--out")
        .arg(out.join("by-hand"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("missing shard(s) 2/4"), "{err}");

    // Shard 2 alone again, and a new merge.
    cluster.submit(&["--only", "2", st, "4", o]);
    cluster.wait_idle();
    let merged = std::fs::read(out.join("merged/rows.jsonl"))
        .unwrap_or_else(|e| panic!("merged after the resubmission: {e}\n{}", cluster.logs()));
    assert!(merged == std::fs::read(single.join("rows.jsonl")).unwrap());
}

#[test]
fn study_slurm_sh_refuses_bad_arguments_before_submitting() {
    let script = test_support::root().join("launch_scripts/study_slurm.sh");
    let study = test_support::root().join("studies/studies/sim3.yaml");
    let st = study.to_str().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&[st, "0", o], "N = 0"),
        (&[st, "four", o], "N = four"),
        (&["/nonexistent.yaml", "4", o], "no such study file"),
        (&["--only", "4", st, "4", o], "shards are 0..3"),
        (&["--only", "1;2", st, "4", o], "use K[,K...]"),
    ];
    for (args, why) in cases {
        let r = Command::new("bash")
            .arg(&script)
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(why), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} created {o}");
    }
}
