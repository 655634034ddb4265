//! DDS across two processes: this test binary re-runs itself as the child (`probe_child`, a
//! node named `probe`) and talks to it from the parent. One ros2-client context per process
//! (Atostek/ros2-client#39). Runs only inside a network namespace with nothing but `lo`
//! (checked in /proc/net/dev, which, unlike /sys/class/net, follows the namespace); elsewhere
//! it passes with a SKIP message. How to run: see the crate doc (src/lib.rs).
#![allow(clippy::unwrap_used)]

use std::{
    collections::BTreeMap,
    io::{BufRead, BufReader},
    process::{Child, Command, Stdio},
    sync::{atomic::Ordering, mpsc},
    time::{Duration, Instant},
};

use msgs::{Float64MultiArray, Header, JointState, RosMessage, Time};
use rodr_ros::{
    context_with, install_shutdown_flag,
    qos::{joint_states_qos, motor_voltages_qos},
    ros_args, write_result, DdsConfig, DiscoveryRange, NodeSpec, ParamValue, RawMessage, RosError,
    RosNode,
};
use ros2_client::{
    qos::{History, WhenFull},
    rcl_interfaces::{SetParametersRequest, SetParametersResponse},
    Name, Parameter, ParameterValue, QosProfile, ServiceMapping, ServiceTypeName,
};

const DOMAIN: u16 = 42;

fn only_loopback() -> bool {
    let Ok(text) = std::fs::read_to_string("/proc/net/dev") else {
        return false;
    };
    let ifaces: Vec<&str> = text
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next().map(str::trim))
        .collect();
    ifaces == ["lo"]
}

fn skip() -> bool {
    if only_loopback() {
        return false;
    }
    // As every DDS test of the workspace: CI (`RODR_DDS_TESTS=required`) never skips silently.
    assert!(
        std::env::var("RODR_DDS_TESTS").as_deref() != Ok("required"),
        "DDS tests must run inside a loopback-only network namespace (launch_scripts/netns.sh)"
    );
    eprintln!(
        "SKIP: not inside a network namespace with only loopback; run as the rodr_ros crate doc \
         says (unshare -n ...)"
    );
    true
}

// ---------------------------------------------------------------- the child

