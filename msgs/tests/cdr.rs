//! CDR encoding and decoding against hand-computed bytes and hostile input.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use byteorder::BigEndian;
use msgs::*;

fn time() -> Time {
    Time::new(1_700_000_000, 123_456_789)
}

fn header() -> Header {
    Header::new(time(), "base_link")
}

fn joint_state() -> JointState {
    JointState {
        header: header(),
        name: vec!["joint1".into(), "joint2".into()],
        position: vec![0.0, std::f64::consts::FRAC_PI_2],
        velocity: vec![-0.25, 1e-9],
        effort: vec![],
    }
}

fn param_value() -> ParameterValueMsg {
    ParameterValueMsg {
        r#type: ParameterValueMsg::PARAMETER_DOUBLE_ARRAY,
        bool_value: true,
        integer_value: -7,
        double_value: 0.001,
        string_value: "harmonic".into(),
        byte_array_value: vec![1, 2, 3],
        bool_array_value: vec![true, false, true],
        integer_array_value: vec![i64::MIN, 0, i64::MAX],
        double_array_value: vec![1e8, 1e8, 1e8, 1e8],
        string_array_value: vec!["joint1".into(), "".into(), "joint2".into()],
    }
}

fn parameter_event() -> ParameterEvent {
    ParameterEvent {
        stamp: time(),
        node: "/rodr_controller".into(),
        new_parameters: vec![Parameter {
            name: "sigma_s".into(),
            value: ParameterValueMsg::double(0.001),
        }],
        changed_parameters: vec![
            Parameter {
                name: "lq.q_diag".into(),
                value: param_value(),
            },
            Parameter {
                name: "use_sim_time".into(),
                value: ParameterValueMsg::bool(true),
            },
        ],
        deleted_parameters: vec![],
    }
}

fn log() -> Log {
    Log {
        stamp: time(),
        level: Log::WARN,
        name: "rodr_controller".into(),
        msg: "state timeout: commanding 0 V".into(),
        file: "main.rs".into(),
        function: "control_loop".into(),
        line: 42,
    }
}

/// Round trip in both byte orders, then every truncated prefix must fail.
fn check<T: RosMessage>(m: &T) {
    let le = to_cdr(m).unwrap();
    assert_eq!(&le[..4], &CDR_LE_HEADER, "{}", T::ROS_TYPE);
    assert_eq!(&from_cdr::<T>(&le).unwrap(), m, "{} LE", T::ROS_TYPE);

    let mut be = vec![0x00, 0x00, 0x00, 0x00];
    be.extend(cdr_encoding::to_vec::<T, BigEndian>(m).unwrap());
    assert_eq!(&from_cdr::<T>(&be).unwrap(), m, "{} BE", T::ROS_TYPE);

    for bytes in [&le, &be] {
        for n in 0..bytes.len() {
            assert!(
                from_cdr::<T>(&bytes[..n]).is_err(),
                "{}: prefix of {n}/{} bytes decoded",
                T::ROS_TYPE,
                bytes.len()
            );
        }
    }
}

#[test]
fn round_trip_every_type() {
    check(&time());
    check(&Time::new(-5, 999_999_999));
    check(&header());
    check(&joint_state());
    check(&JointState {
        effort: vec![0.5, -0.5],
        ..joint_state()
    });
    check(&MultiArrayDimension {
        label: "motor".into(),
        size: 2,
        stride: 2,
    });
    check(&Float64MultiArray::motor_voltages(&[12.5, -40.0]).layout);
    check(&Float64MultiArray::motor_voltages(&[12.5, -40.0]));
    check(&Clock { clock: time() });
    check(&param_value());
    check(&ParameterValueMsg::string("waypoints"));
    check(&Parameter {
        name: "trajectory.kind".into(),
        value: ParameterValueMsg::integer(3),
    });
    check(&parameter_event());
    check(&log());
    check(&Point {
        x: 1.0,
        y: -1.0,
        z: 0.0,
    });
    check(&PointStamped {
        header: header(),
        point: Point {
            x: 1.0,
            y: 1.0,
            z: 0.0,
        },
    });
}

