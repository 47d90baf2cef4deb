//! The instruction-count benchmark of the control step (feature `bench`).
//!
//! Under QEMU with `-icount shift=0` one instruction takes 1 ns of virtual
//! time, so SysTick on the 25 MHz core clock counts one tick per 40
//! instructions; a calibration loop of known length checks that factor. The
//! benchmark uploads a trot-like table through the real link (envelopes),
//! starts it, and times 1200 control steps (three gait cycles) with
//! telemetry encoded every step, then the parts of one step on their own.

use cortex_m::peripheral::SYST;
use heapless::Vec as HVec;
use strider_firmware::control::computed_torque::{computed_torque, contact_points};
use strider_firmware::control::contact_forces::FootPoint;
use strider_firmware::control::interpolate::Interpolator;
use strider_firmware::control::stability::stability;
use strider_firmware::control::telemetry::record;
use strider_firmware::control::{quadruped, ControlConfig, Law, Measurement, QuadrupedController, Reference};
use strider_firmware::link::serial::{SerialEnd, SERIAL_FRAME_MAX};
use strider_firmware::link::Link;
use strider_firmware::model::Data;
use strider_firmware::spatial::Vec3;
use strider_shared::envelope::seal;
use strider_shared::gait::{samples_crc, GaitTable, Interpolation, JointSample, Sample, TableHeader};
use strider_shared::msg::HostMsg;
use strider_shared::schema::SCHEMA_HASH;
use strider_shared::{FORMAT_VERSION, MAX_ENVELOPE, MAX_FEET};

use crate::mps2::Stopwatch;

/// Steps timed (three cycles of the 0.4 s table at 1 kHz).
const STEPS: u32 = 1200;
/// Core clocks per instruction under `-icount shift=0` at 25 MHz: 1 / 40.
const INSTR_PER_TICK: u32 = 40;

fn calibrate(sw: &Stopwatch) -> u32 {
    let n: u32 = 100_000;
    let t0 = sw.now();
    // two instructions per iteration (subs, bne)
    unsafe {
        core::arch::asm!("1:", "subs {0}, {0}, #1", "bne 1b", inout(reg) n => _, options(nomem, nostack));
    }
    let t1 = sw.now();
    Stopwatch::elapsed(t0, t1)
}

fn send(link: &mut Link, seq: &mut u16, msg: &HostMsg, buf: &mut [u8; MAX_ENVELOPE]) {
    if let Ok(n) = seal(*seq, msg, buf) {
        link.handle_envelope(0, buf.get(..n).unwrap_or(&[]));
    }
    *seq = seq.wrapping_add(1);
}

fn trot_sample(k: usize, n: usize, period: f32) -> Sample {
    let t = period * k as f32 / n as f32;
    let w = 2.0 * core::f32::consts::PI / period;
    let stand = quadruped::standing_joint_angles();
    let mut joints = HVec::new();
    for (j, q) in stand.iter().enumerate() {
        let leg = j / 3;
        let sign = if leg == 0 || leg == 3 { 1.0 } else { -1.0 };
        let (a, b) = match j % 3 {
            1 => (0.15 * sign * libm::sinf(w * t), 0.15 * sign * w * libm::cosf(w * t)),
            2 => (0.1 * libm::sinf(w * t).max(0.0) * if leg < 2 { -1.0 } else { 1.0 }, 0.0),
            _ => (0.0, 0.0),
        };
        let _ = joints.push(JointSample { q: q + a, qd: b, tau_ff: 0.0, gains: None });
    }
    // diagonal pairs: FL+HR on the ground in the first half, FR+HL in the second
    let contacts = if 2 * k < n { 0b1001 } else { 0b0110 };
    Sample { t, contacts, joints }
}

