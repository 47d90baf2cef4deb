//! The onboard controller through the real firmware link: every mode
//! transition, NaN injection, the watchdog, a table switch only at a cycle
//! boundary, and the two torque laws on the standing quadruped.

use heapless::Vec as HVec;
use strider_firmware::control::mode::{CauseExt, ControlMode};
use strider_firmware::control::{quadruped, quadruped_controller, quadruped_link_config, ControlConfig, Law, Measurement, QuadrupedController};
use strider_firmware::link::Link;
use strider_shared::envelope::{seal, unseal};
use strider_shared::gait::{samples_crc, GaitTable, Interpolation, JointSample, Sample, TableHeader};
use strider_shared::msg::{DevMsg, Fault, HostMsg, Mode, TransitionCause};
use strider_shared::schema::SCHEMA_HASH;
use strider_shared::{FORMAT_VERSION, MAX_ENVELOPE};

const NV: usize = quadruped::NV;
const WATCHDOG_US: u64 = 50_000;

struct Rig {
    link: Box<Link>,
    ctl: QuadrupedController,
    seq: u16,
    t_us: u64,
}

fn standing_q() -> [f32; NV] {
    let mut q = [0.0f32; NV];
    q[2] = quadruped::STANDING_HEIGHT as f32;
    q[6..].copy_from_slice(&quadruped::standing_joint_angles());
    q
}

fn table(period: f32, samples: usize, repeats: bool, offset: f32) -> GaitTable {
    let cfg = quadruped_link_config(WATCHDOG_US, [0, 1, 0]).unwrap();
    let q0 = quadruped::standing_joint_angles();
    let mut s: HVec<Sample, { strider_shared::MAX_SAMPLES }> = HVec::new();
    for k in 0..samples {
        let t = period * k as f32 / samples as f32;
        let w = 2.0 * std::f32::consts::PI / period;
        let mut joints = HVec::new();
        for (j, q) in q0.iter().enumerate() {
            // a small flexion wave on the hips, the rest still
            let (a, b) = if j % 3 == 1 { (offset * (w * t).sin(), offset * w * (w * t).cos()) } else { (0.0, 0.0) };
            joints.push(JointSample { q: q + a, qd: b, tau_ff: 0.0, gains: None }).unwrap();
        }
        s.push(Sample { t, contacts: 0b1111, joints }).unwrap();
    }
    let header = TableHeader {
        format_version: FORMAT_VERSION,
        schema_hash: SCHEMA_HASH,
        model_hash: cfg.model_hash,
        joint_names_hash: 0,
        joint_count: 12,
        foot_count: 4,
        sample_count: samples as u16,
        period,
        repeats,
        interpolation: Interpolation::CubicHermite,
        limits: HVec::from_slice(&cfg.actuator_limits).unwrap(),
    };
    GaitTable { header, samples: s }
}

impl Rig {
    fn new(law: Law) -> Self {
        let cfg = quadruped_link_config(WATCHDOG_US, [0, 1, 0]).unwrap();
        let mut ctl = quadruped_controller(None).unwrap();
        ctl.set_law(law);
        Rig { link: Box::new(Link::new(cfg)), ctl, seq: 0, t_us: 0 }
    }
    fn with_config(f: impl FnOnce(&mut ControlConfig)) -> Self {
        let cfg = quadruped_link_config(WATCHDOG_US, [0, 1, 0]).unwrap();
        let model = quadruped::model::<f32>().unwrap();
        let mut c = ControlConfig::for_model(&model);
        f(&mut c);
        let ctl = quadruped_controller(Some(c)).unwrap();
        Rig { link: Box::new(Link::new(cfg)), ctl, seq: 0, t_us: 0 }
    }

    /// Sends a message; returns the replies it caused (telemetry dropped).
    fn send(&mut self, msg: &HostMsg) -> Vec<DevMsg> {
        let mut buf = [0u8; MAX_ENVELOPE];
        let n = seal(self.seq, msg, &mut buf).unwrap();
        self.seq = self.seq.wrapping_add(1);
        self.link.handle_envelope(self.t_us, &buf[..n]);
        let mut out = Vec::new();
        let mut o = [0u8; MAX_ENVELOPE];
        while let Some((_, n)) = self.link.poll_outgoing(&mut o) {
            let (_, m): (u16, DevMsg) = unseal(&o[..n]).unwrap();
            if !matches!(m, DevMsg::Telemetry(_)) {
                out.push(m);
            }
        }
        out
    }