#[test]
fn joint_state_exact_bytes() {
    let m = JointState {
        header: Header::new(Time::new(1, 2), ""),
        name: vec!["joint1".into()],
        position: vec![1.5],
        velocity: vec![-2.0],
        effort: vec![],
    };
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        0x00, 0x01, 0x00, 0x00,             // encapsulation CDR_LE; body offsets below
        0x01, 0x00, 0x00, 0x00,             //  0: stamp.sec = 1
        0x02, 0x00, 0x00, 0x00,             //  4: stamp.nanosec = 2
        0x01, 0x00, 0x00, 0x00,             //  8: frame_id length 1 (just the NUL)
        0x00, 0x00, 0x00, 0x00,             // 12: NUL, 3 bytes padding to 16
        0x01, 0x00, 0x00, 0x00,             // 16: name: 1 element
        0x07, 0x00, 0x00, 0x00,             // 20: length 7
        b'j', b'o', b'i', b'n', b't', b'1', 0x00, // 24: "joint1\0"
        0x00,                               // 31: padding to 32
        0x01, 0x00, 0x00, 0x00,             // 32: position: 1 element
        0x00, 0x00, 0x00, 0x00,             // 36: padding to 40 (8-aligned from the body start)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f, // 40: 1.5
        0x01, 0x00, 0x00, 0x00,             // 48: velocity: 1 element
        0x00, 0x00, 0x00, 0x00,             // 52: padding to 56
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, // 56: -2.0
        0x00, 0x00, 0x00, 0x00,             // 64: effort: empty
    ];
    assert_eq!(to_cdr(&m).unwrap(), expected);
    assert_eq!(from_cdr::<JointState>(&expected).unwrap(), m);
}

#[test]
fn motor_voltages_exact_bytes() {
    let m = Float64MultiArray::motor_voltages(&[1.0, -1.0]);
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        0x00, 0x01, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x00,                         //  0: dim: 1 element
        0x06, 0x00, 0x00, 0x00,                         //  4: label length 6
        b'm', b'o', b't', b'o', b'r', 0x00, 0x00, 0x00, //  8: "motor\0", padding to 16
        0x02, 0x00, 0x00, 0x00,                         // 16: size 2
        0x02, 0x00, 0x00, 0x00,                         // 20: stride 2
        0x00, 0x00, 0x00, 0x00,                         // 24: data_offset 0
        0x02, 0x00, 0x00, 0x00,                         // 28: data: 2 elements (8-aligned at 32)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // 32: 1.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0xbf, // 40: -1.0
    ];
    assert_eq!(to_cdr(&m).unwrap(), expected);
}

#[test]
fn big_endian_clock_by_hand() {
    let bytes = [0x00, 0x00, 0x00, 0x00, 0, 0, 0, 3, 0, 0, 0x01, 0x02];
    assert_eq!(
        from_cdr::<Clock>(&bytes).unwrap(),
        Clock {
            clock: Time::new(3, 0x0102)
        }
    );
}

#[test]
fn rejects_bad_headers_and_trailing_garbage() {
    let good = to_cdr(&Clock { clock: time() }).unwrap();
    assert!(matches!(
        from_cdr::<Clock>(&good[..3]),
        Err(MsgError::TooShort { len: 3 })
    ));
    for kind in [
        [0x00, 0x02],
        [0x00, 0x03],
        [0x00, 0x07],
        [0x00, 0x0b],
        [0x01, 0x01],
    ] {
        let mut bad = good.clone();
        bad[..2].copy_from_slice(&kind);
        assert!(matches!(
            from_cdr::<Clock>(&bad),
            Err(MsgError::UnsupportedEncapsulation(k)) if k == kind
        ));
    }
    // Up to 3 bytes of padding are accepted (some writers pad to 4), more are not.
    let mut padded = good.clone();
    padded.extend([0, 0, 0]);
    assert!(from_cdr::<Clock>(&padded).is_ok());
    padded.push(0);
    assert!(matches!(
        from_cdr::<Clock>(&padded),
        Err(MsgError::TrailingBytes { extra: 4, .. })
    ));
    // A bool must be 0 or 1.
    let mut pv = to_cdr(&ParameterValueMsg::bool(true)).unwrap();
    assert_eq!(pv[5], 1);
    pv[5] = 2;
    assert!(from_cdr::<ParameterValueMsg>(&pv).is_err());
    // Strings must be UTF-8.
    let mut h = to_cdr(&Header::new(Time::ZERO, "ab")).unwrap();
    h[16] = 0xff;
    assert!(from_cdr::<Header>(&h).is_err());
}

