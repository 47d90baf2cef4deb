//! Golden bytes: each test fails when a message's encoding changes.
//! If the change is intended, bump the schema text (`schema.rs`), update
//! `PROTOCOL.md` and these bytes together.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic)]

use heapless::Vec;
use strider_shared::can::{Class, Segmenter, FD_MTU};
use strider_shared::envelope::{seal, unseal};
use strider_shared::gait::*;
use strider_shared::msg::*;
use strider_shared::schema::SCHEMA_HASH;
use strider_shared::{serial, MAX_ENVELOPE};

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect::<std::vec::Vec<_>>().join(" ")
}

fn body<T: serde::Serialize>(m: &T) -> String {
    let mut buf = [0u8; MAX_ENVELOPE];
    hex(postcard::to_slice(m, &mut buf).unwrap())
}

fn header() -> TableHeader {
    let mut limits = Vec::new();
    limits.push(JointLimits { q_min: -1.0, q_max: 1.0, qd_max: 10.0, tau_max: 20.0 }).unwrap();
    TableHeader {
        format_version: 1,
        schema_hash: 0x1234_5678,
        model_hash: 0xDEAD_BEEF,
        joint_names_hash: 300,
        joint_count: 1,
        foot_count: 4,
        sample_count: 200,
        period: 0.5,
        repeats: true,
        interpolation: Interpolation::CubicHermite,
        limits,
    }
}

fn sample() -> Sample {
    let mut joints = Vec::new();
    joints.push(JointSample { q: 0.5, qd: -1.0, tau_ff: 2.0, gains: None }).unwrap();
    joints.push(JointSample { q: 0.0, qd: 0.0, tau_ff: 0.0, gains: Some(Gains { kp: 100.0, kd: 1.0 }) }).unwrap();
    Sample { t: 0.25, contacts: 0b1001, joints }
}

macro_rules! golden {
    ($name:ident, $msg:expr, $hex:expr) => {
        #[test]
        fn $name() {
            let m = $msg;
            assert_eq!(body(&m), $hex, "encoding of {} changed", stringify!($name));
        }
    };
}