    fn upload(&mut self, id: u16, t: &GaitTable) -> Vec<DevMsg> {
        let mut r = self.send(&HostMsg::Begin { upload_id: id, header: t.header.clone() });
        for (k, c) in t.samples.chunks(8).enumerate() {
            r.extend(self.send(&HostMsg::Chunk { upload_id: id, first: (k * 8) as u16, samples: HVec::from_slice(c).unwrap() }));
        }
        let crc = samples_crc(t.samples.iter()).unwrap();
        r.extend(self.send(&HostMsg::Commit { upload_id: id, sample_count: t.header.sample_count, crc }));
        r
    }

    fn step_with(&mut self, m: Measurement<NV>) -> strider_firmware::control::StepOutput {
        let out = self.ctl.step(self.link.as_mut(), &m).clone();
        self.t_us += 1000;
        out
    }
    fn step(&mut self) -> strider_firmware::control::StepOutput {
        self.step_with(Measurement::at_rest(self.t_us, standing_q()))
    }
    fn heartbeat(&mut self) {
        let _ = self.send(&HostMsg::Heartbeat { counter: 0 });
    }
    fn last_cause(&self) -> Option<TransitionCause> {
        self.ctl.transitions().last().map(|t| t.cause)
    }
}

fn all_acked(r: &[DevMsg]) -> bool {
    r.iter().all(|m| matches!(m, DevMsg::Ack { .. }))
}

#[test]
fn transition_table_is_the_documented_one() {
    use ControlMode::*;
    let modes = [Idle, Hold, Track, Damp, Fault];
    let causes = [
        TransitionCause::Start,
        TransitionCause::Hold,
        TransitionCause::Damp,
        TransitionCause::Stop,
        TransitionCause::LinkTimeout,
        TransitionCause::Tilt,
        TransitionCause::Unstable,
        TransitionCause::JointLimit,
        TransitionCause::NotFinite,
        TransitionCause::OutOfRange,
        TransitionCause::SensorLost,
        TransitionCause::Internal,
        TransitionCause::TableEnded,
    ];
    // rows: causes; columns: Idle, Hold, Track, Damp, Fault (None: no transition)
    let n = None;
    let table: [[Option<ControlMode>; 5]; 13] = [
        [Some(Track), Some(Track), n, Some(Track), n],
        [Some(Hold), n, Some(Hold), Some(Hold), n],
        [Some(Damp), Some(Damp), Some(Damp), n, Some(Damp)],
        [n, Some(Idle), Some(Idle), Some(Idle), Some(Idle)],
        [n, Some(Damp), Some(Damp), n, n],
        [n, Some(Damp), Some(Damp), n, n],
        [n, Some(Damp), Some(Damp), n, n],
        [n, Some(Damp), Some(Damp), n, n],
        [Some(Damp), Some(Damp), Some(Damp), n, n],
        [Some(Damp), Some(Damp), Some(Damp), n, n],
        [n, n, n, Some(Fault), n],
        [Some(Fault), Some(Fault), Some(Fault), Some(Fault), n],
        [n, n, Some(Hold), n, n],
    ];
    for (c, row) in causes.iter().zip(table) {
        for (m, want) in modes.iter().zip(row) {
            assert_eq!(m.next(*c), want, "{m:?} on {c:?}");
        }
    }
    // safety causes carry a wire fault code, commands do not
    assert_eq!(TransitionCause::LinkTimeout.fault(), strider_shared::msg::Fault::LinkTimeout);
    assert_eq!(TransitionCause::Tilt.fault(), strider_shared::msg::Fault::Unstable);
    assert_eq!(TransitionCause::Start.fault(), strider_shared::msg::Fault::None);
    assert_eq!(ControlMode::Fault.wire(), Mode::Fault);
    for m in modes {
        assert_eq!(ControlMode::from_wire(m.wire()), Some(m));
    }
    // the cause keeps what the fault code merges
    assert_ne!(TransitionCause::Tilt, TransitionCause::Unstable);
    assert_eq!(TransitionCause::OutOfRange.fault(), TransitionCause::NotFinite.fault());
    assert!(TransitionCause::SensorLost.is_fault() && !TransitionCause::TableEnded.is_fault());
}

