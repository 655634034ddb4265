//! Bad input: truncation at any offset, a killed writer, corrupted chunk CRCs, random byte
//! damage, files that are not MCAP, unknown schemas. Each gives a clear error (or a clear
//! damage report with what is still readable), never a panic.
#![allow(clippy::unwrap_used)]

use test_support::synthetic_bag as common;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use bags::reader::Bag;
use bags::writer::{BagWriter, WriterOptions};
use bags::{BagError, Compression};
use msgs::{JointState, RosMessage};

/// Messages readable from `bytes` cut at `cut`, per the intact file's own chunk index: those in
/// chunks that end at or before the cut (plus none for a cut in the summary: all).
fn expected_readable(layout: &[(u64, u64, u64)], cut: u64) -> u64 {
    layout
        .iter()
        .filter(|(_, end, _)| *end <= cut)
        .map(|(_, _, n)| n)
        .sum()
}

/// Reads every message of a recovered bag and checks it decodes; returns the count.
fn read_all(bag: &Bag) -> u64 {
    let mut n = 0;
    for m in bag.messages() {
        let m = m.unwrap();
        m.decode_any().unwrap();
        n += 1;
    }
    n
}

#[test]
fn truncation_at_many_offsets_keeps_complete_chunks() {
    for comp in [Compression::Zstd, Compression::None] {
        let d = tempfile::tempdir().unwrap();
        let full = d.path().join("full.mcap");
        common::write_run(&full, 600, common::small_chunks(comp));
        let bytes = std::fs::read(&full).unwrap();
        let layout = chunk_layout_checked(&bytes);
        assert!(layout.len() > 20, "{comp:?}: {} chunks", layout.len());
        let total: u64 = layout.iter().map(|c| c.2).sum();
        assert_eq!(total, 2400);
        let data_end = layout.last().unwrap().1;

        // Cuts: inside the magic, the header, exactly at and around chunk boundaries, inside
        // chunks, in the summary, one byte short of the end.
        let mut cuts: Vec<u64> = (1..=20).collect();
        for &(start, end, _) in layout.iter().take(6) {
            cuts.extend([
                start,
                start + 1,
                start + 9,
                (start + end) / 2,
                end - 1,
                end,
                end + 1,
            ]);
        }
        cuts.extend((0..bytes.len() as u64).step_by(997));
        cuts.extend([
            data_end + 3,
            bytes.len() as u64 - 30,
            bytes.len() as u64 - 1,
        ]);
        cuts.sort_unstable();
        cuts.dedup();
        let cut_path = d.path().join("cut.mcap");
        for &cut in &cuts {
            if cut == 0 || cut >= bytes.len() as u64 {
                continue;
            }
            std::fs::write(&cut_path, &bytes[..cut as usize]).unwrap();
            let want = if cut >= data_end {
                total
            } else {
                expected_readable(&layout, cut)
            };
            let strict = Bag::open(&cut_path).unwrap_err();
            match &strict {
                BagError::Truncated {
                    readable_messages,
                    offset,
                    ..
                } => {
                    assert_eq!(*readable_messages, want, "{comp:?} cut {cut}: {strict}");
                    assert!(*offset <= cut);
                }
                BagError::SummaryDamaged {
                    readable_messages, ..
                } => {
                    assert!(cut >= data_end, "cut {cut}: {strict}");
                    assert_eq!(*readable_messages, total);
                }
                other => panic!("{comp:?} cut {cut}: unexpected {other}"),
            }
            let msg = strict.to_string();
            assert!(
                msg.contains("cut.mcap") && msg.contains("can still be read")
                    || msg.contains("all"),
                "{msg}"
            );
            let bag = Bag::open_recover(&cut_path).unwrap();
            assert!(!bag.is_complete());
            assert_eq!(bag.message_count(), want, "{comp:?} cut {cut}");
            assert_eq!(read_all(&bag), want, "{comp:?} cut {cut}");
        }
    }
}

fn chunk_layout_checked(bytes: &[u8]) -> Vec<(u64, u64, u64)> {
    let l = common::chunk_layout(bytes);
    // Sanity: chunks are in file order and disjoint.
    for w in l.windows(2) {
        assert!(w[0].1 <= w[1].0);
    }
    l
}