/// The child node: publishes JointState on `joint_states` every 10 ms with
/// position = [gain·k, -k] for stamp k ms, prints parameter updates, and exits 0 when it
/// receives the command [1.5, -2.5] on `motor_voltages`.
fn child_main() -> Result<i32, RosError> {
    let argv: Vec<String> = std::env::var("RODR_PROBE_ARGS")
        .unwrap_or_default()
        .split('\x1f')
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect();
    let args = ros_args::parse(&argv, "probe")?;
    let spec = NodeSpec::new("probe")
        .param("gain", ParamValue::Double(1.0))
        .param("count", ParamValue::Integer(100))
        .validator(|name, v| match name {
            "gain" if v.as_f64().is_none_or(|g| !g.is_finite() || g < 0.0) => {
                Err("gain must be >= 0".into())
            }
            "count" if v.as_i64().is_none_or(|c| c <= 0) => Err("count must be > 0".into()),
            _ => Ok(()),
        });
    let stop = install_shutdown_flag()?;
    let ctx = rodr_ros::ros_context()?;
    let mut node = RosNode::new(&ctx, spec, &args)?;
    let states = node.publisher::<JointState>("joint_states", &joint_states_qos())?;
    let cmds = node.subscription::<Float64MultiArray>("motor_voltages", &motor_voltages_qos())?;
    println!("PROBE READY {}", node.resolve_topic("joint_states"));
    let mut gain = rodr_ros::param_map::f64_of(node.params(), "gain").map_err(RosError::Name)?;
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut k: i64 = 0;
    while !stop.load(Ordering::Relaxed) && Instant::now() < deadline {
        for (name, value) in node.poll_param_updates() {
            println!("PROBE PARAM {name} {value}");
            if name == "gain" {
                gain = value.as_f64().unwrap_or(gain);
            }
        }
        k += 1;
        let msg = JointState {
            header: Header::new(Time::from_nanos(k * 1_000_000), "probe"),
            name: vec!["joint1".into(), "joint2".into()],
            position: vec![gain * k as f64, -(k as f64)],
            velocity: vec![0.5, 0.25],
            effort: vec![],
        };
        match write_result(states.publish(msg)) {
            Ok(()) | Err(RosError::WouldBlock) => {}
            Err(e) => println!("PROBE ERROR {e}"),
        }
        while let Ok(Some((cmd, _))) = cmds.take() {
            println!("PROBE CMD {:?}", cmd.data);
            if cmd.data == [1.5, -2.5] {
                println!("PROBE DONE");
                return Ok(0);
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    println!("PROBE TIMEOUT");
    Ok(3)
}

/// The listening child: a reliable subscription to `/nb_test` that takes what arrives.
fn child_listen() -> Result<i32, RosError> {
    let args = ros_args::parse(&[], "probe_listener")?;
    let stop = install_shutdown_flag()?;
    let ctx = rodr_ros::ros_context()?;
    let mut node = RosNode::new(&ctx, NodeSpec::new("probe_listener"), &args)?;
    let sub = node.subscription::<JointState>("/nb_test", &joint_states_qos())?;
    println!("PROBE READY");
    let deadline = Instant::now() + Duration::from_secs(60);
    while !stop.load(Ordering::Relaxed) && Instant::now() < deadline {
        while let Ok(Some(_)) = sub.take() {}
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(0)
}

#[test]
fn probe_child() {
    if std::env::var_os("RODR_PROBE_CHILD").is_none() {
        return; // only the parent tests run this, as a child process
    }
    let run = if std::env::var_os("RODR_PROBE_LISTEN").is_some() {
        child_listen
    } else {
        child_main
    };
    let code = match run() {
        Ok(c) => c,
        Err(e) => {
            println!("PROBE ERROR {e}");
            2
        }
    };
    std::process::exit(code);
}

fn spawn_child(ros_args: &[&str]) -> (Child, mpsc::Receiver<String>) {
    spawn_child_in(DOMAIN, ros_args, false)
}

fn spawn_child_in(domain: u16, ros_args: &[&str], listen: bool) -> (Child, mpsc::Receiver<String>) {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    if listen {
        cmd.env("RODR_PROBE_LISTEN", "1");
    }
    let mut child = cmd
        .args(["--exact", "probe_child", "--nocapture", "--test-threads=1"])
        .env("RODR_PROBE_CHILD", "1")
        .env("RODR_PROBE_ARGS", ros_args.join("\x1f"))
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            eprintln!("child: {line}");
            // The harness may print "test probe_child ... " before our text on the same line.
            if let Some(i) = line.find("PROBE ") {
                if tx.send(line[i..].to_string()).is_err() {
                    break;
                }
            }
        }
    });
    (child, rx)
}

fn wait_exit(child: &mut Child, within: Duration) -> Option<i32> {
    let end = Instant::now() + within;
    while Instant::now() < end {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    None
}

// ---------------------------------------------------------------- the parent

#[test]
fn refuses_bad_arguments_at_startup() {
    if skip() {
        return;
    }
    for (args, needle) in [
        (&["--ros-args", "-p", "gain:=-1.0"][..], "gain must be >= 0"),
        (
            &["--ros-args", "-p", "count:=1.5"][..],
            "expected a value of type integer",
        ),
        (
            &["--ros-args", "-p", "gian:=1.0"][..],
            "not a parameter of node probe",
        ),
        (&["--ros-args", "--bogus"][..], "unknown argument '--bogus'"),
    ] {
        let (mut child, lines) = spawn_child(args);
        let code = wait_exit(&mut child, Duration::from_secs(30));
        assert_eq!(code, Some(2), "{args:?}");
        let out: Vec<String> = lines.iter().collect(); // until the child's stdout closes
        assert!(
            out.iter()
                .any(|l| l.starts_with("PROBE ERROR") && l.contains(needle)),
            "{args:?}: {out:?}"
        );
    }
}

fn set_param(
    node: &RosNode,
    client: &ros2_client::Client<SetParametersRequest, SetParametersResponse>,
    name: &str,
    value: ParameterValue,
) -> (bool, String) {
    let req = SetParametersRequest {
        parameter: vec![Parameter {
            name: name.to_string(),
            value,
        }
        .into()],
    };
    let resp = smol::block_on(smol::future::or(
        async {
            client.wait_for_service(node.node()).await;
            client.async_call_service(req).await.ok()
        },
        async {
            smol::Timer::after(Duration::from_secs(20)).await;
            None
        },
    ))
    .expect("set_parameters timed out");
    let r = &resp.results[0];
    (r.successful, r.reason.clone())
}

#[test]
fn dds_round_trip_between_processes() {
    if skip() {
        return;
    }
    // Remapped topic, and an integer for the double parameter `gain`.
    let (mut child, lines) = spawn_child(&[
        "--ros-args",
        "-r",
        "joint_states:=/probe/joint_states",
        "-p",
        "gain:=2",
    ]);

    let cfg = DdsConfig {
        domain_id: DOMAIN,
        range: DiscoveryRange::Localhost,
        warnings: vec![],
    };
    let ctx = context_with(&cfg).unwrap();
    let args = ros_args::parse(&[], "probe_parent").unwrap();
    let mut node = RosNode::new(&ctx, NodeSpec::new("probe_parent"), &args).unwrap();
    let sub = node
        .subscription::<JointState>("/probe/joint_states", &joint_states_qos())
        .unwrap();
    let raw = node
        .raw_subscription(
            "/probe/joint_states",
            JointState::ROS_TYPE,
            &joint_states_qos(),
        )
        .unwrap();
    let cmd = node
        .raw_publisher(
            "/motor_voltages",
            Float64MultiArray::ROS_TYPE,
            &motor_voltages_qos(),
        )
        .unwrap();
    let svc_qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
    let set_client = node
        .node_mut()
        .create_client::<SetParametersRequest, SetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/probe", "set_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
            svc_qos.clone(),
            svc_qos,
        )
        .unwrap();

    let mut typed: BTreeMap<i64, JointState> = BTreeMap::new();
    let mut raws: BTreeMap<i64, Vec<u8>> = BTreeMap::new();
    let mut out: Vec<String> = Vec::new();
    let drain = |typed: &mut BTreeMap<i64, JointState>,
                 raws: &mut BTreeMap<i64, Vec<u8>>,
                 out: &mut Vec<String>| {
        while let Some((m, _)) = sub.take().unwrap() {
            typed.insert(m.header.stamp.as_nanos() / 1_000_000, m);
        }
        while let Some((m, info)) = raw.take().unwrap() {
            assert!(info.received_timestamp().is_some());
            let bytes = m.to_cdr_bytes();
            let js: JointState = msgs::from_cdr(&bytes).unwrap();
            raws.insert(js.header.stamp.as_nanos() / 1_000_000, bytes);
        }
        out.extend(lines.try_iter());
        std::thread::sleep(Duration::from_millis(5));
    };
    let gain_of = |m: &JointState| m.position[0] / -m.position[1];

    // Phase A: the child's messages arrive, with gain 2 (given as an integer).
    let end = Instant::now() + Duration::from_secs(40);
    while typed.len() < 20 && Instant::now() < end {
        drain(&mut typed, &mut raws, &mut out);
    }
    assert!(
        typed.len() >= 20,
        "only {} JointStates received; child said {out:?}",
        typed.len()
    );
    assert!(
        out.iter().any(|l| l == "PROBE READY /probe/joint_states"),
        "{out:?}"
    );
    for (k, m) in &typed {
        assert_eq!(m.name, ["joint1", "joint2"]);
        assert_eq!(m.position, [2.0 * *k as f64, -(*k as f64)]);
        assert_eq!(m.velocity, [0.5, 0.25]);
        assert_eq!(m.header.frame_id, "probe");
    }

    // Phase B: parameter services. Refused by our validator, refused by ros2-client's type
    // rule, then accepted and forwarded to the child's loop.
    let (ok, reason) = set_param(&node, &set_client, "gain", ParameterValue::Double(-1.0));
    assert!(!ok && reason.contains("gain must be >= 0"), "{reason}");
    let (ok, reason) = set_param(&node, &set_client, "gain", ParameterValue::Integer(3));
    assert!(!ok, "{reason}");
    let (ok, reason) = set_param(&node, &set_client, "gain", ParameterValue::Double(2.5));
    assert!(ok, "{reason}");
    let end = Instant::now() + Duration::from_secs(20);
    while !typed.values().any(|m| gain_of(m) == 2.5) && Instant::now() < end {
        drain(&mut typed, &mut raws, &mut out);
    }
    assert!(out.iter().any(|l| l == "PROBE PARAM gain 2.5"), "{out:?}");
    assert!(
        !out.iter().any(|l| l.contains("-1")),
        "a refused value reached the loop: {out:?}"
    );
    assert!(
        typed.values().any(|m| gain_of(m) == 2.5),
        "gain 2.5 never seen"
    );

    // Raw reception is byte-exact: the same bytes msgs::to_cdr makes of the decoded message.
    let mut both = 0;
    for (k, bytes) in &raws {
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        if let Some(m) = typed.get(k) {
            assert_eq!(&msgs::to_cdr(m).unwrap(), bytes, "stamp {k} ms");
            both += 1;
        }
    }
    assert!(both >= 10, "only {both} messages seen both raw and typed");

    // Phase C: a raw-published command reaches the child, which exits 0.
    let cmd_bytes = msgs::to_cdr(&Float64MultiArray::motor_voltages(&[1.5, -2.5])).unwrap();
    let end = Instant::now() + Duration::from_secs(30);
    let mut code = None;
    while code.is_none() && Instant::now() < end {
        match cmd.publish(RawMessage::from_cdr_bytes(&cmd_bytes).unwrap()) {
            Ok(()) | Err(RosError::WouldBlock) => {}
            Err(e) => panic!("raw publish: {e}"),
        }
        drain(&mut typed, &mut raws, &mut out);
        std::thread::sleep(Duration::from_millis(20));
        code = child.try_wait().unwrap().and_then(|s| s.code());
    }
    if code.is_none() {
        code = wait_exit(&mut child, Duration::from_secs(5));
    }
    std::thread::sleep(Duration::from_millis(100));
    out.extend(lines.try_iter());
    assert_eq!(code, Some(0), "child exit; it said {out:?}");
    assert!(out.iter().any(|l| l == "PROBE CMD [1.5, -2.5]"), "{out:?}");
    node.shutdown();
}

/// The trap of notes/ros2-client.md, reproduced: a matched reliable reader that stops
/// acknowledging (its process is stopped with SIGSTOP) fills the writer's send window (8192
/// samples in RustDDS 0.15). With `WhenFull::Fail` (our profiles) `publish` then returns
/// `WouldBlock` at once instead of waiting up to 100 ms per call. In its own DDS domain, so it
/// does not disturb the other test of this process.
#[test]
fn reliable_publish_does_not_block_when_the_reader_stalls() {
    if skip() {
        return;
    }
    const NB_DOMAIN: u16 = 43;
    let (mut child, lines) = spawn_child_in(NB_DOMAIN, &[], true);
    let cfg = DdsConfig {
        domain_id: NB_DOMAIN,
        range: DiscoveryRange::Localhost,
        warnings: vec![],
    };
    let ctx = context_with(&cfg).unwrap();
    let args = ros_args::parse(&[], "nb_parent").unwrap();
    let mut node = RosNode::new(&ctx, NodeSpec::new("nb_parent"), &args).unwrap();
    let publisher = node
        .publisher::<JointState>("/nb_test", &joint_states_qos())
        .unwrap();
    // For contrast, a writer with ros2-client's default: wait up to 100 ms when full.
    let waiting_qos = joint_states_qos().reliability_reliable(WhenFull::DEFAULT);
    let waiting = node
        .publisher::<JointState>("/nb_test", &waiting_qos)
        .unwrap();
    // With no reader at all a reliable volatile writer has no acknowledgement window: the only
    // refusal left is RustDDS's unsent backlog (samples admitted but not yet put on the wire
    // by its event loop, limit = the window), which a loaded machine can reach in a tight
    // loop. Such a refusal is transient: every one of 20 000 samples gets in on a retry.
    let lonely = node
        .publisher::<JointState>("/nb_nobody", &joint_states_qos())
        .unwrap();
    let lonely_end = Instant::now() + Duration::from_secs(60);
    let mut transient = 0u64;
    for i in 0..20_000 {
        loop {
            match write_result(lonely.publish(JointState::default())) {
                Ok(()) => break,
                Err(RosError::WouldBlock) if Instant::now() < lonely_end => {
                    transient += 1;
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => panic!("publish {i} without readers: {e} ({transient} refusals)"),
            }
        }
    }
    let end = Instant::now() + Duration::from_secs(30);
    while (publisher.get_subscription_count(node.node()) == 0
        || waiting.get_subscription_count(node.node()) == 0)
        && Instant::now() < end
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        publisher.get_subscription_count(node.node()) > 0,
        "reader never matched"
    );
    assert_eq!(
        lines.recv_timeout(Duration::from_secs(10)).unwrap(),
        "PROBE READY"
    );
    // A few samples while the reader is alive and acknowledging.
    for _ in 0..100 {
        write_result(publisher.publish(JointState::default())).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-STOP", &pid])
        .status()
        .unwrap()
        .success());

    let n = 12_000;
    let mut would_block = 0;
    let mut slowest = Duration::ZERO;
    let start = Instant::now();
    for _ in 0..n {
        let t = Instant::now();
        match write_result(publisher.publish(JointState::default())) {
            Ok(()) => {}
            Err(RosError::WouldBlock) => would_block += 1,
            Err(e) => panic!("publish: {e}"),
        }
        slowest = slowest.max(t.elapsed());
    }
    let total = start.elapsed();
    // The default writer: fill its window, then one more publish waits 100 ms and fails.
    let mut blocked = None;
    for _ in 0..n {
        let t = Instant::now();
        if let Err(RosError::WouldBlock) = write_result(waiting.publish(JointState::default())) {
            blocked = Some(t.elapsed());
            break;
        }
    }
    let _ = Command::new("kill").args(["-CONT", &pid]).status();
    let _ = Command::new("kill").args(["-TERM", &pid]).status();
    let code = wait_exit(&mut child, Duration::from_secs(20));
    eprintln!("20000 publishes without readers: {transient} transient refusals");
    eprintln!(
        "{n} publishes to a stalled reliable reader: {would_block} WouldBlock, total {total:?}, \
         slowest {slowest:?}; with WhenFull::DEFAULT a full window cost {blocked:?}"
    );
    // The window filled, so some publishes were refused ...
    assert!(would_block > 0, "the send window never filled");
    // ... and none waited: 100 ms per refused call would take minutes (generous bound: the
    // machine is shared, so no tight timing is asserted).
    assert!(total < Duration::from_secs(20), "{total:?}");
    // The default waits (a lower bound on time holds however loaded the machine is).
    let blocked = blocked.expect("the default writer's window never filled");
    assert!(blocked >= Duration::from_millis(90), "{blocked:?}");
    assert_eq!(code, Some(0), "listener exit");
    node.shutdown();
}