#[test]
fn commands_walk_every_command_transition() {
    let mut r = Rig::new(Law::ComputedTorque);
    assert_eq!(r.step().mode, ControlMode::Idle);
    assert_eq!(r.step().tau, [0.0; 12], "idle: no torque");
    // Start without a table: the link refuses it
    let refused = r.send(&HostMsg::Start);
    assert!(matches!(refused[..], [DevMsg::Refuse { .. }]), "{refused:?}");
    assert!(all_acked(&r.upload(1, &table(0.2, 20, true, 0.05))));
    let out = r.step();
    assert!(out.activated.is_some(), "not tracking: any step is a boundary");
    let expect = |r: &mut Rig, msg: HostMsg, mode: ControlMode, cause: TransitionCause| {
        assert!(all_acked(&r.send(&msg)));
        let out = r.step();
        assert_eq!(out.mode, mode, "{msg:?}");
        assert_eq!(out.transitions.last().map(|t| t.cause), Some(cause), "{msg:?}");
        out
    };
    expect(&mut r, HostMsg::Hold, ControlMode::Hold, TransitionCause::Hold);
    expect(&mut r, HostMsg::Start, ControlMode::Track, TransitionCause::Start);
    let out = expect(&mut r, HostMsg::Hold, ControlMode::Hold, TransitionCause::Hold);
    assert!(out.tau.iter().all(|t| t.is_finite()) && out.tau.iter().any(|t| *t != 0.0), "hold carries the weight");
    expect(&mut r, HostMsg::Damp, ControlMode::Damp, TransitionCause::Damp);
    expect(&mut r, HostMsg::Stop, ControlMode::Idle, TransitionCause::Stop);
    expect(&mut r, HostMsg::Damp, ControlMode::Damp, TransitionCause::Damp);
    expect(&mut r, HostMsg::Start, ControlMode::Track, TransitionCause::Start);
    expect(&mut r, HostMsg::Stop, ControlMode::Idle, TransitionCause::Stop);
    expect(&mut r, HostMsg::Start, ControlMode::Track, TransitionCause::Start);
    expect(&mut r, HostMsg::Damp, ControlMode::Damp, TransitionCause::Damp);
    expect(&mut r, HostMsg::Hold, ControlMode::Hold, TransitionCause::Hold);
    expect(&mut r, HostMsg::Stop, ControlMode::Idle, TransitionCause::Stop);
    // not allowed: Stop in Idle is counted, no transition
    let before = r.ctl.stats().refused_commands;
    assert!(all_acked(&r.send(&HostMsg::Stop)));
    assert!(r.step().transitions.is_empty());
    assert_eq!(r.ctl.stats().refused_commands, before + 1);
    // every transition is in the log and went out in telemetry
    assert!(r.ctl.stats().transitions >= 12);
}

#[test]
fn telemetry_reports_mode_and_fault_of_a_transition() {
    let mut r = Rig::new(Law::ComputedTorque);
    r.upload(1, &table(0.2, 20, true, 0.0));
    r.step();
    r.send(&HostMsg::Start);
    let _ = r.ctl.step(r.link.as_mut(), &Measurement::at_rest(r.t_us, standing_q()));
    let mut o = [0u8; MAX_ENVELOPE];
    let mut seen = None;
    while let Some((_, n)) = r.link.poll_outgoing(&mut o) {
        if let (_, DevMsg::Telemetry(t)) = unseal::<DevMsg>(&o[..n]).unwrap() {
            seen = Some(t);
        }
    }
    let t = seen.expect("telemetry at the transition step");
    assert_eq!((t.mode, t.fault), (Mode::Running, Fault::None));
    assert!(t.stability_index.is_finite(), "S_H on four feet: {}", t.stability_index);
    // the transition itself, with its cause, and the count since boot
    let start = t.last_transition.expect("the Start transition in telemetry");
    assert_eq!((start.to, start.cause), (Mode::Running, TransitionCause::Start));
    assert_eq!(t.transitions, r.ctl.stats().transitions);
    let count = t.transitions;
    // an injected NaN: damping with fault NotFinite on the wire
    let mut q = standing_q();
    q[8] = f32::NAN;
    let _ = r.ctl.step(r.link.as_mut(), &Measurement::at_rest(r.t_us + 1000, q));
    let mut seen = None;
    while let Some((_, n)) = r.link.poll_outgoing(&mut o) {
        if let (_, DevMsg::Telemetry(t)) = unseal::<DevMsg>(&o[..n]).unwrap() {
            seen = Some(t);
        }
    }
    let t = seen.expect("telemetry at the transition step");
    assert_eq!((t.mode, t.fault), (Mode::Damping, Fault::NotFinite));
    let nan = t.last_transition.expect("the NaN transition in telemetry");
    assert_eq!((nan.from, nan.to, nan.cause), (Mode::Running, Mode::Damping, TransitionCause::NotFinite));
    assert_eq!(t.transitions, count + 1);
}