golden!(schema_hash, SCHEMA_HASH.to_le_bytes(), "0c 56 a7 c9");
golden!(host_get_identity, HostMsg::GetIdentity, "00");
golden!(host_begin, HostMsg::Begin { upload_id: 7, header: header() }, "01 07 01 f8 ac d1 91 01 ef fd b6 f5 0d ac 02 01 04 c8 01 00 00 00 3f 01 00 01 00 00 80 bf 00 00 80 3f 00 00 20 41 00 00 a0 41");
golden!(host_chunk, HostMsg::Chunk { upload_id: 7, first: 130, samples: { let mut v = Vec::new(); v.push(sample()).unwrap(); v } }, "02 07 82 01 01 00 00 80 3e 09 02 00 00 00 3f 00 00 80 bf 00 00 00 40 00 00 00 00 00 00 00 00 00 00 00 00 00 01 00 00 c8 42 00 00 80 3f");
golden!(host_commit, HostMsg::Commit { upload_id: 7, sample_count: 200, crc: 0xCAFE_F00D }, "03 07 c8 01 8d e0 fb d7 0c");
golden!(host_abort, HostMsg::Abort { upload_id: 7 }, "04 07");
golden!(host_start, HostMsg::Start, "05");
golden!(host_stop, HostMsg::Stop, "06");
golden!(host_hold, HostMsg::Hold, "07");
golden!(host_damp, HostMsg::Damp, "08");
golden!(host_set_gains, HostMsg::SetGains { kp: Vec::from_slice(&[50.0]).unwrap(), kd: Vec::from_slice(&[0.5]).unwrap() }, "09 01 00 00 48 42 01 00 00 00 3f");
golden!(host_set_law, HostMsg::SetLaw { law: ControlLaw::PdFeedForward }, "0f 00");
golden!(host_set_armature, HostMsg::SetArmature { armature: Vec::from_slice(&[1e-4]).unwrap() }, "0e 01 17 b7 d1 38");
golden!(host_heartbeat, HostMsg::Heartbeat { counter: 1000 }, "0a e8 07");
golden!(host_read_header, HostMsg::ReadHeader, "0b");
golden!(host_read_samples, HostMsg::ReadSamples { first: 8, count: 8 }, "0c 08 08");
golden!(host_get_status, HostMsg::GetStatus, "0d");
golden!(dev_ack, DevMsg::Ack { seq: 513 }, "00 81 04");
golden!(dev_refuse, DevMsg::Refuse { seq: 2, reason: Reason::JointLimit, sample: Some(17), joint: Some(3) }, "01 02 09 01 11 01 03");
golden!(dev_refuse_table, DevMsg::Refuse { seq: 2, reason: Reason::ModelMismatch, sample: None, joint: None }, "01 02 03 00 00");
golden!(dev_refuse_armature, DevMsg::Refuse { seq: 2, reason: Reason::BadArmature, sample: None, joint: Some(0) }, "01 02 15 00 01 00");
golden!(
    dev_telemetry,
    DevMsg::Telemetry(Telemetry {
        t_us: 1_000_000,
        mode: Mode::Running,
        fault: Fault::None,
        q: Vec::from_slice(&[0.5]).unwrap(),
        qd: Vec::from_slice(&[-1.0]).unwrap(),
        tau: Vec::from_slice(&[2.0]).unwrap(),
        tracking_error: Vec::from_slice(&[0.0]).unwrap(),
        stability_index: 1.0,
        transitions: 0,
        last_transition: None,
    }),
    "02 c0 84 3d 01 00 01 00 00 00 3f 01 00 00 80 bf 01 00 00 00 40 01 00 00 00 00 00 00 80 3f 00 00"
);
golden!(
    dev_telemetry_transition,
    DevMsg::Telemetry(Telemetry {
        t_us: 1_000_000,
        mode: Mode::Damping,
        fault: Fault::LinkTimeout,
        q: Vec::new(),
        qd: Vec::new(),
        tau: Vec::new(),
        tracking_error: Vec::new(),
        stability_index: 1.0,
        transitions: 3,
        last_transition: Some(Transition { t_us: 2000, from: Mode::Running, to: Mode::Damping, cause: TransitionCause::LinkTimeout }),
    }),
    "02 c0 84 3d 03 01 00 00 00 00 00 00 80 3f 03 01 d0 0f 01 03 04"
);
golden!(
    dev_identity,
    DevMsg::Identity {
        seq: 1,
        identity: Identity {
            firmware_version: [0, 1, 0],
            protocol_version: 1,
            format_version: 1,
            schema_hash: 0x1234_5678,
            model_hash: 0xDEAD_BEEF,
            joint_count: 12,
            max_joints: 12,
            max_feet: 4,
            max_samples: 256,
            max_chunk_samples: 8,
            max_body: 2112,
            watchdog_ms: 200,
        }
    },
    "03 01 00 01 00 01 01 f8 ac d1 91 01 ef fd b6 f5 0d 0c 0c 04 80 02 08 c0 10 c8 01"
);
golden!(dev_header, DevMsg::Header { seq: 3, id: TableId { upload_id: 7, crc: 1 }, header: header() }, "04 03 07 01 01 f8 ac d1 91 01 ef fd b6 f5 0d ac 02 01 04 c8 01 00 00 00 3f 01 00 01 00 00 80 bf 00 00 80 3f 00 00 20 41 00 00 a0 41");
golden!(dev_samples, DevMsg::Samples { seq: 4, first: 0, samples: { let mut v = Vec::new(); v.push(sample()).unwrap(); v } }, "05 04 00 01 00 00 80 3e 09 02 00 00 00 3f 00 00 80 bf 00 00 00 40 00 00 00 00 00 00 00 00 00 00 00 00 00 01 00 00 c8 42 00 00 80 3f");
golden!(
    dev_status,
    DevMsg::Status { seq: 5, status: Status { active: Some(TableId { upload_id: 7, crc: 1 }), pending: None, receiving: Some(8), received: 16 } },
    "06 05 01 07 01 00 01 08 10"
);

#[test]
fn envelope_and_frames() {
    let mut env = [0u8; MAX_ENVELOPE];
    let n = seal(0x0102, &HostMsg::Stop, &mut env).unwrap();
    assert_eq!(hex(&env[..n]), "02 01 06 08 99 bd 0c", "envelope of Stop changed");
    let mut ser = [0u8; 64];
    let m = serial::encode(&env[..n], &mut ser).unwrap();
    assert_eq!(hex(&ser[..m]), "08 02 01 06 08 99 bd 0c 00", "serial frame of Stop changed");
    let mut seg = Segmenter::new(&env[..n], 8).unwrap();
    let mut out = [0u8; FD_MTU];
    let mut frames = std::vec::Vec::new();
    while let Some(k) = seg.next_frame(&mut out) {
        frames.push(hex(&out[..k]));
    }
    assert_eq!(frames.join(" | "), "c0 02 01 06 08 99 bd 0c", "CAN frames of Stop changed");
    assert_eq!(Class::of_host(&HostMsg::Stop).id(0), 0x010);
    let (seq, back): (u16, HostMsg) = unseal(&env[..n]).unwrap();
    assert_eq!((seq, back), (0x0102, HostMsg::Stop));
}
