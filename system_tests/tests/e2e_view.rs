//! `rodr-view` end to end against a client we did not write: Foxglove's npm packages
//! (`@foxglove/ws-protocol`, `@foxglove/rosmsg`, `@foxglove/rosmsg2-serialization`, installed by
//! `.ci/install_deps.sh` into interop/foxglove), driven by interop/foxglove/client.mjs. A bag
//! served with playback control, a live lockstep run beside a recorder (every message equal to
//! the recorded one, the derived error equal to the report's pairing, parameters set from the
//! client through the controller's validation), clients that never read or send garbage, and bad
//! input. The live test runs inside the loopback-only network namespace only.
#![allow(clippy::unwrap_used)]

use test_support::bag_tools::{start_recorder, wait_recorder_matched};
use test_support::lockstep_bag as lockstep;
use test_support::nodes as support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use bags::Bag;
use msgs::{Float64MultiArray, JointState};
use serde_json::Value;
use support::*;

/// A client queue deep enough for every message of a run: the checking client prints each one and
/// must not fall behind the server's bound (the default drops the oldest for a slow client).
const BACKLOG: &str = "1000000";

fn view() -> PathBuf {
    bin("rodr-view")
}

fn client_script() -> PathBuf {
    root().join("interop/foxglove/client.mjs")
}

/// A port nothing listens on now (the OS's choice, released).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Starts `rodr-view ARGS --address 127.0.0.1:PORT` and waits until it serves.
fn start_view(name: &str, args: &[&str], port: u16, domain: u32, dir: &Path) -> Proc {
    let addr = format!("127.0.0.1:{port}");
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--address", &addr]);
    let v = Proc::spawn(name, &view(), &all, domain, dir);
    wait_for(Duration::from_secs(60), &[&v], "rodr-view serving", || {
        v.stderr().contains("serving ")
    });
    v
}

/// Runs the client to its end; its JSON lines.
fn run_client(name: &str, port: u16, args: &[&str], dir: &Path, watch: &[&Proc]) -> Vec<Value> {
    let mut c = spawn_client(name, port, args, dir);
    let s = c.wait_watching(Duration::from_secs(180), watch);
    assert!(s.success(), "{name}: {s:?}\n{}", c.stderr());
    json_lines(&c.stdout())
}

fn spawn_client(name: &str, port: u16, args: &[&str], dir: &Path) -> Proc {
    let url = format!("ws://127.0.0.1:{port}");
    let script = client_script();
    let mut all = vec![script.to_str().unwrap(), "--url", &url];
    all.extend_from_slice(args);
    Proc::spawn(name, Path::new("node"), &all, 0, dir)
}

fn events<'a>(lines: &'a [Value], ev: &str) -> Vec<&'a Value> {
    lines.iter().filter(|l| l["ev"] == ev).collect()
}

fn msgs_on<'a>(lines: &'a [Value], topic: &str) -> Vec<&'a Value> {
    lines
        .iter()
        .filter(|l| l["ev"] == "msg" && l["topic"] == topic)
        .collect()
}

/// Every message the client decoded on the run's three topics equals the bag's, in order, with
/// none missing (the rate limit is off): positions and velocities of the joint states, the
/// commands, the references.
fn same_as_bag(lines: &[Value], bag: &Bag) {
    let states = bag.read_topic::<JointState>("/joint_states").unwrap();
    let got = msgs_on(lines, "/joint_states");
    assert_eq!(got.len(), states.len(), "joint states");
    for (g, (_, s)) in got.iter().zip(&states) {
        let m = &g["msg"];
        assert_eq!(stamp_ns(m), s.header.stamp.as_nanos());
        assert_eq!(f64s(&m["position"]), s.position);
        assert_eq!(f64s(&m["velocity"]), s.velocity);
    }
    let commands = bag
        .read_topic::<Float64MultiArray>("/motor_voltages")
        .unwrap();
    let got = msgs_on(lines, "/motor_voltages");
    assert_eq!(got.len(), commands.len(), "commands");
    for (g, (_, c)) in got.iter().zip(&commands) {
        assert_eq!(f64s(&g["msg"]["data"]), c.data);
    }
    let refs = bag
        .read_topic::<JointState>("/rodr_controller/reference")
        .unwrap();
    assert_eq!(
        msgs_on(lines, "/rodr_controller/reference").len(),
        refs.len()
    );
}