fn tracking_rig() -> Rig {
    tracking_rig_with(0.05)
}

fn tracking_rig_with(offset: f32) -> Rig {
    let mut r = Rig::new(Law::ComputedTorque);
    assert!(all_acked(&r.upload(1, &table(0.2, 20, true, offset))));
    r.step();
    r.send(&HostMsg::Start);
    assert_eq!(r.step().mode, ControlMode::Track);
    r
}

#[test]
fn watchdog_ends_in_damping_within_50_ms() {
    let mut r = tracking_rig();
    for _ in 0..100 {
        if r.t_us % 10_000 == 0 {
            r.heartbeat();
        }
        assert_eq!(r.step().mode, ControlMode::Track);
    }
    // the link goes quiet
    let cut = r.t_us;
    let mut damped_at = None;
    for _ in 0..100 {
        let out = r.step();
        if out.mode == ControlMode::Damp {
            damped_at = Some(r.t_us - 1000);
            assert_eq!(out.fault, Fault::LinkTimeout);
            break;
        }
    }
    let at = damped_at.expect("damping after the link went quiet");
    assert!(at - cut <= 50_000 + 1_000, "damping {} us after the cut", at - cut);
    assert_eq!(r.last_cause(), Some(TransitionCause::LinkTimeout));
    // damping torques oppose the motion
    let mut m = Measurement::at_rest(r.t_us, standing_q());
    m.v[7] = 1.0;
    let out = r.step_with(m);
    assert!(out.tau[1] < 0.0 && out.tau[0] == 0.0, "{:?}", out.tau);
}

#[test]
fn nan_and_out_of_range_measurements_end_in_damping_then_fault() {
    for (what, poke) in [
        ("NaN joint", Box::new(|m: &mut Measurement<NV>| m.q[9] = f32::NAN) as Box<dyn Fn(&mut Measurement<NV>)>),
        ("inf speed", Box::new(|m: &mut Measurement<NV>| m.v[12] = f32::INFINITY)),
        ("NaN base", Box::new(|m: &mut Measurement<NV>| m.q[3] = f32::NAN)),
        ("overspeed", Box::new(|m: &mut Measurement<NV>| m.v[7] = 50.0)),
        ("roll beyond pi", Box::new(|m: &mut Measurement<NV>| m.q[3] = 4.0)),
    ] {
        let mut r = tracking_rig();
        // an overspeed must persist (an impact's spike is a motion): damping
        // on its overspeed_steps-th step, not before
        let persist = if what == "overspeed" { r.ctl.config().overspeed_steps } else { 1 };
        for _ in 1..persist {
            let mut m = Measurement::at_rest(r.t_us, standing_q());
            poke(&mut m);
            assert_eq!(r.step_with(m).mode, ControlMode::Track, "{what}: damping before the overspeed persisted");
        }
        let mut m = Measurement::at_rest(r.t_us, standing_q());
        poke(&mut m);
        let out = r.step_with(m);
        assert_eq!(out.mode, ControlMode::Damp, "{what}");
        assert!(out.tau.iter().all(|t| t.is_finite()), "{what}: {:?}", out.tau);
        let want = if what.contains("NaN") || what.contains("inf") { TransitionCause::NotFinite } else { TransitionCause::OutOfRange };
        assert_eq!(r.last_cause(), Some(want), "{what}");
        // bad for sensor_fault_steps in damping: the fault mode, no torque
        let mut last = out;
        for _ in 0..r.ctl.config().sensor_fault_steps {
            let mut m = Measurement::at_rest(r.t_us, standing_q());
            poke(&mut m);
            last = r.step_with(m);
        }
        assert_eq!(last.mode, ControlMode::Fault, "{what}");
        assert_eq!(r.last_cause(), Some(TransitionCause::SensorLost));
        assert_eq!(last.tau, [0.0; 12]);
        // Fault: Start and Hold are refused; Damp is allowed, then Stop resets
        r.send(&HostMsg::Hold);
        assert_eq!(r.step().mode, ControlMode::Fault);
        r.send(&HostMsg::Damp);
        assert_eq!(r.step().mode, ControlMode::Damp);
        r.send(&HostMsg::Stop);
        assert_eq!(r.step().mode, ControlMode::Idle);
    }
    // NaN in Idle and Hold also ends in damping
    let mut r = Rig::new(Law::PdFeedForward);
    let mut m = Measurement::at_rest(0, standing_q());
    m.v[0] = f32::NAN;
    assert_eq!(r.step_with(m).mode, ControlMode::Damp);
    // and Stop from Fault directly gives Idle
    let mut r = Rig::new(Law::PdFeedForward);
    r.send(&HostMsg::Hold);
    assert_eq!(r.step().mode, ControlMode::Hold);
    let mut m = Measurement::at_rest(0, standing_q());
    m.q[6] = f32::NAN;
    assert_eq!(r.step_with(m).mode, ControlMode::Damp);
}