/// Builds the table into `table` (a static: it is big) and uploads it.
fn upload(link: &mut Link, table: &mut GaitTable, buf: &mut [u8; MAX_ENVELOPE]) -> u16 {
    let n = 40;
    let period = 0.4;
    let Ok(cfg) = strider_firmware::control::quadruped_link_config(1_000_000, [0, 1, 0]) else { return 0 };
    table.samples.clear();
    for k in 0..n {
        let _ = table.samples.push(trot_sample(k, n, period));
    }
    table.header = TableHeader {
        format_version: FORMAT_VERSION,
        schema_hash: SCHEMA_HASH,
        model_hash: cfg.model_hash,
        joint_names_hash: 0,
        joint_count: 12,
        foot_count: 4,
        sample_count: n as u16,
        period,
        repeats: true,
        interpolation: Interpolation::CubicHermite,
        limits: HVec::from_slice(&cfg.actuator_limits).unwrap_or_default(),
    };
    let mut seq = 0;
    send(link, &mut seq, &HostMsg::Begin { upload_id: 0xBE, header: table.header.clone() }, buf);
    for (k, c) in table.samples.chunks(8).enumerate() {
        let samples = HVec::from_slice(c).unwrap_or_default();
        send(link, &mut seq, &HostMsg::Chunk { upload_id: 0xBE, first: (k * 8) as u16, samples }, buf);
    }
    let crc = samples_crc(table.samples.iter()).unwrap_or(0);
    send(link, &mut seq, &HostMsg::Commit { upload_id: 0xBE, sample_count: n as u16, crc }, buf);
    seq
}

struct Stat {
    min: u32,
    max: u32,
    sum: u64,
    n: u32,
}
impl Stat {
    const fn new() -> Self {
        Stat { min: u32::MAX, max: 0, sum: 0, n: 0 }
    }
    fn add(&mut self, x: u32) {
        self.min = self.min.min(x);
        self.max = self.max.max(x);
        self.sum += u64::from(x);
        self.n += 1;
    }
    fn mean(&self) -> u32 {
        (self.sum / u64::from(self.n.max(1))) as u32
    }
}