/// The derived error: one row per answered joint state, each P(q_d) − P(q) of the state and the
/// reference of the same stamp in the bag, as `rodr-bag report` pairs them; as many rows as the
/// report has samples, and the same largest norm.
fn derived_matches_report(lines: &[Value], bag: &Bag, link_m: [f64; 2]) {
    let stamp_of = |js: &JointState| js.header.stamp.as_nanos();
    let states: BTreeMap<i64, [f64; 2]> = bag
        .read_topic::<JointState>("/joint_states")
        .unwrap()
        .iter()
        .map(|(_, j)| (stamp_of(j), [j.position[0], j.position[1]]))
        .collect();
    let refs: Vec<(i64, [f64; 2])> = bag
        .read_topic::<JointState>("/rodr_controller/reference")
        .unwrap()
        .iter()
        .map(|(_, j)| (stamp_of(j), [j.position[0], j.position[1]]))
        .collect();
    let rows = msgs_on(lines, "/rodr_view/error");
    let report =
        bags::report::report(bag, &bags::report::ReportOptions::default(), &mut |_, _| {}).unwrap();
    assert_eq!(
        rows.len() as u64,
        report.summary.samples,
        "rows against the report's samples"
    );
    let commands = bag
        .read_topic::<Float64MultiArray>("/motor_voltages")
        .unwrap();
    let origin = refs[0].0;
    let mut max_norm = 0.0_f64;
    for (k, r) in rows.iter().enumerate() {
        let m = &r["msg"];
        let t_ns = origin + (m["t_s"].as_f64().unwrap() * 1e9).round() as i64;
        let q = states[&t_ns];
        let q_d = refs.iter().find(|(s, _)| *s == t_ns).unwrap().1;
        let fk =
            |q: [f64; 2]| arm_plant_sim::kinematics::forward(link_m, &nalgebra::Vector2::from(q));
        let e = fk(q_d) - fk(q);
        assert_eq!(f64s(&m["q_rad"]), q.to_vec());
        assert_eq!(f64s(&m["q_d_rad"]), q_d.to_vec());
        assert_eq!(m["norm_m"].as_f64().unwrap(), e.norm(), "at {t_ns}");
        assert_eq!(m["e_x_m"].as_f64().unwrap(), e[0]);
        // The command answering the state (lockstep: the k-th); the last state's is the one in
        // force when the run ended.
        if k + 1 < rows.len() {
            assert_eq!(f64s(&m["v_v"]), commands[k].1.data, "command of sample {k}");
        }
        max_norm = max_norm.max(e.norm());
    }
    assert_eq!(max_norm, report.summary.max_error_norm_m);
}

fn sim1(duration_s: f64) -> closed_loop::offline::Scenario {
    closed_loop::offline::scenario("paper-sim1")
        .unwrap()
        .with_duration(duration_s)
}