#[test]
fn fall_detector_tilt_joint_limit_and_s_h() {
    // tilt: must last fall_steps
    let mut r = tracking_rig();
    let n = r.ctl.config().fall_steps as usize;
    let mut q = standing_q();
    q[3] = 0.9; // rolled 52°
    for k in 0..n {
        let out = r.step_with(Measurement::at_rest(r.t_us, q));
        let want = if k + 1 < n { ControlMode::Track } else { ControlMode::Damp };
        assert_eq!(out.mode, want, "step {k}");
    }
    assert_eq!(r.last_cause(), Some(TransitionCause::Tilt));
    // a joint beyond its limit: at once
    let mut r = tracking_rig();
    let mut q = standing_q();
    q[8] = 3.0; // FL knee limit is 27°
    assert_eq!(r.step_with(Measurement::at_rest(r.t_us, q)).mode, ControlMode::Damp);
    assert_eq!(r.last_cause(), Some(TransitionCause::JointLimit));
    // S_H: the CoM far outside the support of four feet (torso moved 0.2 m
    // sideways, the legs still vertical) tips over an edge
    let mut r = tracking_rig();
    let mut q = standing_q();
    q[3] = 0.0;
    let mut last = None;
    for _ in 0..n {
        let mut m = Measurement::at_rest(r.t_us, q);
        m.v[1] = -1.0; // sliding out sideways, fast
        last = Some(r.step_with(m));
    }
    let last = last.unwrap();
    assert_eq!(last.mode, ControlMode::Damp, "S_H = {:?}", last.s_h);
    assert_eq!(r.last_cause(), Some(TransitionCause::Unstable));
    // in Hold too
    let mut r = Rig::new(Law::PdFeedForward);
    r.send(&HostMsg::Hold);
    r.step();
    let mut q = standing_q();
    q[8] = 3.0;
    assert_eq!(r.step_with(Measurement::at_rest(r.t_us, q)).mode, ControlMode::Damp);
}

#[test]
fn new_table_starts_only_at_a_cycle_boundary() {
    let mut r = tracking_rig(); // period 0.2 s = 200 steps, started at phase 0
    // run 50 steps into the cycle, then upload another table
    for _ in 0..50 {
        r.heartbeat();
        assert!(r.step().activated.is_none());
    }
    let b = table(0.3, 30, true, 0.02);
    assert!(all_acked(&r.upload(2, &b)));
    let mut switched_at = None;
    for k in 50..400 {
        r.heartbeat();
        let before = r.ctl.output().phase;
        let out = r.step();
        if out.activated.is_some() {
            assert!(switched_at.is_none(), "switched twice");
            switched_at = Some(k);
            assert!(before < 0.002, "the phase had wrapped: {before}");
            assert_eq!(out.activated.unwrap().upload_id, 2);
        }
        assert_eq!(out.mode, ControlMode::Track);
    }
    // the tracking started at step 0 of the rig's Start: its first wrap is 200 steps later
    let k = switched_at.expect("switch");
    // Start's step is the cycle's first (phase 0 → 1 ms), so the clock wraps
    // at the 200th tracking step (k = 198) and the table starts at the next.
    assert_eq!(k, 199, "first boundary after the commit");
    assert_eq!(r.link.active_table().unwrap().header.period, 0.3);
    // a table with a NaN is refused and the old one keeps running
    let mut bad = table(0.3, 30, true, 0.02);
    bad.samples[3].joints[4].q = f32::NAN;
    let replies = r.upload(3, &bad);
    assert!(replies.iter().any(|m| matches!(m, DevMsg::Refuse { .. })), "{replies:?}");
    for _ in 0..400 {
        r.heartbeat();
        let out = r.step();
        assert!(out.activated.is_none());
        assert_eq!(out.mode, ControlMode::Track);
    }
}

