//! Unit tests of the link end, driven through envelopes as the transports do.

extern crate std;
use std::vec::Vec as StdVec;

use heapless::Vec;
use strider_shared::envelope::{seal, unseal};
use strider_shared::gait::*;
use strider_shared::msg::*;
use strider_shared::schema::SCHEMA_HASH;
use strider_shared::{FORMAT_VERSION, MAX_ENVELOPE, MAX_JOINTS};

use super::*;

const LIM: JointLimits = JointLimits { q_min: -2.0, q_max: 2.0, qd_max: 20.0, tau_max: 40.0 };

fn config() -> LinkConfig {
    LinkConfig { model_hash: 0xABCD, joint_count: 12, actuator_limits: [LIM; MAX_JOINTS], watchdog_us: 100_000, firmware_version: [0, 1, 0] }
}

fn table(n: u16) -> GaitTable {
    let header = TableHeader {
        format_version: FORMAT_VERSION,
        schema_hash: SCHEMA_HASH,
        model_hash: 0xABCD,
        joint_names_hash: 1,
        joint_count: 12,
        foot_count: 4,
        sample_count: n,
        period: 1.0,
        repeats: true,
        interpolation: Interpolation::CubicHermite,
        limits: Vec::from_slice(&[LIM; 12]).unwrap(),
    };
    let mut samples = Vec::new();
    for i in 0..n {
        let t = f32::from(i) / f32::from(n);
        let joints = (0..12).map(|j| JointSample { q: (t + j as f32).sin(), qd: 0.5, tau_ff: 1.0, gains: None }).collect();
        samples.push(Sample { t, contacts: (i % 16) as u8, joints }).unwrap();
    }
    GaitTable { header, samples }
}

struct Rig {
    link: std::boxed::Box<Link>,
    seq: u16,
    now: u64,
}

impl Rig {
    fn new() -> Self {
        Rig { link: std::boxed::Box::new(Link::new(config())), seq: 0, now: 0 }
    }
    fn send(&mut self, m: &HostMsg) -> StdVec<DevMsg> {
        let mut buf = [0u8; MAX_ENVELOPE];
        let n = seal(self.seq, m, &mut buf).unwrap();
        self.seq += 1;
        self.link.handle_envelope(self.now, &buf[..n]);
        let mut out = StdVec::new();
        while let Some((_, n)) = self.link.poll_outgoing(&mut buf) {
            out.push(unseal::<DevMsg>(&buf[..n]).unwrap().1);
        }
        out
    }
    fn one(&mut self, m: &HostMsg) -> DevMsg {
        let mut r = self.send(m);
        assert_eq!(r.len(), 1, "{r:?}");
        r.pop().unwrap()
    }
    fn upload(&mut self, id: u16, t: &GaitTable) -> StdVec<DevMsg> {
        let mut replies = StdVec::new();
        replies.push(self.one(&HostMsg::Begin { upload_id: id, header: t.header.clone() }));
        for (k, c) in t.samples.chunks(8).enumerate() {
            let samples = Vec::from_slice(c).unwrap();
            replies.push(self.one(&HostMsg::Chunk { upload_id: id, first: (k * 8) as u16, samples }));
        }
        let crc = samples_crc(t.samples.iter()).unwrap();
        replies.push(self.one(&HostMsg::Commit { upload_id: id, sample_count: t.samples.len() as u16, crc }));
        replies
    }
}

fn is_ack(m: &DevMsg) -> bool {
    matches!(m, DevMsg::Ack { .. })
}

fn reason(m: &DevMsg) -> Option<(Reason, Option<u16>, Option<u8>)> {
    match m {
        DevMsg::Refuse { reason, sample, joint, .. } => Some((*reason, *sample, *joint)),
        _ => None,
    }
}

#[test]
fn upload_activates_only_at_boundary() {
    let mut r = Rig::new();
    let t = table(200);
    assert!(r.upload(1, &t).iter().all(is_ack));
    assert!(r.link.active_table().is_none(), "not before the boundary");
    assert!(r.link.status().pending.is_some());
    let id = r.link.take_pending_at_boundary().unwrap();
    assert_eq!(id.upload_id, 1);
    assert_eq!(r.link.active_table(), Some(&t));
    assert_eq!(r.link.take_pending_at_boundary(), None);
}