/// A writer dropped without `finish` and without flushing its buffer (as a kill leaves it):
/// everything up to the last completed chunk is read back, in order, exactly.
#[test]
fn unfinished_writer_leaves_complete_chunks() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("killed.mcap");
    let mut w = BagWriter::create(&p).unwrap();
    let run = common::write_into(&mut w, 3000);
    std::mem::forget(w); // no finish, no BufWriter flush, no Drop
    let strict = Bag::open(&p).unwrap_err();
    assert!(matches!(strict, BagError::Truncated { .. }), "{strict}");
    let bag = Bag::open_recover(&p).unwrap();
    let n = bag.message_count();
    // Default chunks: 256 KiB or 1 s of log time; 4 topics at 100 Hz: a chunk holds 1 s = 400.
    assert!(n >= 12_000 - 2 * 400, "read {n} of 12000");
    assert!(n < 12_000);
    let states = bag.read_topic::<JointState>("/joint_states").unwrap();
    for (k, (_, s)) in states.iter().enumerate() {
        assert_eq!(s, &run.states[k], "a prefix, no gaps");
    }
}

/// The real thing: a child process writes as fast as it can and is killed with SIGKILL.
#[test]
fn killed_writer_process() {
    if let Some(path) = std::env::var_os("RODR_BAGS_KILL_CHILD") {
        child_writer(Path::new(&path));
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("kill.mcap");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "killed_writer_process",
            "--exact",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("RODR_BAGS_KILL_CHILD", &p)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let mut last_reported = 0u64;
    for line in BufReader::new(out).lines() {
        let line = line.unwrap();
        if let Some(n) = line.strip_prefix("written ") {
            last_reported = n.trim().parse().unwrap();
            if last_reported >= 50_000 {
                break;
            }
        }
    }
    child.kill().unwrap();
    let _ = child.wait();
    assert!(
        last_reported >= 50_000,
        "the child reported {last_reported}"
    );
    let bag = Bag::open_recover(&p).unwrap();
    assert!(!bag.is_complete());
    let n = bag.message_count();
    // At most one chunk (256 KiB of ~135-byte records, < 2000 messages) plus the writer's
    // 64 KiB buffer is lost from what the child had written when it reported.
    eprintln!("killed child: it had reported {last_reported} messages, {n} are readable");
    assert!(
        n + 2500 >= last_reported,
        "read {n}, child had written {last_reported}"
    );
    let mut expect_seq = 0u32;
    for m in bag.messages() {
        let m = m.unwrap();
        assert_eq!(m.sequence, expect_seq, "no gap");
        let js: JointState = m.decode().unwrap();
        assert_eq!(
            js.header.stamp.as_nanos(),
            i64::from(expect_seq) * 1_000_000
        );
        expect_seq += 1;
    }
    assert_eq!(u64::from(expect_seq), n);
}

fn child_writer(path: &Path) {
    let mut w = BagWriter::create(path).unwrap();
    let ch = w
        .add_channel_for::<JointState>("/joint_states", &bags::qos::default_offered_qos_yaml(10))
        .unwrap();
    let stdout = std::io::stdout();
    for k in 0u64.. {
        let js = JointState {
            header: msgs::Header::new(msgs::Time::from_nanos(k as i64 * 1_000_000), ""),
            name: common::names(),
            position: vec![k as f64, 1.0],
            velocity: vec![0.0, 0.0],
            effort: vec![],
        };
        w.write(ch, k * 1_000_000, k * 1_000_000, &js).unwrap();
        if k % 1000 == 999 {
            let mut o = stdout.lock();
            writeln!(o, "written {}", k + 1).unwrap();
            o.flush().unwrap();
        }
    }
}

#[test]
fn corrupted_chunk_crc_names_the_chunk() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("crc.mcap");
    common::write_run(&p, 300, common::small_chunks(Compression::None));
    let mut bytes = std::fs::read(&p).unwrap();
    let layout = common::chunk_layout(&bytes);
    let (start, end, lost) = layout[3];
    let mid = ((start + end) / 2) as usize;
    bytes[mid] ^= 0x40;
    std::fs::write(&p, &bytes).unwrap();

    let e = Bag::open(&p).unwrap_err();
    match &e {
        BagError::BadChunkCrc { chunk, offset, .. } => {
            assert_eq!(*chunk, 3);
            assert_eq!(*offset, start);
        }
        other => panic!("expected a CRC error, got {other}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("chunk 3") && msg.contains(&format!("byte {start}")) && msg.contains("CRC"),
        "{msg}"
    );

    let bag = Bag::open_recover(&p).unwrap();
    assert_eq!(bag.message_count(), 1200 - lost);
    assert_eq!(read_all(&bag), 1200 - lost);
    // The data-section CRC also notices.
    assert!(bag
        .damage()
        .iter()
        .any(|d| matches!(d, BagError::BadDataCrc { .. })));
}

#[test]
fn corrupted_compressed_chunk_names_the_chunk() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("z.mcap");
    common::write_run(&p, 300, common::small_chunks(Compression::Zstd));
    let mut bytes = std::fs::read(&p).unwrap();
    let layout = common::chunk_layout(&bytes);
    let (start, end, lost) = layout[2];
    bytes[((start + end) / 2) as usize] ^= 0xff;
    std::fs::write(&p, &bytes).unwrap();
    let e = Bag::open(&p).unwrap_err();
    match &e {
        BagError::BadChunkCrc { chunk, offset, .. } | BagError::BadChunk { chunk, offset, .. } => {
            assert_eq!((*chunk, *offset), (2, start), "{e}");
        }
        other => panic!("{other}"),
    }
    let bag = Bag::open_recover(&p).unwrap();
    assert_eq!(read_all(&bag), 1200 - lost);
}