#[test]
fn non_repeating_table_ends_in_hold_at_its_last_posture() {
    let mut r = Rig::new(Law::ComputedTorque);
    let t = table(0.05, 10, false, 0.005);
    let last_q = t.samples.last().unwrap().joints[1].q;
    r.upload(1, &t);
    r.step();
    r.send(&HostMsg::Start);
    let mut ended = false;
    for _ in 0..100 {
        r.heartbeat();
        let out = r.step();
        if out.mode == ControlMode::Hold {
            ended = true;
            assert_eq!(r.last_cause(), Some(TransitionCause::TableEnded));
            break;
        }
    }
    assert!(ended);
    let out = r.step();
    assert!((out.reference.q[1] - last_q).abs() < 1e-6, "{} vs {last_q}", out.reference.q[1]);
}

#[test]
fn computed_torque_carries_the_weight_on_four_feet() {
    let mut r = tracking_rig_with(0.0);
    r.heartbeat();
    let out = r.step();
    assert_eq!(out.forces.count, 4);
    let fz: f32 = out.forces.iter().map(|(_, f)| f.z).sum();
    let fxy: f32 = out.forces.iter().map(|(_, f)| f.x.abs() + f.y.abs()).sum();
    let mg = 1.5 * 9.81;
    assert!((fz - mg).abs() < 0.02 * mg, "Σ f_z = {fz}, m g = {mg}");
    assert!(fxy < 0.1 * mg, "horizontal {fxy}");
    assert!(out.forces.iter().all(|(_, f)| f.z > 0.0), "every foot pushes");
    let z = out.zmp.expect("zmp");
    assert!(z.x.abs() < 0.065 && z.y.abs() < 0.0625, "ZMP inside the feet: {z:?}");
    // the knees carry weight: |τ_knee| well above zero, same sign as gravity needs
    for leg in 0..4 {
        let t = out.tau[3 * leg + 2];
        assert!(t.is_finite() && t.abs() > 0.01 && t.abs() < 1.0, "knee {leg}: {t}");
    }
    // PD at the reference with zero error: exactly the feed-forward (zero here)
    let mut p = Rig::new(Law::PdFeedForward);
    p.upload(1, &table(0.2, 20, true, 0.0));
    p.step();
    p.send(&HostMsg::Start);
    let out = p.step();
    assert_eq!(out.mode, ControlMode::Track);
    assert!(out.tau.iter().all(|t| t.abs() < 1e-5), "{:?}", out.tau);
    assert!(out.zmp.is_none());
    assert!(out.s_h.is_some());
}

#[test]
fn pd_holds_on_the_static_torques_of_the_feet_down() {
    // four feet: PD's Hold torques at zero error are the static torques,
    // which carry the weight through the four feet
    let mut p = Rig::new(Law::PdFeedForward);
    p.heartbeat();
    p.send(&HostMsg::Hold);
    let out = p.step();
    assert_eq!(out.mode, ControlMode::Hold);
    assert_eq!(out.forces.count, 4);
    let mg = 1.5 * 9.81;
    let fz: f32 = out.forces.iter().map(|(_, f)| f.z).sum();
    assert!((fz - mg).abs() < 0.01 * mg, "Σ f_z = {fz}, m g = {mg}");
    assert_eq!(out.tau, out.reference.tau_ff, "zero error: the feed-forward alone");
    // computed torque holding the same posture makes nearly the same torques
    let mut c = Rig::new(Law::ComputedTorque);
    c.heartbeat();
    c.send(&HostMsg::Hold);
    let ct = c.step();
    for leg in 0..4 {
        let (a, b) = (out.tau[3 * leg + 2], ct.tau[3 * leg + 2]);
        assert!(a.abs() > 0.01 && (a - b).abs() < 0.05 * b.abs(), "knee {leg}: PD {a}, CT {b}");
    }
    // a hind knee bent further lifts its foot (HL, bit 2): Hold stands on
    // the other three, and they carry the weight
    let mut q = standing_q();
    q[6 + quadruped::KNEES[2]] += 0.4;
    let mut p = Rig::new(Law::PdFeedForward);
    p.heartbeat();
    p.send(&HostMsg::Hold);
    let out = p.step_with(Measurement::at_rest(0, q));
    assert_eq!(out.reference.contacts, 0b1011);
    assert_eq!(out.forces.count, 3);
    let fz: f32 = out.forces.iter().map(|(_, f)| f.z).sum();
    assert!((fz - mg).abs() < 0.01 * mg, "three feet: Σ f_z = {fz}");
    // without the static torques (the former Hold) the same step commands none
    let mut p = Rig::with_config(|c| {
        c.law = Law::PdFeedForward;
        c.hold_gravity = false;
    });
    p.heartbeat();
    p.send(&HostMsg::Hold);
    let out = p.step();
    assert!(out.tau.iter().all(|t| *t == 0.0), "{:?}", out.tau);
}