#[test]
fn bogus_huge_lengths_fail_fast() {
    let start = Instant::now();
    let mut prefix = CDR_LE_HEADER.to_vec();
    prefix.extend([1, 0, 0, 0, 2, 0, 0, 0]); // stamp
                                             // frame_id length 0xffff_ffff
    let mut m = prefix.clone();
    m.extend([0xff; 4]);
    m.extend([b'x'; 16]);
    assert!(from_cdr::<JointState>(&m).is_err());
    // empty frame_id, then name count 0xffff_ffff with a few bytes after it
    prefix.extend([1, 0, 0, 0, 0, 0, 0, 0]);
    let mut m = prefix.clone();
    m.extend([0xff; 4]);
    m.extend([0; 12]);
    assert!(from_cdr::<JointState>(&m).is_err());
    // no names, position count 0xffff_fffe followed by 3 doubles
    let mut m = prefix.clone();
    m.extend([0, 0, 0, 0, 0xfe, 0xff, 0xff, 0xff]);
    m.extend([0; 24]);
    assert!(from_cdr::<JointState>(&m).is_err());
    // ParameterEvent with a huge parameter count
    let mut m = CDR_LE_HEADER.to_vec();
    m.extend([0; 8]);
    m.extend([1, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0xff, 0x7f]);
    m.extend([0; 40]);
    assert!(from_cdr::<ParameterEvent>(&m).is_err());
    assert!(start.elapsed() < Duration::from_secs(1));
}

/// Deterministic xorshift, so a failure reproduces.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

fn decode_all(bytes: &[u8]) {
    let _ = from_cdr::<Time>(bytes);
    let _ = from_cdr::<Header>(bytes);
    let _ = from_cdr::<JointState>(bytes);
    let _ = from_cdr::<MultiArrayLayout>(bytes);
    let _ = from_cdr::<Float64MultiArray>(bytes);
    let _ = from_cdr::<Clock>(bytes);
    let _ = from_cdr::<ParameterValueMsg>(bytes);
    let _ = from_cdr::<Parameter>(bytes);
    let _ = from_cdr::<ParameterEvent>(bytes);
    let _ = from_cdr::<Log>(bytes);
    let _ = from_cdr::<PointStamped>(bytes);
}

#[test]
fn garbage_and_mutations_never_panic() {
    let start = Instant::now();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let seeds = [
        to_cdr(&joint_state()).unwrap(),
        to_cdr(&parameter_event()).unwrap(),
        to_cdr(&log()).unwrap(),
        to_cdr(&Float64MultiArray::motor_voltages(&[1.0, 2.0])).unwrap(),
    ];
    for i in 0..20_000 {
        let bytes = if i % 2 == 0 {
            let len = (rng.next() % 160) as usize;
            let mut b = CDR_LE_HEADER.to_vec();
            b.extend((0..len).map(|_| {
                // Small values are more likely to look like plausible lengths.
                let r = rng.next();
                if r.is_multiple_of(3) {
                    (r >> 8) as u8 & 0x0f
                } else {
                    (r >> 8) as u8
                }
            }));
            if i % 4 == 0 {
                b[1] = 0; // big endian
            }
            b
        } else {
            let mut b = seeds[(rng.next() % seeds.len() as u64) as usize].clone();
            for _ in 0..1 + rng.next() % 4 {
                let at = 4 + (rng.next() as usize % (b.len() - 4));
                b[at] = rng.next() as u8;
            }
            let keep = b.len() - (rng.next() as usize % 8);
            b.truncate(keep);
            b
        };
        decode_all(&bytes);
    }
    assert!(start.elapsed() < Duration::from_secs(20));
}

#[test]
fn the_allocation_free_messages_have_the_owned_messages_bytes() {
    let names: std::sync::Arc<[String]> = vec!["joint1".to_string(), "j2".to_string()].into();
    for (i, v) in [
        [0.0, -0.0],
        [40.0, -40.0],
        [1.25e-7, 3.5],
        [f64::MIN_POSITIVE, -123.456],
    ]
    .into_iter()
    .enumerate()
    {
        let volts = MotorVoltages2(v);
        assert_eq!(
            to_cdr(&volts).unwrap(),
            to_cdr(&Float64MultiArray::motor_voltages(&v)).unwrap(),
            "{v:?}"
        );
        let reference = JointState2 {
            stamp: Time::new(17 + i as i32, 999_999_999 - i as u32),
            names: names.clone(),
            position: v,
            velocity: [v[1], v[0] * 0.5],
        };
        let owned = reference.to_joint_state();
        assert_eq!(owned.name, ["joint1", "j2"]);
        assert_eq!(
            to_cdr(&reference).unwrap(),
            to_cdr(&owned).unwrap(),
            "{v:?}"
        );
        // And they read back as the owned types.
        let back: JointState = from_cdr(&to_cdr(&reference).unwrap()).unwrap();
        assert_eq!(back, owned);
    }
}
