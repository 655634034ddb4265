//! Write throughput of JointState-size messages (two joints with efforts: 116 bytes of CDR).
//!
//! `cargo bench -p bags --bench write_throughput` (criterion reports elements/s = messages/s).
//! In memory for each compression, and to a file (zstd, the default).

use std::io::Cursor;

use bags::qos::default_offered_qos_yaml;
use bags::writer::{BagWriter, Compression, WriterOptions};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use msgs::{Header, JointState, RosMessage, Time};

const N: u64 = 20_000;

fn joint_state_bytes() -> Vec<u8> {
    let js = JointState {
        header: Header::new(Time::new(12, 345_000_000), ""),
        name: vec!["joint1".into(), "joint2".into()],
        position: vec![0.1, 0.2],
        velocity: vec![0.3, 0.4],
        effort: vec![0.5, 0.6],
    };
    msgs::to_cdr(&js).expect("encode")
}

fn write_n(compression: Compression, data: &[u8]) -> u64 {
    let w = BagWriter::new(
        Cursor::new(Vec::with_capacity(8 << 20)),
        "bench",
        options(compression),
    )
    .expect("writer");
    fill(w, data)
}

fn options(compression: Compression) -> WriterOptions {
    WriterOptions {
        compression,
        ..WriterOptions::default()
    }
}

fn fill<W: std::io::Write + std::io::Seek>(mut w: BagWriter<W>, data: &[u8]) -> u64 {
    let ch = w
        .add_channel(
            "/joint_states",
            JointState::ROS_TYPE,
            JointState::DEFINITION,
            &default_offered_qos_yaml(10),
        )
        .expect("channel");
    for k in 0..N {
        let t = k * 1_000_000;
        w.write_raw(ch, t, t, data).expect("write");
    }
    w.finish().expect("finish").messages
}

fn bench(c: &mut Criterion) {
    let data = joint_state_bytes();
    let mut g = c.benchmark_group("write_joint_state");
    g.throughput(Throughput::Elements(N));
    g.sample_size(20);
    for (name, comp) in [
        ("zstd", Compression::Zstd),
        ("lz4", Compression::Lz4),
        ("none", Compression::None),
    ] {
        g.bench_function(format!("{name}_{}B", data.len()), |b| {
            b.iter(|| write_n(comp, &data))
        });
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bench.mcap");
    g.bench_function(format!("zstd_file_{}B", data.len()), |b| {
        b.iter(|| {
            let w = BagWriter::create_with(&path, options(Compression::Zstd)).expect("create");
            fill(w, &data)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