/// Runs the benchmark, prints it on `console`, gives SysTick back. `link`,
/// `serial` and `table` are scratch (the link is left holding the bench table).
#[allow(clippy::too_many_arguments)]
pub fn run<C: core::fmt::Write>(
    syst: SYST,
    console: &mut C,
    link: &mut Link,
    serial: &mut SerialEnd,
    ctl: &mut QuadrupedController,
    data: &mut Data<f32, { quadruped::NB }, { quadruped::NV }>,
    frame: &mut [u8; SERIAL_FRAME_MAX],
    env: &mut [u8; MAX_ENVELOPE],
) -> SYST {
    let sw = Stopwatch::new(syst);
    let cal = calibrate(&sw);
    let _ = writeln!(console, "bench: calibration 200000 instructions = {cal} ticks (expect {})", 200_000 / INSTR_PER_TICK);
    let mut scratch = GaitTable { header: link_header_placeholder(), samples: HVec::new() };
    let mut seq = upload(link, &mut scratch, env);
    let mut q0 = [0.0f32; quadruped::NV];
    q0[2] = quadruped::STANDING_HEIGHT as f32;
    for (o, a) in q0.iter_mut().skip(6).zip(quadruped::standing_joint_angles()) {
        *o = a;
    }
    // one idle step activates the committed table (a boundary), then Start
    let _ = ctl.step(link, &Measurement::at_rest(0, q0));
    send(link, &mut seq, &HostMsg::Start, env);
    // drain the acks
    while serial.transmit(link, frame).is_some() {}
    for law in [Law::ComputedTorque, Law::PdFeedForward] {
        ctl.set_law(law);
        let mut step = Stat::new();
        let mut tx = Stat::new();
        let mut q = [0.0f32; quadruped::NV];
        q[2] = quadruped::STANDING_HEIGHT as f32;
        for (o, a) in q.iter_mut().skip(6).zip(quadruped::standing_joint_angles()) {
            *o = a;
        }
        let mut v = [0.0f32; quadruped::NV];
        for k in 0..STEPS {
            let m = Measurement { t_us: u64::from(k) * 1000, q, v, contacts: None };
            let t0 = sw.now();
            let out = ctl.step(link, &m);
            let t1 = sw.now();
            let _ = serial.transmit(link, frame);
            let t2 = sw.now();
            step.add(Stopwatch::elapsed(t0, t1));
            tx.add(Stopwatch::elapsed(t1, t2));
            // the robot follows its reference exactly (a perfect plant)
            for (o, r) in q.iter_mut().skip(6).zip(out.reference.q.iter()) {
                *o = *r;
            }
            for (o, r) in v.iter_mut().skip(6).zip(out.reference.qd.iter()) {
                *o = *r;
            }
        }
        let i = INSTR_PER_TICK;
        let _ = writeln!(
            console,
            "bench: {:?} mode {:?} step instructions mean {} min {} max {}; telemetry encode+COBS mean {} max {}; total mean {} max {}",
            law,
            ctl.mode(),
            step.mean() * i,
            step.min * i,
            step.max * i,
            tx.mean() * i,
            tx.max * i,
            (step.mean() + tx.mean()) * i,
            (step.max + tx.max) * i
        );
    }
    // the parts, on the table and a two-foot stance
    ctl.set_law(Law::ComputedTorque);
    let model = ctl.model();
    let config: ControlConfig = *ctl.config();
    {
        let table = &scratch;
        let mut interp = Interpolator::new();
        let mut r = Reference::new();
        let (mut ti, mut tc, mut ts, mut tt) = (Stat::new(), Stat::new(), Stat::new(), Stat::new());
        let mut q = [0.0f32; quadruped::NV];
        q[2] = quadruped::STANDING_HEIGHT as f32;
        let v = [0.0f32; quadruped::NV];
        for k in 0..400u32 {
            let phase = k as f32 * 0.001;
            let t0 = sw.now();
            interp.sample(table, phase, &config.kp, &config.kd, &mut r);
            let t1 = sw.now();
            for (o, a) in q.iter_mut().skip(6).zip(r.q.iter()) {
                *o = *a;
            }
            let mut tau = [0.0f32; 12];
            let t2 = sw.now();
            let forces = computed_torque(model, data, &config, &r, &q, &v, &quadruped::FOOT_FRAMES, &mut tau).ok();
            let t3 = sw.now();
            let mut feet = [FootPoint { foot: 0, body: 0, point: Vec3::zeros() }; MAX_FEET];
            let nf = contact_points(model, data, &quadruped::FOOT_FRAMES, r.contacts, &mut feet).unwrap_or(0);
            let _ = stability(model, data, feet.get(..nf).unwrap_or(&[]), forces.as_ref(), config.v_tip_max, config.ground_z);
            let t4 = sw.now();
            let rec = record(0, strider_shared::msg::Mode::Running, strider_shared::msg::Fault::None, &r.q[..12], &r.qd[..12], &tau, &tau, Some(0.1), 0, None);
            link.send_telemetry(rec);
            let _ = serial.transmit(link, frame);
            let t5 = sw.now();
            ti.add(Stopwatch::elapsed(t0, t1));
            tc.add(Stopwatch::elapsed(t2, t3));
            ts.add(Stopwatch::elapsed(t3, t4));
            tt.add(Stopwatch::elapsed(t4, t5));
        }
        let i = INSTR_PER_TICK;
        let _ = writeln!(
            console,
            "bench: parts (mean/max instructions): interpolation {}/{}; computed torque (RNEA, jacobians, contact solve) {}/{}; S_H+ZMP+CoM+momentum {}/{}; telemetry record+postcard+CRC+COBS {}/{}",
            ti.mean() * i,
            ti.max * i,
            tc.mean() * i,
            tc.max * i,
            ts.mean() * i,
            ts.max * i,
            tt.mean() * i,
            tt.max * i
        );
    }
    let _ = writeln!(console, "bench: done");
    sw_free(sw)
}

fn link_header_placeholder() -> TableHeader {
    TableHeader {
        format_version: 0,
        schema_hash: 0,
        model_hash: 0,
        joint_names_hash: 0,
        joint_count: 0,
        foot_count: 0,
        sample_count: 0,
        period: 0.0,
        repeats: false,
        interpolation: Interpolation::CubicHermite,
        limits: HVec::new(),
    }
}

fn sw_free(sw: Stopwatch) -> SYST {
    sw.into_syst()
}