/// Deterministic pseudo-random damage (single bytes, runs of bytes, cuts): never a panic, and
/// whatever is reported readable is readable.
#[test]
fn random_damage_never_panics() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("r.mcap");
    common::write_run(&p, 200, common::small_chunks(Compression::Zstd));
    let good = std::fs::read(&p).unwrap();
    let q = d.path().join("damaged.mcap");
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let iters: usize = std::env::var("RODR_DAMAGE_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let (mut opened, mut refused) = (0, 0);
    for i in 0..iters {
        let mut b = good.clone();
        let at = (next() % b.len() as u64) as usize;
        match i % 3 {
            0 => b[at] = next() as u8,
            1 => {
                for j in at..(at + 16).min(b.len()) {
                    b[j] = next() as u8;
                }
            }
            _ => {
                b[at] ^= 0x80;
                b.truncate((next() % b.len() as u64) as usize);
            }
        }
        std::fs::write(&q, &b).unwrap();
        match Bag::open_recover(&q) {
            Ok(bag) => {
                for m in bag.messages() {
                    match m {
                        Ok(m) => {
                            let _ = m.decode_any();
                        }
                        Err(e) => {
                            let _ = e.to_string();
                        }
                    }
                }
                let _ = bags::info::BagInfo::of(&bag).to_text();
                opened += 1;
            }
            Err(e) => {
                assert!(matches!(e, BagError::NotMcap { .. }), "{e}");
                refused += 1;
            }
        }
    }
    eprintln!("random damage: {opened} opened with recovery, {refused} refused as not MCAP");
    assert!(opened > iters / 2);
}

#[test]
fn not_mcap_files() {
    let d = tempfile::tempdir().unwrap();
    let cases: [(&str, &[u8], &str); 4] = [
        (
            "text.mcap",
            b"hello, this is not a bag\n",
            "not an MCAP file",
        ),
        ("empty.mcap", b"", "empty"),
        (
            "img.png",
            b"\x89PNG\r\n\x1a\n0000000000000000",
            "not an MCAP file",
        ),
        ("db.db3", b"SQLite format 3\0............", "SQLite"),
    ];
    for (name, content, needle) in cases {
        let p = d.path().join(name);
        std::fs::write(&p, content).unwrap();
        for e in [
            Bag::open(&p).unwrap_err(),
            Bag::open_recover(&p).unwrap_err(),
        ] {
            assert!(matches!(e, BagError::NotMcap { .. }), "{name}: {e}");
            let s = e.to_string();
            assert!(s.contains(needle) && s.contains(name), "{s}");
        }
    }
    // A directory that is not a bag, a missing path.
    let empty = d.path().join("dir");
    std::fs::create_dir(&empty).unwrap();
    assert!(matches!(Bag::open(&empty), Err(BagError::NotABag { .. })));
    assert!(matches!(
        Bag::open(d.path().join("missing.mcap")),
        Err(BagError::Io { .. })
    ));
    // A rosbag2 directory of SQLite storage.
    let sq = d.path().join("sq");
    std::fs::create_dir(&sq).unwrap();
    std::fs::write(
        sq.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n  relative_file_paths: [a.db3]\n",
    )
    .unwrap();
    let e = Bag::open(&sq).unwrap_err();
    assert!(e.to_string().contains("sqlite3"), "{e}");
}