#[test]
fn hermite_interpolation_matches_the_table() {
    let mut r = Rig::with_config(|c| c.law = Law::PdFeedForward);
    let t = table(0.2, 20, true, 0.05);
    r.upload(1, &t);
    r.step();
    r.send(&HostMsg::Start);
    // at the knots: the samples; in between, close to the sine it samples
    let q0 = quadruped::standing_joint_angles();
    let w = 2.0 * std::f32::consts::PI / 0.2;
    let mut prev: Option<(f32, f32)> = None;
    for k in 0..400 {
        r.heartbeat();
        let out = r.step();
        let phase = (k as f32) * 0.001 % 0.2;
        let want = q0[1] + 0.05 * (w * phase).sin();
        let got = out.reference.q[1];
        assert!((got - want).abs() < 2e-4, "step {k}: {got} vs {want}");
        let wantd = 0.05 * w * (w * phase).cos();
        assert!((out.reference.qd[1] - wantd).abs() < 0.02 * 0.05 * w, "step {k}: qd {} vs {wantd}", out.reference.qd[1]);
        // continuous across the wrap
        if let Some((pq, _)) = prev {
            assert!((got - pq).abs() < 0.05 * w * 0.0011, "jump at step {k}");
        }
        prev = Some((got, out.reference.qd[1]));
    }
}

/// A link of the test's own (the `LinkPort` trait is what an emulator may
/// implement too): a table that stops fitting the robot mid-run is an
/// internal fault, which ends in the fault mode with no torque.
#[test]
fn internal_fault_through_an_own_link_port() {
    use std::collections::VecDeque;
    use strider_firmware::control::LinkPort;
    use strider_firmware::link::Command;
    use strider_shared::msg::{TableId, Telemetry};
    struct Port {
        active: Option<GaitTable>,
        pending: Option<GaitTable>,
        commands: VecDeque<Command>,
        telemetry: Vec<Telemetry>,
    }
    impl LinkPort for Port {
        fn take_pending_at_boundary(&mut self) -> Option<TableId> {
            let t = self.pending.take()?;
            self.active = Some(t);
            Some(TableId { upload_id: 9, crc: 0 })
        }
        fn active_table(&self) -> Option<&GaitTable> {
            self.active.as_ref()
        }
        fn active_id(&self) -> Option<TableId> {
            self.active.as_ref().map(|_| TableId { upload_id: 9, crc: 0 })
        }
        fn must_damp(&mut self, _now_us: u64) -> bool {
            false
        }
        fn take_command(&mut self) -> Option<Command> {
            self.commands.pop_front()
        }
        fn send_telemetry(&mut self, t: Telemetry) {
            self.telemetry.push(t);
        }
    }
    let mut ctl = quadruped_controller(None).unwrap();
    let mut p = Port { active: None, pending: Some(table(0.05, 10, true, 0.0)), commands: VecDeque::new(), telemetry: Vec::new() };
    let m = Measurement::at_rest(0, standing_q());
    assert!(ctl.step(&mut p, &m).activated.is_some());
    p.commands.push_back(Command::Start);
    assert_eq!(ctl.step(&mut p, &m).mode, ControlMode::Track);
    // a table of 11 joints waits for the boundary (50 steps), then breaks the run
    let mut bad = table(0.05, 10, true, 0.0);
    bad.header.joint_count = 11;
    p.pending = Some(bad);
    let mut faulted = None;
    for k in 0..60 {
        let out = ctl.step(&mut p, &m).clone();
        if out.mode == ControlMode::Fault {
            faulted = Some(k);
            assert_eq!(out.tau, [0.0; 12]);
            assert_eq!(out.fault, strider_shared::msg::Fault::Internal);
            break;
        }
    }
    // Start's step is the first of the cycle: the 50th wraps (k = 48), the
    // table switches at the next step
    assert_eq!(faulted, Some(49), "at the first boundary");
    assert_eq!(ctl.transitions().last().map(|t| t.cause), Some(TransitionCause::Internal));
    assert!(p.telemetry.iter().any(|t| t.fault == strider_shared::msg::Fault::Internal));
    // Start is refused with an unusable table, Damp is allowed
    p.commands.push_back(Command::Damp);
    assert_eq!(ctl.step(&mut p, &m).mode, ControlMode::Damp);
    p.commands.push_back(Command::Start);
    assert_eq!(ctl.step(&mut p, &m).mode, ControlMode::Damp);
}