#[test]
fn second_upload_does_not_touch_running_table() {
    let mut r = Rig::new();
    let a = table(200);
    r.upload(1, &a);
    r.link.take_pending_at_boundary();
    let mut b = table(100);
    b.samples[3].joints[0].q = 0.0;
    // Half an upload, then abort: the running table stays.
    r.one(&HostMsg::Begin { upload_id: 2, header: b.header.clone() });
    r.one(&HostMsg::Chunk { upload_id: 2, first: 0, samples: Vec::from_slice(&b.samples[..8]).unwrap() });
    assert_eq!(r.link.active_table(), Some(&a));
    assert!(is_ack(&r.one(&HostMsg::Abort { upload_id: 2 })));
    assert_eq!(r.link.take_pending_at_boundary(), None);
    assert_eq!(r.link.active_table(), Some(&a));
    // A whole second upload replaces it at the boundary.
    assert!(r.upload(3, &b).iter().all(is_ack));
    assert_eq!(r.link.active_table(), Some(&a));
    r.link.take_pending_at_boundary();
    assert_eq!(r.link.active_table(), Some(&b));
}

#[test]
fn bad_tables_are_refused_with_reason() {
    type Case = (fn(&mut GaitTable), Reason, Option<u16>, Option<u8>);
    let cases: [Case; 6] = [
        (|t| t.samples[5].joints[2].qd = f32::NAN, Reason::NotFinite, Some(5), Some(2)),
        (|t| t.samples[17].joints[3].q = 2.5, Reason::JointLimit, Some(17), Some(3)),
        (|t| t.samples[9].joints[1].tau_ff = -41.0, Reason::TorqueLimit, Some(9), Some(1)),
        (|t| t.samples[40].t = t.samples[39].t, Reason::TimeNotMonotonic, Some(40), None),
        (|t| t.header.model_hash = 1, Reason::ModelMismatch, None, None),
        (|t| t.header.sample_count = 300, Reason::OverCapacity, None, None),
    ];
    for (k, (spoil, want, sample, joint)) in cases.into_iter().enumerate() {
        let mut r = Rig::new();
        let good = table(64);
        r.upload(1, &good);
        r.link.take_pending_at_boundary();
        let mut t = table(64);
        spoil(&mut t);
        let replies = r.upload(10 + k as u16, &t);
        let first = replies.iter().find_map(reason).unwrap();
        assert_eq!(first, (want, sample, joint), "case {k}");
        // The commit is refused too, and nothing becomes active.
        assert!(reason(replies.last().unwrap()).is_some(), "case {k}: commit must be refused");
        assert_eq!(r.link.take_pending_at_boundary(), None);
        assert_eq!(r.link.active_table(), Some(&good));
    }
}

#[test]
fn incomplete_or_crc_mismatch_is_refused() {
    let mut r = Rig::new();
    let t = table(32);
    r.one(&HostMsg::Begin { upload_id: 5, header: t.header.clone() });
    r.one(&HostMsg::Chunk { upload_id: 5, first: 0, samples: Vec::from_slice(&t.samples[..8]).unwrap() });
    let crc = samples_crc(t.samples.iter()).unwrap();
    let m = r.one(&HostMsg::Commit { upload_id: 5, sample_count: 32, crc });
    assert_eq!(reason(&m), Some((Reason::Incomplete, Some(8), None)));
    for k in 1..4 {
        r.one(&HostMsg::Chunk { upload_id: 5, first: k * 8, samples: Vec::from_slice(&t.samples[k as usize * 8..][..8]).unwrap() });
    }
    let m = r.one(&HostMsg::Commit { upload_id: 5, sample_count: 32, crc: crc ^ 1 });
    assert_eq!(reason(&m), Some((Reason::CrcMismatch, None, None)));
    assert!(is_ack(&r.one(&HostMsg::Commit { upload_id: 5, sample_count: 32, crc })));
    assert!(is_ack(&r.one(&HostMsg::Commit { upload_id: 5, sample_count: 32, crc })), "a repeated commit is acked");
    // While pending, a new upload must wait.
    let m = r.one(&HostMsg::Begin { upload_id: 6, header: t.header.clone() });
    assert_eq!(reason(&m), Some((Reason::Busy, None, None)));
}

#[test]
fn repeated_begin_keeps_chunks() {
    let mut r = Rig::new();
    let t = table(16);
    r.one(&HostMsg::Begin { upload_id: 5, header: t.header.clone() });
    r.one(&HostMsg::Chunk { upload_id: 5, first: 0, samples: Vec::from_slice(&t.samples[..8]).unwrap() });
    r.one(&HostMsg::Begin { upload_id: 5, header: t.header.clone() });
    assert_eq!(r.link.status().received, 8);
}

#[test]
fn watchdog_reports_damping_and_drops_upload() {
    let mut r = Rig::new();
    assert_eq!(r.link.health(0), LinkHealth::NeverSeen);
    let t = table(16);
    r.one(&HostMsg::Begin { upload_id: 5, header: t.header.clone() });
    assert!(!r.link.must_damp(100_000));
    assert!(r.link.must_damp(100_001));
    assert_eq!(r.link.status().receiving, None);
    r.now = 200_000;
    r.one(&HostMsg::Heartbeat { counter: 1 });
    assert!(!r.link.must_damp(200_000));
}