#[test]
fn a_bag_plays_seeks_and_keeps_its_parameters() {
    let dir = scratch("view-bag");
    let path = dir.join("run.mcap");
    lockstep::write(&path, &sim1(3.0), &lockstep::Synth::default());
    let bag = Bag::open(&path).unwrap();
    let port = free_port();
    let mut v = start_view(
        "view",
        &[
            path.to_str().unwrap(),
            "--rate-hz",
            "0",
            "--client-backlog",
            BACKLOG,
        ],
        port,
        0,
        &dir,
    );
    // Everything, at 4x, to the end.
    let lines = run_client(
        "all",
        port,
        &[
            "--play",
            "4",
            "--until-ended",
            "--dump",
            "*",
            "--get-params",
            "--set-after",
            "1:sigma_s=0.002",
        ],
        &dir,
        &[&v],
    );
    let adv = events(&lines, "advertise");
    let js = adv.iter().find(|a| a["topic"] == "/joint_states").unwrap();
    assert_eq!(js["encoding"], "cdr");
    assert_eq!(js["schema_name"], "sensor_msgs/msg/JointState");
    assert_eq!(js["schema_encoding"], "ros2msg");
    let summary = events(&lines, "summary")[0];
    assert_eq!(summary["decode_errors"], 0, "{summary}");
    assert_eq!(summary["ended"], true, "{summary}");
    same_as_bag(&lines, &bag);
    derived_matches_report(&lines, &bag, [1.0, 1.0]);
    // The recorded parameters, read-only.
    let params = events(&lines, "parameters");
    let all = params.iter().find(|p| p["id"] == "get-all").unwrap();
    let sigma = all["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "sigma_s")
        .unwrap();
    assert_eq!(sigma["value"].as_f64().unwrap(), 0.001);
    let statuses = events(&lines, "status");
    assert!(
        statuses
            .iter()
            .any(|s| s["level"] == 2 && s["message"].as_str().unwrap().contains("cannot be set")),
        "{statuses:?}"
    );

    // A seek to 60 % of the run lands there: after the seek's answer, the joint states start at
    // the first one logged at or after the time asked.
    let (start, end) = (bag.start_time_ns().unwrap(), bag.end_time_ns().unwrap());
    let to = start + (end - start) * 6 / 10;
    let seek = format!("200:{to}");
    let lines = run_client(
        "seek",
        port,
        &[
            "--play",
            "1",
            "--seek-after",
            &seek,
            "--dump",
            "/joint_states",
            "--seconds",
            "4",
        ],
        &dir,
        &[&v],
    );
    let at = lines
        .iter()
        .position(|l| l["ev"] == "playback_state" && l["did_seek"] == true)
        .unwrap_or_else(|| panic!("no seek answered: {lines:?}"));
    let seek_state = &lines[at];
    assert_eq!(seek_state["current_ns"].as_str().unwrap(), to.to_string());
    let after: Vec<u64> = lines[at..]
        .iter()
        .filter(|l| l["ev"] == "msg")
        .map(|l| l["t"].as_str().unwrap().parse().unwrap())
        .collect();
    let first_at_or_after = bag
        .messages_on(&["/joint_states"])
        .unwrap()
        .map(|m| m.unwrap().log_time_ns)
        .find(|&t| t >= to)
        .unwrap();
    // Messages queued before the seek may still arrive just after its answer; from the first one
    // at the new time on, playback goes on from there.
    let from = after.iter().position(|&t| t >= to).unwrap();
    assert_eq!(after[from], first_at_or_after);
    assert!(after[from..].windows(2).all(|w| w[0] <= w[1]));
    assert!(
        after.len() - from > 1000,
        "{} states after the seek",
        after.len() - from
    );
    v.interrupt(Duration::from_secs(30));
}

#[test]
fn bad_input_is_refused_with_exit_2() {
    let dir = scratch("view-bad-input");
    let run = |args: &[&str]| {
        let o = Command::new(view()).args(args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    // A port in use.
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = held.local_addr().unwrap().to_string();
    let bag = root().join("bags/sample/paper-sim1-5s.mcap");
    let (code, err) = run(&[bag.to_str().unwrap(), "--address", &addr]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains(&addr) && err.contains("WebSocket server"),
        "{err}"
    );
    // An unreadable bag.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not a bag at all").unwrap();
    let (code, err) = run(&[junk.to_str().unwrap(), "--address", "127.0.0.1:0"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("junk.mcap"), "{err}");
    let (code, err) = run(&[dir.join("missing.mcap").to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    // An unknown argument, a bad address, a bad rate.
    let (code, err) = run(&["--no-such-flag"]);
    assert_eq!(code, Some(2), "{err}");
    let (code, err) = run(&[bag.to_str().unwrap(), "--address", "localhost"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("HOST:PORT"), "{err}");
    let (code, err) = run(&[bag.to_str().unwrap(), "--rate-hz", "-1"]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn a_live_lockstep_run_reaches_the_client_whole_and_takes_its_parameters() {
    if !dds_allowed("a_live_lockstep_run_reaches_the_client_whole_and_takes_its_parameters") {
        return;
    }
    let domain = 201;
    let dir = scratch("view-live");
    let bag_path = dir.join("live.mcap");
    let mut rec = start_recorder(&bag_path, &["--scenario", "paper-sim1"], domain, &dir);
    let port = free_port();
    let mut v = start_view(
        "view",
        &["--rate-hz", "0", "--client-backlog", BACKLOG, "--reliable"],
        port,
        domain,
        &dir,
    );
    let mut ctl = sim_time_controller(domain, &dir);
    wait_recorder_matched(&rec, Duration::from_secs(60));
    wait_recorder_matched(&v, Duration::from_secs(60));
    wait_for(
        Duration::from_secs(60),
        &[&v, &ctl],
        "the view reads the controller's parameters",
        || v.stderr().contains("parameters of /rodr_controller read"),
    );
    // Clients that never read and that send garbage, beside the one that checks.
    let mut stalled = spawn_client_misbehaving("stalled", port, "stall", &dir);
    let mut garbage = spawn_client_misbehaving("garbage", port, "garbage", &dir);
    // The checking client: subscribes to everything; after 500 messages it sets the trajectory's
    // amplitude (settable) and σ (fixed after start: the controller refuses it, with its reason).
    let mut client = spawn_client(
        "client",
        port,
        &[
            "--dump",
            "*",
            "--set-after",
            "500:trajectory.amplitude_rad=[0.5,0.5]",
            "--set-after",
            "600:sigma_s=0.002",
            "--until-quiet",
            "5",
            "--seconds",
            "170",
        ],
        &dir,
    );
    wait_for(
        Duration::from_secs(60),
        &[&v, &client],
        "the client subscribes",
        || client.stdout().contains("\"/rosout\""),
    );
    std::thread::sleep(Duration::from_millis(500));
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &test_support::ros_args([
            "use_sim_time:=true",
            "duration_s:=5.0",
            "wait_for_readers:=3",
        ]),
        domain,
        &dir,
    );
    let s = plant.wait_watching(Duration::from_secs(150), &[&ctl, &v, &rec]);
    assert!(s.success(), "plant: {s:?}\n{}", plant.stderr());
    // The controller's stop (its 0 V hold) reaches the client too; then the run is quiet.
    ctl.interrupt(Duration::from_secs(30));
    let s = client.wait_watching(Duration::from_secs(60), &[&v]);
    assert!(s.success(), "client: {s:?}\n{}", client.stderr());
    assert!(!v.exited(), "the view died: {}", v.stderr());
    rec.interrupt(Duration::from_secs(60));
    stalled.kill();
    garbage.kill();
    assert!(
        stalled.stdout().contains("reading no more"),
        "{}",
        stalled.stderr()
    );
    assert!(
        garbage.stdout().contains("rounds of garbage sent"),
        "{}",
        garbage.stderr()
    );
    v.interrupt(Duration::from_secs(30));

    let lines = json_lines(&client.stdout());
    let bag = Bag::open(&bag_path).unwrap();
    assert_eq!(events(&lines, "summary")[0]["decode_errors"], 0);
    same_as_bag(&lines, &bag);
    derived_matches_report(&lines, &bag, [1.0, 1.0]);
    // The set went through the controller: announced on /parameter_events, and the reference
    // follows the new amplitude once the blend (trajectory.blend_s, 2 s) is over.
    let event = msgs_on(&lines, "/parameter_events")
        .into_iter()
        .find(|e| {
            e["msg"]["changed_parameters"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p["name"] == "trajectory.amplitude_rad")
        })
        .unwrap_or_else(|| panic!("no parameter event: {:?}", events(&lines, "status")));
    assert_eq!(event["msg"]["node"], "/rodr_controller");
    // The reference leaves the paper's trajectory (amplitude 1) at the sample the controller
    // took the change on, after the client asked for it, and follows amplitude 0.5 once the
    // blend is over.
    let refs = bag
        .read_topic::<JointState>("/rodr_controller/reference")
        .unwrap();
    let t0 = refs[0].1.header.stamp.as_nanos();
    let t_of = |r: &JointState| (r.header.stamp.as_nanos() - t0) as f64 * 1e-9;
    let cos = |t: f64| (2.0 * std::f64::consts::PI * 0.05 * t).cos();
    let changed_at = refs
        .iter()
        .position(|(_, r)| (r.position[0] - cos(t_of(r))).abs() > 1e-9)
        .unwrap_or_else(|| panic!("the reference never left amplitude 1"));
    let asked_at = lines
        .iter()
        .position(|l| l["ev"] == "set_request" && l["name"] == "trajectory.amplitude_rad")
        .unwrap();
    let refs_before_asking = msgs_on(&lines[..asked_at], "/rodr_controller/reference").len();
    assert!(
        changed_at >= refs_before_asking,
        "changed at sample {changed_at}, before the client asked (it had {refs_before_asking} references)"
    );
    let blend_samples = 2_000 + 1;
    let mut checked = 0;
    for (_, r) in &refs[changed_at + blend_samples..] {
        let t = t_of(r);
        let want = 0.5 * cos(t);
        assert!(
            (r.position[0] - want).abs() < 1e-9,
            "q_d at {t}: {} against {want}",
            r.position[0]
        );
        checked += 1;
    }
    assert!(
        checked > 1000,
        "{checked} references after the blend (changed at {changed_at})"
    );
    let answers = events(&lines, "parameters");
    assert!(
        answers
            .iter()
            .any(|p| p["id"] == "set-trajectory.amplitude_rad"
                && p["parameters"][0]["value"] == serde_json::json!([0.5, 0.5])),
        "{answers:?}"
    );
    let refused = events(&lines, "status")
        .into_iter()
        .find(|s| s["message"].as_str().unwrap().contains("sigma_s refused"))
        .unwrap_or_else(|| panic!("no refusal: {lines:?}"));
    assert_eq!(refused["level"], 2);
    let sigma = answers.iter().find(|p| p["id"] == "set-sigma_s").unwrap();
    assert_eq!(
        sigma["parameters"][0]["value"].as_f64().unwrap(),
        0.001,
        "{sigma}"
    );
}

/// A client that misbehaves (interop/foxglove/bad_client.mjs): `stall` subscribes to everything
/// and never reads again; `garbage` sends malformed and huge frames.
fn spawn_client_misbehaving(name: &str, port: u16, how: &str, dir: &Path) -> Proc {
    let url = format!("ws://127.0.0.1:{port}");
    let script = root().join("interop/foxglove/bad_client.mjs");
    Proc::spawn(
        name,
        Path::new("node"),
        &[script.to_str().unwrap(), &url, how],
        0,
        dir,
    )
}

/// Starts `launch_scripts/SCRIPT ARGS --view --view-address 127.0.0.1:PORT` (a free port) and
/// waits until it prints the view's address.
fn start_script_view(script: &str, args: &[&str], domain: u32, dir: &Path) -> (Proc, u16) {
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let mut all = args.to_vec();
    all.extend(["--view", "--view-address", &addr]);
    let sh = root().join("launch_scripts").join(script);
    let name = script.trim_end_matches(".sh");
    let p = Proc::spawn(name, &sh, &all, domain, dir);
    wait_for(
        Duration::from_secs(90),
        &[&p],
        "the script prints the view",
        || p.stdout().contains(&format!("ws://{addr}")),
    );
    (p, port)
}

/// Whether something listens on `port` of loopback.
fn listening(port: u16) -> bool {
    std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
}

#[test]
fn paper_sim_view_serves_the_run_and_ends_with_it() {
    if !dds_allowed("paper_sim_view_serves_the_run_and_ends_with_it") {
        return;
    }
    let dir = scratch("view-paper-sim");
    let out = dir.join("runs");
    let args = ["--duration", "20", "--out", out.to_str().unwrap()];
    let (mut p, port) = start_script_view("paper_sim.sh", &args, 202, &dir);
    // The default limit (200 Hz per channel) and the derived error, while the run goes on.
    let lines = run_client(
        "client",
        port,
        &[
            "--dump",
            "/joint_states",
            "--stop-after-count",
            "/rodr_view/error:100",
            "--seconds",
            "120",
        ],
        &dir,
        &[&p],
    );
    let states = msgs_on(&lines, "/joint_states");
    assert!(states.len() >= 50, "{} joint states", states.len());
    let t: Vec<f64> = states
        .iter()
        .map(|m| m["t"].as_str().unwrap().parse::<f64>().unwrap() * 1e-9)
        .collect();
    assert!(
        t.windows(2).all(|w| w[1] - w[0] >= 0.005 - 1e-6),
        "faster than 200 Hz: {:?}",
        t.windows(2).map(|w| w[1] - w[0]).fold(f64::MAX, f64::min)
    );
    let s = p.wait(Duration::from_secs(180));
    assert!(
        s.success(),
        "paper_sim.sh: {s:?}\n{}\n{}",
        p.stdout(),
        p.stderr()
    );
    assert!(!listening(port), "the view outlived the run");
    let run = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .next()
        .unwrap()
        .path();
    let view_log = std::fs::read_to_string(run.join("logs/view.err")).unwrap();
    assert!(view_log.contains("serving the live run"), "{view_log}");
}

#[test]
fn hardware_sh_view_shows_the_controller_and_stops_with_it() {
    if !dds_allowed("hardware_sh_view_shows_the_controller_and_stops_with_it") {
        return;
    }
    let dir = scratch("view-hardware");
    let params = root().join("launch_scripts/params/hardware-example.yaml");
    let args = ["--params-file", params.to_str().unwrap()];
    let (mut p, port) = start_script_view("hardware.sh", &args, 203, &dir);
    // The controller's parameters reach the viewer once the view has read them.
    let mut names = Vec::new();
    for _ in 0..30 {
        let lines = run_client(
            "client",
            port,
            &["--get-params", "--seconds", "2"],
            &dir,
            &[&p],
        );
        if let Some(p) = events(&lines, "parameters").first() {
            names = p["parameters"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x["name"].as_str().unwrap().to_owned())
                .collect();
            if !names.is_empty() {
                break;
            }
        }
    }
    assert!(names.iter().any(|n| n == "voltage_limit_v"), "{names:?}");
    Command::new("kill")
        .args(["-TERM", &p.pid.to_string()])
        .status()
        .unwrap();
    let s = p.wait(Duration::from_secs(60));
    assert_eq!(s.code(), Some(143), "{}", p.stderr());
    assert!(!listening(port), "the view outlived the script");
}

#[test]
fn many_clients_at_once_each_receive_the_run() {
    let dir = scratch("view-many");
    let path = dir.join("run.mcap");
    lockstep::write(&path, &sim1(30.0), &lockstep::Synth::default());
    let port = free_port();
    let mut v = start_view("view", &[path.to_str().unwrap(), "--play"], port, 0, &dir);
    // Eight clients at once, each to 300 joint states at the default 200 Hz limit.
    let mut clients: Vec<Proc> = (0..8)
        .map(|i| {
            spawn_client(
                &format!("client{i}"),
                port,
                &[
                    "--stop-after-count",
                    "/joint_states:300",
                    "--seconds",
                    "120",
                ],
                &dir,
            )
        })
        .collect();
    for c in &mut clients {
        let s = c.wait_watching(Duration::from_secs(150), &[&v]);
        assert!(s.success(), "{}: {s:?}\n{}", c.name, c.stderr());
        let lines = json_lines(&c.stdout());
        let summary = events(&lines, "summary")[0];
        assert_eq!(
            summary["counts"]["/joint_states"], 300,
            "{}: {summary}",
            c.name
        );
        assert_eq!(summary["decode_errors"], 0, "{}: {summary}", c.name);
    }
    assert!(!v.exited(), "the view died: {}", v.stderr());
    v.interrupt(Duration::from_secs(30));
}