/// `SetArmature` over the link gives the controller the same model as one
/// built with the armature: the same computed torques, step for step, on a
/// moving reference; it is taken in Idle and dropped (counted) in Track.
#[test]
fn set_armature_over_the_link_is_the_model_built_with_it() {
    const A: f32 = 1e-4;
    let arm = |a: f32| HostMsg::SetArmature { armature: HVec::from_slice(&[a; 12]).unwrap() };
    let mut sent = Rig::new(Law::ComputedTorque);
    assert!(all_acked(&sent.send(&arm(A))));
    assert_eq!(sent.step().mode, ControlMode::Idle);
    assert_eq!(sent.ctl.model().armature()[..6], [0.0; 6], "the base takes none");
    assert_eq!(sent.ctl.model().armature()[6..], [A; 12]);
    assert_eq!(sent.ctl.stats().refused_commands, 0);

    let mut model = quadruped::model::<f32>().unwrap();
    model.set_drive_armature(A).unwrap();
    let config = ControlConfig::for_model(&model);
    let built = strider_firmware::control::Controller::new(model, config, &quadruped::FOOT_FRAMES).unwrap();
    let mut built = Rig { ctl: built, ..Rig::new(Law::ComputedTorque) };
    let mut plain = Rig::new(Law::ComputedTorque);
    built.step();
    plain.step();
    let t = table(0.4, 40, true, 0.05);
    for r in [&mut sent, &mut built, &mut plain] {
        assert!(all_acked(&r.upload(1, &t)));
        r.step();
        r.send(&HostMsg::Start);
    }
    let mut differs = 0.0f32;
    for _ in 0..60 {
        for r in [&mut sent, &mut built, &mut plain] {
            r.heartbeat();
        }
        let (a, b, c) = (sent.step(), built.step(), plain.step());
        assert_eq!(a.mode, ControlMode::Track);
        assert_eq!(a.tau, b.tau, "at {} µs", sent.t_us);
        differs = differs.max(a.tau.iter().zip(&c.tau).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max));
    }
    assert!(differs > 1e-4, "the armature changes the computed torques: at most {differs} N·m");

    // while tracking: dropped, counted, the model unchanged
    assert!(all_acked(&sent.send(&arm(2.0 * A))));
    sent.heartbeat();
    assert_eq!(sent.step().mode, ControlMode::Track);
    assert_eq!(sent.ctl.stats().refused_commands, 1);
    assert_eq!(sent.ctl.model().armature()[6..], [A; 12]);
    // after Hold it is taken
    assert!(all_acked(&sent.send(&HostMsg::Hold)));
    sent.step();
    assert!(all_acked(&sent.send(&arm(2.0 * A))));
    sent.step();
    assert_eq!(sent.ctl.model().armature()[6..], [2.0 * A; 12]);
    // a wrong length straight to the controller changes nothing
    assert!(sent.ctl.set_drive_armature(&[A; 11]).is_err());
    assert!(sent.ctl.set_drive_armature(&[-A; 12]).is_err());
    assert_eq!(sent.ctl.model().armature()[6..], [2.0 * A; 12]);
}

/// `SetLaw` switches the torque law outside Track and is dropped (counted)
/// while tracking.
#[test]
fn set_law_over_the_link_switches_outside_track() {
    use strider_shared::msg::ControlLaw;
    let mut r = Rig::new(Law::ComputedTorque);
    assert!(all_acked(&r.send(&HostMsg::SetLaw { law: ControlLaw::PdFeedForward })));
    r.step();
    assert_eq!(r.ctl.config().law, Law::PdFeedForward);
    assert!(all_acked(&r.upload(1, &table(0.4, 40, true, 0.05))));
    r.step();
    r.send(&HostMsg::Start);
    assert_eq!(r.step().mode, ControlMode::Track);
    let out = r.step();
    assert!(out.zmp.is_none(), "PD computes no ZMP");
    assert!(all_acked(&r.send(&HostMsg::SetLaw { law: ControlLaw::ComputedTorque })));
    r.heartbeat();
    assert_eq!(r.step().mode, ControlMode::Track);
    assert_eq!((r.ctl.config().law, r.ctl.stats().refused_commands), (Law::PdFeedForward, 1));
    assert!(all_acked(&r.send(&HostMsg::Hold)));
    r.step();
    assert!(all_acked(&r.send(&HostMsg::SetLaw { law: ControlLaw::ComputedTorque })));
    r.step();
    assert_eq!(r.ctl.config().law, Law::ComputedTorque);
}