#[test]
fn commands_and_queries() {
    let mut r = Rig::new();
    assert_eq!(reason(&r.one(&HostMsg::Start)), Some((Reason::NoTable, None, None)));
    let t = table(16);
    r.upload(1, &t);
    r.link.take_pending_at_boundary();
    assert!(is_ack(&r.one(&HostMsg::Start)));
    assert!(is_ack(&r.one(&HostMsg::Damp)));
    assert_eq!(r.link.take_command(), Some(Command::Start));
    assert_eq!(r.link.take_command(), Some(Command::Damp));
    assert_eq!(r.link.take_command(), None);
    match r.one(&HostMsg::ReadSamples { first: 8, count: 8 }) {
        DevMsg::Samples { first: 8, samples, .. } => assert_eq!(&samples[..], &t.samples[8..16]),
        m => panic!("{m:?}"),
    }
    match r.one(&HostMsg::GetIdentity) {
        DevMsg::Identity { identity, .. } => assert_eq!(identity.model_hash, 0xABCD),
        m => panic!("{m:?}"),
    }
    let tel = Telemetry { t_us: 1, mode: Mode::Running, fault: Fault::None, q: Vec::new(), qd: Vec::new(), tau: Vec::new(), tracking_error: Vec::new(), stability_index: 0.5, transitions: 0, last_transition: None };
    r.link.send_telemetry(tel.clone());
    let mut buf = [0u8; MAX_ENVELOPE];
    let (class, n) = r.link.poll_outgoing(&mut buf).unwrap();
    assert_eq!(class, strider_shared::can::Class::Telemetry);
    assert_eq!(unseal::<DevMsg>(&buf[..n]).unwrap().1, DevMsg::Telemetry(tel));
}

#[test]
fn garbage_envelopes_never_panic() {
    let mut r = Rig::new();
    let mut x: u32 = 12345;
    for len in 0..600 {
        let bytes: StdVec<u8> = (0..len).map(|_| { x = x.wrapping_mul(1_103_515_245).wrapping_add(12345); (x >> 16) as u8 }).collect();
        r.link.handle_envelope(0, &bytes);
        let mut s = serial::SerialEnd::new();
        s.receive(&mut r.link, 0, &bytes);
        let mut c = can::CanEnd::new(0, true);
        c.receive_frame(&mut r.link, 0, 0x300, &bytes[..bytes.len().min(64)]);
    }
    let mut buf = [0u8; MAX_ENVELOPE];
    while r.link.poll_outgoing(&mut buf).is_some() {}
}

#[test]
fn late_begin_of_a_committed_upload_is_harmless() {
    let mut r = Rig::new();
    let t = table(16);
    assert!(r.upload(1, &t).iter().all(is_ack));
    r.link.take_pending_at_boundary();
    assert!(is_ack(&r.one(&HostMsg::Begin { upload_id: 1, header: t.header.clone() })));
    assert_eq!(r.link.status().receiving, None);
    assert_eq!(r.link.active_table(), Some(&t));
}

#[test]
fn set_armature_is_checked_then_queued() {
    let mut r = Rig::new();
    let arm = |v: &[f32]| HostMsg::SetArmature { armature: Vec::from_slice(v).unwrap() };
    let mut good = [1e-4f32; 12];
    good[11] = MAX_ARMATURE;
    assert!(is_ack(&r.one(&arm(&good))));
    assert_eq!(r.link.take_command(), Some(Command::SetArmature { armature: Vec::from_slice(&good).unwrap() }));
    // refused, and nothing reaches the control loop
    assert_eq!(reason(&r.one(&arm(&[1e-4; 11]))), Some((Reason::JointCount, None, None)));
    let mut bad = [1e-4f32; 12];
    bad[3] = f32::NAN;
    assert_eq!(reason(&r.one(&arm(&bad))), Some((Reason::NotFinite, None, Some(3))));
    bad[3] = -1e-6;
    assert_eq!(reason(&r.one(&arm(&bad))), Some((Reason::BadArmature, None, Some(3))));
    bad[3] = MAX_ARMATURE * 1.01;
    assert_eq!(reason(&r.one(&arm(&bad))), Some((Reason::BadArmature, None, Some(3))));
    bad[3] = f32::INFINITY;
    assert_eq!(reason(&r.one(&arm(&bad))), Some((Reason::NotFinite, None, Some(3))));
    assert_eq!(r.link.take_command(), None);
}

#[test]
fn set_law_is_queued() {
    let mut r = Rig::new();
    assert!(is_ack(&r.one(&HostMsg::SetLaw { law: ControlLaw::PdFeedForward })));
    assert_eq!(r.link.take_command(), Some(Command::SetLaw(ControlLaw::PdFeedForward)));
    assert_eq!(r.link.take_command(), None);
}