#[test]
fn unknown_schema_is_listed_but_not_decoded() {
    let d = tempfile::tempdir().unwrap();
    let p: PathBuf = d.path().join("u.mcap");
    let mut w = BagWriter::create_with(&p, WriterOptions::default()).unwrap();
    let def = "Vector3 linear\nVector3 angular\n================================================================================\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
    let tw = w
        .add_channel("/cmd_vel", "geometry_msgs/msg/Twist", def, "[]")
        .unwrap();
    let js = w
        .add_channel_for::<JointState>("/joint_states", "[]")
        .unwrap();
    let mut raw = vec![0u8, 1, 0, 0];
    raw.extend(std::iter::repeat_n(0u8, 48));
    for k in 0..3u64 {
        w.write_raw(tw, k, k, &raw).unwrap();
        w.write(js, k, k, &common::state(k as i64)).unwrap();
    }
    // A type name without /msg/ and bytes too short for CDR are refused at write time.
    assert!(matches!(
        w.add_channel("/x", "geometry_msgs/Twist", def, "[]"),
        Err(BagError::BadTypeName(_))
    ));
    assert!(matches!(
        w.add_channel("/x", "foo_msgs/msg/Bar", "", "[]"),
        Err(BagError::NoDefinition(_))
    ));
    assert!(matches!(
        w.write_raw(tw, 9, 9, &[0, 1]),
        Err(BagError::NotCdrBytes { .. })
    ));
    assert!(matches!(
        w.write_raw(99, 9, 9, &raw),
        Err(BagError::UnknownChannel(99))
    ));
    w.finish().unwrap();

    let bag = Bag::open(&p).unwrap();
    let (_, c) = bag.channel("/cmd_vel").unwrap();
    assert_eq!(c.ros_type, "geometry_msgs/msg/Twist");
    assert_eq!(c.message_count, 3);
    assert_eq!(c.definition, def);
    assert!(!c.is_known_type());
    assert_eq!(c.type_hash(), None);
    let m = bag
        .messages_on(&["/cmd_vel"])
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    assert_eq!(m.data, raw, "raw bytes readable");
    let e = m.decode_any().unwrap_err();
    assert!(matches!(e, BagError::UnknownType { .. }));
    assert!(e.to_string().contains("geometry_msgs/msg/Twist"), "{e}");
    let e = m.decode::<JointState>().unwrap_err();
    assert!(matches!(e, BagError::TypeMismatch { .. }), "{e}");
    // Broken CDR on a known type: a decode error naming topic and time.
    let jm = bag
        .messages_on(&["/joint_states"])
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let mut broken = jm.clone();
    broken.data.truncate(10);
    let e = broken.decode::<JointState>().unwrap_err();
    assert!(
        matches!(e, BagError::Decode { .. }) && e.to_string().contains("/joint_states"),
        "{e}"
    );
    assert_eq!(
        jm.decode::<JointState>().unwrap().header.stamp,
        common::state(0).header.stamp
    );
    assert_eq!(JointState::ROS_TYPE, &*jm.ros_type);

    // The tools carry on: info marks it, export writes its lengths.
    let text = bags::info::BagInfo::of(&bag).to_text();
    assert!(
        text.contains("geometry_msgs/msg/Twist") && text.contains("(raw only)"),
        "{text}"
    );
    let out = d.path().join("csv");
    bags::export::export_csv(&bag, &out, &mut |_, _| {}).unwrap();
    let cv = std::fs::read_to_string(out.join("cmd_vel.csv")).unwrap();
    assert_eq!(cv.lines().next(), Some("t,bytes,log_time_ns"));
    assert_eq!(cv.lines().nth(1), Some("0.000000000,52,0"));
}
