//! The emulator: the firmware's control loop and link end, built for the host,
//! in lock-step with the simulator, through the real wire protocol.
//!
//! Software in the loop. The device on the simulated serial line
//! ([`crate::transport::sim`]) is [`Device`]: at each 1 ms tick of the medium
//! it reads the simulated state (quaternion base, converted to the
//! controller's Bryant base by `control::base::bryant_base_from_quaternion`),
//! adds seeded Gaussian noise and a delay of a few periods, runs one
//! `Controller::step` on the real `link::Link`, and integrates the simulator
//! over one period (RK4 at 1 ms) with the torques held. Bytes arriving at the
//! device go through `SerialEnd::receive`; its frames leave through
//! `SerialEnd::transmit`. The host side is the real `SerialTransport` and
//! upload `Session` on the same medium, with the medium's fault injection
//! (loss, corruption) applied to frames in both directions.
//!
//! A run ([`run`]): `Hold` (the robot stands on the captured posture), the
//! upload of the table with retransmissions, `Start`, then heartbeats every
//! [`EmulateOptions::heartbeat`] for the requested cycles; what happened is an
//! [`EmulateReport`].
//!
//! The firmware side is a [`Firmware`]: [`Sil`] runs the controller and link
//! in this process; [`pil::Pil`] is processor in the loop, the board firmware
//! in QEMU, on the same plant, medium and scenario ([`run_with`]).

pub mod pil;
pub mod plant;
pub mod robot;
pub mod stance;
pub mod trot_table;

use std::collections::VecDeque;
use std::time::Duration;

use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use strider_firmware::control::approach::MAX_APPROACH_S;
use strider_firmware::control::base::bryant_base_from_quaternion;
use strider_firmware::control::mode::ControlMode;
use strider_firmware::control::{quadruped, ControlConfig, Controller, Law, Measurement};
use strider_firmware::link::serial::{SerialEnd, SERIAL_FRAME_MAX};
use strider_firmware::link::Link;
use strider_shared::gait::{Sample, TableHeader};
use strider_shared::msg::HostMsg;

use crate::gait::GaitTable;
use crate::robots::quadruped as builtin;
use crate::robots::RobotModel;
pub use plant::{Plant, PlantKind};
pub use robot::{EmuController, EmuRobot};
use crate::transport::faults::FaultConfig;
use crate::transport::serial::SerialTransport;
use crate::transport::sim::{Medium, Sim, SimDevice, SimFrame, SimSerialPort};
use crate::transport::upload::{Session, Stage, UploadOptions};
use crate::transport::Transport;

const NV: usize = quadruped::NV;
const NJ: usize = quadruped::NJ;
/// The control period, µs (1 kHz).
pub const PERIOD_US: u64 = 1000;

/// How to emulate.
#[derive(Clone, Debug)]
pub struct EmulateOptions {
    /// Torque law.
    pub law: Law,
    /// Gait cycles to track after `Start` and the approach to the table's
    /// first sample (`control::approach`).
    pub cycles: u32,
    /// Standing time (Hold) before the upload starts, s.
    pub stand_s: f64,
    /// Frame loss probability (each direction).
    pub loss: f64,
    /// Frame corruption probability (each direction).
    pub corrupt: f64,
    /// Seed of the noise and of the fault injection.
    pub seed: u64,
    /// Joint angle noise, standard deviation, rad.
    pub noise_q: f64,
    /// Joint velocity noise, standard deviation, rad/s.
    pub noise_v: f64,
    /// Measurement delay in control periods.
    pub delay_steps: usize,
    /// Serial line speed, baud.
    pub baud: u64,
    /// Firmware watchdog.
    pub watchdog: Duration,
    /// Host heartbeat interval.
    pub heartbeat: Duration,
    /// Cut the link (drop every frame, both ways) this long after the gait
    /// clock starts (`Start`, then the approach).
    pub cut_after_start: Option<Duration>,
    /// Replace one measured joint angle by NaN this long after the gait
    /// clock starts.
    pub nan_after_start: Option<Duration>,
    /// Do not upload or start: only hold the standing pose for `stand_s`.
    pub stand_only: bool,
    /// Stand the robot in the table's first posture ([`stance::stand_in`])
    /// instead of the default stand; the firmware holds that posture until
    /// `Start`.
    pub stand_in_table: bool,
    /// Joint PD derivative gain (N·m·s/rad, every joint) the firmware is
    /// configured with; `None`: the firmware's defaults. The damping mode's
    /// coefficient stays the firmware's (`control::config::DEFAULT_DAMPING`).
    /// `DEFAULT_KD` (0.02) is stable at 1 kHz without measurement delay,
    /// not with one period (see its notes, and `knee_gains`).
    pub kd: Option<f32>,
    /// PD gains `(kp N·m/rad, kd N·m·s/rad)` of the four knees instead of
    /// the defaults, applied after `kd`: e.g.
    /// `control::config::DELAY_TOLERANT_KNEE` for a loop with a period of
    /// measurement delay.
    pub knee_gains: Option<(f32, f32)>,
    /// Give the controller the simulator's foot contacts (a contact sensor)
    /// instead of the table's planned ones.
    pub measured_contacts: bool,
    /// Changes the firmware's configuration after `kd` is applied (gains,
    /// monitors), e.g. for a test of one setting.
    pub configure: Option<fn(&mut ControlConfig)>,
    /// Upload a second table (wire form, unchecked by the host: a table the
    /// firmware must refuse can be sent) this long after the gait clock
    /// starts, while
    /// tracking; the result is [`EmulateReport::second_upload`].
    pub second_upload: Option<(Duration, TableHeader, Vec<Sample>)>,
    /// The simulator the robot runs on.
    pub plant: PlantKind,
    /// The drives' armature, kg·m² on every actuated joint: the rotor
    /// inertia a geared motor adds, `J_rotor·N²`. It goes into the plant's
    /// model and into the controller's (computed torque and the Hold's
    /// static torques use it), not into the gait table, which was
    /// optimized without it. Zero (the built-in robot's model) by default.
    pub armature: f64,
    /// The robot: the built-in quadruped (the default), or a URDF
    /// quadruped (software in the loop only).
    pub robot: EmuRobot,
}

/// The derivative gain the CLI passes by default: the firmware's default
/// (`control::config::DEFAULT_KD`: stable at 1 kHz without measurement
/// delay, not with one period).
pub const STABLE_KD: f32 = strider_firmware::control::config::DEFAULT_KD;

impl Default for EmulateOptions {
    fn default() -> Self {
        EmulateOptions {
            law: Law::ComputedTorque,
            cycles: 5,
            stand_s: 0.1,
            stand_in_table: true,
            loss: 0.0,
            corrupt: 0.0,
            seed: 1,
            noise_q: 0.0,
            noise_v: 0.0,
            delay_steps: 0,
            baud: 1_000_000,
            watchdog: Duration::from_millis(30),
            heartbeat: Duration::from_millis(5),
            cut_after_start: None,
            nan_after_start: None,
            stand_only: false,
            kd: Some(STABLE_KD),
            knee_gains: None,
            measured_contacts: false,
            configure: None,
            second_upload: None,
            plant: PlantKind::default(),
            armature: 0.0,
            robot: EmuRobot::default(),
        }
    }
}

/// One mode transition as the report gives it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransitionRecord {
    /// Control time, s.
    pub t_s: f64,
    /// From.
    pub from: String,
    /// To.
    pub to: String,
    /// Why.
    pub cause: String,
}

/// What a run showed.
#[derive(Clone, Debug, Serialize)]
pub struct EmulateReport {
    /// The torque law (`ComputedTorque` or `PdFeedForward`).
    pub law: String,
    /// The simulator the robot ran on.
    pub plant: PlantKind,
    /// How far the simulated robot's time ended behind the control clock
    /// (s): 0 on the time-stepping plant; on the event-driven one, the
    /// contact events that cut its steps short (or 0 after a fall, where
    /// the simulator stops).
    pub plant_lag_s: f64,
    /// The robot fell: torso below 6 cm, tilted beyond 0.6 rad, or the simulation failed.
    pub fell: bool,
    /// Why it counts as fallen, if it did.
    pub fall_reason: Option<String>,
    /// Forward (x) distance of the torso from `Start` to the end, m.
    pub distance_m: f64,
    /// The table's distance for the cycles run (stance-foot travel relative to the hips), m.
    pub planned_distance_m: f64,
    /// Tracking error RMS per joint while tracking, rad.
    pub tracking_rms_rad: Vec<f64>,
    /// Tracking error max |·| per joint while tracking, rad.
    pub tracking_max_rad: Vec<f64>,
    /// RMS over all joints, rad.
    pub tracking_rms_all_rad: f64,
    /// The simulated robot's largest joint speed while tracking over that
    /// joint's speed limit, per joint (`> 1`: faster than its motor can
    /// turn; the overspeed monitor damps at `overspeed_factor` times).
    pub peak_speed_ratio: Vec<f64>,
    /// Smallest S_H seen while tracking (None: never computed).
    pub min_s_h: Option<f64>,
    /// Frames the host sent.
    pub frames_sent: u64,
    /// Messages the host retransmitted.
    pub frames_retransmitted: u64,
    /// Frames the firmware sent.
    pub frames_received_from_firmware: u64,
    /// Mode transitions, in order.
    pub transitions: Vec<TransitionRecord>,
    /// Transitions the firmware made that are not in `transitions` because
    /// the host could not see them: processor in the loop reads them from
    /// telemetry, which gives the latest one and a counter, so a step with two
    /// transitions (or records that did not arrive) shows as a gap in the
    /// counter, counted here. Always 0 in software in the loop.
    pub missed_transitions: u32,
    /// Gait cycles completed by the firmware's clock.
    pub cycles_completed: u32,
    /// Control steps of the gait in Track (after the approach).
    pub track_steps: u64,
    /// The posture the robot stood in before `Start`.
    pub stance: String,
    /// Control time of `Start`, s.
    pub start_s: Option<f64>,
    /// Control time the gait clock started (the end of the approach to the
    /// table's first sample), s; distance and tracking are counted from it.
    pub gait_start_s: Option<f64>,
    /// Control time of the end, s.
    pub end_s: f64,
    /// Mode at the end.
    pub final_mode: String,
    /// Torso height at the end, m.
    pub final_height_m: f64,
    /// Upload retransmissions and elapsed control time, s.
    pub upload_s: f64,
    /// Fault counts injected on the medium: dropped, corrupted (both directions).
    pub injected_dropped: u64,
    /// See `injected_dropped`.
    pub injected_corrupted: u64,
    /// Tables the firmware activated, in order (software in the loop).
    pub activations: Vec<ActivationRecord>,
    /// The second upload's outcome (`EmulateOptions::second_upload`): `Ok`
    /// with the control time it began, s, or the host's error (a refusal
    /// names the firmware's reason).
    pub second_upload: Option<Result<f64, String>>,
    /// Processor in the loop: instructions per control step in Track, as the
    /// board measured them (absent in software in the loop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub instructions_per_step: Option<InstructionStats>,
    /// Processor in the loop: instructions per control step in Hold.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub instructions_per_hold_step: Option<InstructionStats>,
}

impl EmulateReport {
    /// The largest of [`EmulateReport::peak_speed_ratio`]: the fastest joint
    /// over its speed limit while tracking.
    pub fn fastest_joint_ratio(&self) -> f64 {
        self.peak_speed_ratio.iter().copied().fold(0.0, f64::max)
    }
}

/// A table activation as the firmware made it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ActivationRecord {
    /// Control time of the step that activated it, s.
    pub t_s: f64,
    /// Upload id.
    pub upload_id: u16,
    /// Mode at that step (before the step's transitions).
    pub mode: String,
    /// The gait clock after the previous step: time within the old table's
    /// period, s (0 at a cycle boundary).
    pub previous_phase_s: f64,
    /// Completed cycles of the old table after the previous step.
    pub previous_cycles: u32,
}

/// Instruction counts of the firmware's control steps (processor in the loop).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct InstructionStats {
    /// Steps counted.
    pub steps: u64,
    /// Mean instructions per step.
    pub mean: f64,
    /// Fewest.
    pub min: u32,
    /// Most.
    pub max: u32,
}

impl InstructionStats {
    /// The statistics of `counts`; `None` when empty.
    pub fn of(counts: impl IntoIterator<Item = u32>) -> Option<Self> {
        let (mut n, mut sum, mut min, mut max) = (0u64, 0u64, u32::MAX, 0u32);
        for c in counts {
            n += 1;
            sum += u64::from(c);
            min = min.min(c);
            max = max.max(c);
        }
        (n > 0).then(|| InstructionStats { steps: n, mean: sum as f64 / n as f64, min, max })
    }
}

/// What one control step of the firmware gave the plant and the report.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// Joint torques to apply until the next step, N·m.
    pub tau: [f32; NJ],
    /// Mode after the step.
    pub mode: ControlMode,
    /// Transitions of the step (`t_s` is filled in by the [`Device`]).
    pub transitions: Vec<TransitionRecord>,
    /// Transitions the firmware made that `transitions` does not show.
    pub missed_transitions: u32,
    /// `q_ref − q` per joint, rad (zero outside Hold and Track).
    pub tracking_error: [f32; NJ],
    /// S_H, kg·m²/s, when computed.
    pub s_h: Option<f32>,
    /// Completed gait cycles of the active table.
    pub cycles: u32,
    /// Instructions the step took on the target (processor in the loop).
    pub instructions: Option<u32>,
    /// The approach to the table's first sample runs (the gait clock waits).
    pub approaching: bool,
    /// Planned contacts and gait phase (s), for `STRIDER_EMULATE_TRACE`.
    pub trace: Option<(u8, f32)>,
}

/// The firmware side of the emulator: the link's end (bytes of the emulated
/// serial line) and the control step. Software in the loop is [`Sil`],
/// processor in the loop [`pil::Pil`].
pub trait Firmware {
    /// Link bytes (one COBS frame, delimiter included) arriving at `now_us`.
    fn receive(&mut self, now_us: u64, bytes: &[u8]);
    /// The next frame (delimiter included) the firmware sends on the link.
    fn transmit(&mut self) -> Option<Vec<u8>>;
    /// One control step at the measurement `m` (its `t_us` is the step's time).
    fn step(&mut self, m: &Measurement<NV>) -> anyhow::Result<StepRecord>;
    /// The upload id of a table the last step activated, if it is known
    /// (software in the loop: the controller's output).
    fn activated(&self) -> Option<u16> {
        None
    }
}

/// The controller's configuration for `opts` on `model`: the firmware's
/// defaults ([`ControlConfig::for_model`]), then `opts.kd`, `opts.knee_gains`
/// and `opts.configure`.
fn control_config(opts: &EmulateOptions, model: &strider_firmware::model::Model<f32, { robot::EMU_NB }, NV>) -> ControlConfig {
    let mut config = ControlConfig::for_model(model);
    if let Some(kd) = opts.kd {
        config.kd = [kd; strider_shared::MAX_JOINTS];
    }
    if let Some((kp, kd)) = opts.knee_gains {
        for k in opts.robot.knees(model) {
            if let (Some(p), Some(d)) = (config.kp.get_mut(k), config.kd.get_mut(k)) {
                (*p, *d) = (kp, kd);
            }
        }
    }
    if let Some(f) = opts.configure {
        f(&mut config);
    }
    config
}

/// The messages that configure the firmware's controller for `opts` once it
/// holds the robot: the torque law (`SetLaw`, when it is not the
/// firmware's default, computed torque), the drives' armature
/// (`SetArmature`, when not zero) and the joint gains (`SetGains`, when
/// they are not the firmware's defaults). Software in the loop ([`Sil`]) is
/// built as the board is and gets them the same way, so both runs take the
/// same steps: a few steps of `Hold` with the firmware's law and gains
/// before the messages arrive.
fn configuration_messages(opts: &EmulateOptions) -> anyhow::Result<Vec<(&'static str, HostMsg)>> {
    // every emulated robot has a 6-dof base and NV − 6 drives
    const NJ: usize = NV - 6;
    let wire = |x: &[f32]| heapless::Vec::from_slice(x).map_err(|_| anyhow::anyhow!("{NJ} joints: more than the wire carries"));
    let mut out = Vec::new();
    let (model, _) = opts.robot.firmware_model(0.0)?;
    let (want, built) = (control_config(opts, &model), ControlConfig::for_model(&model));
    if opts.law != built.law {
        out.push(("SetLaw", HostMsg::SetLaw { law: opts.law.into() }));
    }
    if opts.armature != 0.0 {
        out.push(("SetArmature", HostMsg::SetArmature { armature: wire(&[opts.armature as f32; NJ])? }));
    }
    if want.kp[..NJ] != built.kp[..NJ] || want.kd[..NJ] != built.kd[..NJ] {
        out.push(("SetGains", HostMsg::SetGains { kp: wire(&want.kp[..NJ])?, kd: wire(&want.kd[..NJ])? }));
    }
    Ok(out)
}

/// Software in the loop: the firmware's controller and link built for the host.
pub struct Sil {
    link: Box<Link>,
    end: Box<SerialEnd>,
    ctl: Box<EmuController>,
}

impl Sil {
    /// The controller in Idle, as the firmware is built (its law, gains and
    /// model; `opts.configure`'s other settings), and its link. `opts`' law,
    /// gains and armature reach it as messages ([`run_with`] sends them).
    pub fn new(opts: &EmulateOptions) -> anyhow::Result<Self> {
        // the controller as the firmware is built: its model without
        // armature, its law and gains; the host sends `opts`' law, gains and
        // armature over the link ([`configuration_messages`]), as it does to
        // the board in processor-in-the-loop runs. `opts.configure`'s other
        // settings are this build's.
        let (fw_model, feet) = opts.robot.firmware_model(0.0)?;
        let cfg = opts.robot.link_config(&fw_model, opts.watchdog.as_micros() as u64)?;
        let built = ControlConfig::for_model(&fw_model);
        let config = ControlConfig { law: built.law, kp: built.kp, kd: built.kd, ..control_config(opts, &fw_model) };
        let ctl = Controller::new(fw_model, config, &feet).map_err(|e| anyhow::anyhow!("controller: {e:?}"))?;
        Ok(Sil { link: Box::new(Link::new(cfg)), end: Box::new(SerialEnd::new()), ctl: Box::new(ctl) })
    }
}

impl Firmware for Sil {
    fn receive(&mut self, now_us: u64, bytes: &[u8]) {
        self.end.receive(&mut self.link, now_us, bytes);
    }
    fn transmit(&mut self) -> Option<Vec<u8>> {
        let mut out = vec![0u8; SERIAL_FRAME_MAX];
        let n = self.end.transmit(&mut self.link, &mut out)?;
        out.truncate(n);
        Some(out)
    }
    fn step(&mut self, m: &Measurement<NV>) -> anyhow::Result<StepRecord> {
        let out = self.ctl.step(&mut *self.link, m);
        Ok(StepRecord {
            tau: std::array::from_fn(|j| if j < out.n { out.tau.get(j).copied().unwrap_or(0.0) } else { 0.0 }),
            mode: out.mode,
            transitions: out
                .transitions
                .iter()
                .map(|tr| TransitionRecord { t_s: 0.0, from: format!("{:?}", tr.from), to: format!("{:?}", tr.to), cause: format!("{:?}", tr.cause) })
                .collect(),
            missed_transitions: 0,
            tracking_error: std::array::from_fn(|j| out.tracking_error.get(j).copied().unwrap_or(0.0)),
            s_h: out.s_h,
            cycles: out.cycles,
            approaching: out.approaching,
            instructions: None,
            trace: Some((out.reference.contacts, out.phase)),
        })
    }
    fn activated(&self) -> Option<u16> {
        self.ctl.output().activated.map(|id| id.upload_id)
    }
}

/// The firmware on the simulated line, with the robot it drives.
pub struct Device<F: Firmware = Sil> {
    fw: F,
    sim: Plant,
    /// The joint torques held over the next period (N·m).
    tau: [f64; NJ],
    delayed: VecDeque<Measurement<NV>>,
    rng: ChaCha8Rng,
    noise_q: f64,
    noise_v: f64,
    delay_steps: usize,
    measured_contacts: bool,
    /// The actuated joints' speed limits (rad/s), from the plant's model.
    speed_limits: [f64; NJ],
    /// `STRIDER_EMULATE_TRACE=N`: print the state every N steps (25 if N is
    /// not a number), read once.
    trace_every: Option<u64>,
    /// Steps run.
    pub steps: u64,
    /// Inject a NaN at this step.
    pub nan_at_step: Option<u64>,
    /// Statistics.
    pub log: Log,
}

/// What the device recorded.
#[derive(Debug, Default, Clone)]
pub struct Log {
    sum_sq: [f64; NJ],
    max_abs: [f64; NJ],
    /// Largest |q̇| over the speed limit, per joint, while tracking.
    peak_speed_ratio: [f64; NJ],
    /// Steps in Track.
    pub track_steps: u64,
    /// Smallest S_H in Track.
    pub min_s_h: Option<f64>,
    /// Every transition.
    pub transitions: Vec<TransitionRecord>,
    /// Transitions the firmware made that the host did not see.
    pub missed_transitions: u32,
    /// Time of each transition into Damp, with its cause.
    pub damp_at: Vec<(f64, String)>,
    /// Start time.
    pub start_s: Option<f64>,
    /// Time the gait clock started.
    pub gait_start_s: Option<f64>,
    /// Torso x when the gait clock started.
    pub start_x: f64,
    /// Fall.
    pub fell: Option<String>,
    /// Cycles completed.
    pub cycles: u32,
    /// Last mode.
    pub mode: Option<ControlMode>,
    /// Frames sent by the firmware.
    pub frames_out: u64,
    /// Mode and instruction count of every step the firmware measured.
    pub instructions: Vec<(ControlMode, u32)>,
    /// The firmware side failed (processor in the loop: QEMU gone or silent).
    pub failed: Option<String>,
    /// Table activations.
    pub activations: Vec<ActivationRecord>,
    last_phase: f64,
    last_cycles: u32,
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(1e-12..1.0);
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Device {
    /// The standing robot with the firmware (software in the loop) in Idle,
    /// as [`Sil::new`] builds it.
    pub fn new(opts: &EmulateOptions) -> anyhow::Result<Self> {
        Device::with_firmware(Sil::new(opts)?, opts)
    }

    /// The controller.
    pub fn controller(&self) -> &EmuController {
        &self.fw.ctl
    }
}

impl<F: Firmware> Device<F> {
    /// The standing robot driven by `fw`.
    pub fn with_firmware(fw: F, opts: &EmulateOptions) -> anyhow::Result<Self> {
        let sim = Plant::new(opts.plant, PERIOD_US as f64 * 1e-6, opts.armature, &opts.robot)?;
        let mut speed_limits = [f64::INFINITY; NJ];
        let limits = sim.model().bodies.iter().skip(1).flat_map(|b| b.velocity.iter().take(b.nv()).copied());
        for (o, l) in speed_limits.iter_mut().zip(limits) {
            *o = l;
        }
        Ok(Device {
            fw,
            sim,
            tau: [0.0; NJ],
            delayed: VecDeque::new(),
            rng: ChaCha8Rng::seed_from_u64(opts.seed ^ 0xE1A7),
            noise_q: opts.noise_q,
            noise_v: opts.noise_v,
            delay_steps: opts.delay_steps,
            measured_contacts: opts.measured_contacts,
            speed_limits,
            trace_every: std::env::var("STRIDER_EMULATE_TRACE").ok().map(|v| v.parse().unwrap_or(25u64).max(1)),
            steps: 0,
            nan_at_step: None,
            log: Log::default(),
        })
    }

    /// The emulated robot.
    pub fn simulator(&self) -> &Plant {
        &self.sim
    }

    /// The firmware side.
    pub fn firmware(&mut self) -> &mut F {
        &mut self.fw
    }

    fn measure(&mut self, t_us: u64) -> Measurement<NV> {
        let q = self.sim.q();
        let v = self.sim.v();
        let qb: [f32; 7] = std::array::from_fn(|i| q.get(i).copied().unwrap_or(0.0) as f32);
        let vb: [f32; 6] = std::array::from_fn(|i| v.get(i).copied().unwrap_or(0.0) as f32);
        let (bq, bv) = bryant_base_from_quaternion(&qb, &vb);
        let contacts = self.measured_contacts.then(|| {
            self.sim.contacts().iter().enumerate().filter(|(_, c)| c.mode != crate::sim::ContactMode::Free).fold(0u8, |a, (i, _)| a | (1 << i))
        });
        let mut m = Measurement { t_us, q: [0.0; NV], v: [0.0; NV], contacts };
        m.q[..6].copy_from_slice(&bq);
        m.v[..6].copy_from_slice(&bv);
        for j in 0..NJ {
            let nq = if self.noise_q > 0.0 { self.noise_q * gauss(&mut self.rng) } else { 0.0 };
            let nv = if self.noise_v > 0.0 { self.noise_v * gauss(&mut self.rng) } else { 0.0 };
            m.q[6 + j] = (q.get(7 + j).copied().unwrap_or(0.0) + nq) as f32;
            m.v[6 + j] = (v.get(6 + j).copied().unwrap_or(0.0) + nv) as f32;
        }
        m
    }

    fn control_step(&mut self, now_us: u64) {
        let t_s = self.steps as f64 * PERIOD_US as f64 * 1e-6;
        let fresh = self.measure(now_us);
        self.delayed.push_back(fresh);
        let mut m = if self.delayed.len() > self.delay_steps { self.delayed.pop_front().unwrap_or(fresh) } else { *self.delayed.front().unwrap_or(&fresh) };
        m.t_us = now_us;
        if self.nan_at_step == Some(self.steps) {
            m.q[7] = f32::NAN;
        }
        let out = match self.fw.step(&m) {
            Ok(out) => out,
            Err(e) => {
                // the firmware is gone: no torques, no more steps asked of it
                self.log.failed.get_or_insert_with(|| format!("step at t = {t_s:.3} s: {e:#}"));
                self.tau.fill(0.0);
                self.steps += 1;
                return;
            }
        };
        if let Some(i) = out.instructions {
            self.log.instructions.push((out.mode, i));
        }
        if let Some(upload_id) = self.fw.activated() {
            let mode = out.transitions.first().map_or_else(|| format!("{:?}", out.mode), |t| t.from.clone());
            self.log.activations.push(ActivationRecord { t_s, upload_id, mode, previous_phase_s: self.log.last_phase, previous_cycles: self.log.last_cycles });
        }
        self.log.last_phase = out.trace.map_or(0.0, |t| t.1 as f64);
        self.log.last_cycles = out.cycles;
        self.log.missed_transitions = self.log.missed_transitions.saturating_add(out.missed_transitions);
        for tr in out.transitions.iter() {
            self.log.transitions.push(TransitionRecord { t_s, ..tr.clone() });
            if tr.to == "Damp" {
                if std::env::var("STRIDER_EMULATE_DEBUG").is_ok() {
                    eprintln!("damp at {t_s}: {:?}: q {:?} v {:?} contacts {:?}", tr.cause, m.q, m.v, self.sim.contacts().iter().map(|c| c.mode).collect::<Vec<_>>());
                }
                self.log.damp_at.push((t_s, tr.cause.clone()));
            }
            if tr.to == "Track" && tr.cause == "Start" {
                self.log.start_s = Some(t_s);
                self.log.gait_start_s = None;
            }
        }
        // after a fall the simulator stands still: the firmware tracks a
        // frozen robot, which is neither tracking nor gait cycles
        let gait = out.mode == ControlMode::Track && !out.approaching && self.log.fell.is_none();
        if gait && self.log.start_s.is_some() && self.log.gait_start_s.is_none() {
            self.log.gait_start_s = Some(t_s);
            self.log.start_x = self.sim.q().first().copied().unwrap_or(0.0);
        }
        if gait {
            self.log.track_steps += 1;
            for j in 0..NJ {
                let e = out.tracking_error.get(j).copied().unwrap_or(0.0) as f64;
                self.log.sum_sq[j] += e * e;
                self.log.max_abs[j] = self.log.max_abs[j].max(e.abs());
                let w = self.sim.v().get(6 + j).copied().unwrap_or(0.0).abs() / self.speed_limits[j];
                self.log.peak_speed_ratio[j] = self.log.peak_speed_ratio[j].max(w);
            }
            if let Some(s) = out.s_h {
                let s = s as f64;
                self.log.min_s_h = Some(self.log.min_s_h.map_or(s, |m: f64| m.min(s)));
            }
            self.log.cycles = out.cycles;
        }
        self.log.mode = Some(out.mode);
        if self.trace_every.is_some_and(|every| self.steps.is_multiple_of(every)) {
            let c: String = self.sim.contacts().iter().map(|c| match c.mode { crate::sim::ContactMode::Free => '-', crate::sim::ContactMode::Stick => 'S', _ => '~' }).collect();
            let (planned, phase) = out.trace.unwrap_or((0, f32::NAN));
            let fz: Vec<String> = self.sim.contacts().iter().map(|c| format!("{:.2}", c.force[2])).collect();
            let pz: Vec<String> = self.sim.contacts().iter().map(|c| format!("{:.1}", c.position[2] * 1e3)).collect();
            let q = self.sim.q();
            let mut qb = [0.0f32; 7];
            for (o, x) in qb.iter_mut().zip(q.iter()) {
                *o = *x as f32;
            }
            let (bq, bv) = bryant_base_from_quaternion(&qb, &[0.0; 6]);
            let _ = bv;
            let vj = self.sim.v().iter().skip(6).enumerate().fold((0.0f64, 0usize), |a, (j, b)| if b.abs() > a.0 { (b.abs(), j) } else { a });
            eprintln!(
                "t {t_s:.3} x {:.4} y {:.4} z {:.4} roll {:.3} pitch {:.3} w [{:.3} {:.3} {:.3}] |qd|max {:.2} (joint {}) contacts {c} planned {planned:04b} phase {phase:.3} fz [{}] foot z mm [{}] tau {:?}",
                q[0],
                q[1],
                q[2],
                bq[3],
                bq[4],
                self.sim.v()[3],
                self.sim.v()[4],
                self.sim.v()[5],
                vj.0,
                vj.1,
                fz.join(" "),
                pz.join(" "),
                out.tau.map(|t| (t * 1e3).round() / 1e3)
            );
        }
        for (t, o) in self.tau.iter_mut().zip(out.tau.iter()) {
            *t = if o.is_finite() { *o as f64 } else { 0.0 };
        }
        self.steps += 1;
        if self.log.fell.is_none() {
            let t_next = self.steps as f64 * PERIOD_US as f64 * 1e-6;
            if let Err(e) = self.sim.advance(&self.tau, t_next) {
                self.log.fell = Some(format!("simulation failed: {e}"));
            } else {
                let q = self.sim.q();
                let (z, qx, qy) = (q.get(2).copied().unwrap_or(0.0), q.get(3).copied().unwrap_or(0.0), q.get(4).copied().unwrap_or(0.0));
                // tilt of the torso's z axis from the vertical: cos = 1 − 2(qx² + qy²)
                let tilt = (1.0 - 2.0 * (qx * qx + qy * qy)).clamp(-1.0, 1.0).acos();
                if !z.is_finite() || z < 0.06 {
                    self.log.fell = Some(format!("torso at {z:.3} m at t = {t_next:.3} s"));
                } else if tilt > 0.6 {
                    self.log.fell = Some(format!("torso tilted {tilt:.2} rad at t = {t_next:.3} s"));
                }
            }
        }
    }
}

impl<F: Firmware> SimDevice for Device<F> {
    fn receive(&mut self, now_us: u64, f: &SimFrame) {
        self.fw.receive(now_us, &f.data);
    }
    fn transmit(&mut self, _now_us: u64) -> Option<SimFrame> {
        let out = self.fw.transmit()?;
        self.log.frames_out += 1;
        Some(SimFrame { id: 0, data: out })
    }
    fn tick(&mut self, now_us: u64) {
        self.control_step(now_us);
    }
}

/// The emulated rig: the medium with the device, and the host's transport on it.
pub struct Rig<F: Firmware = Sil> {
    /// The medium (and through it the device).
    pub sim: Sim<Device<F>>,
    /// The host's transport.
    pub transport: SerialTransport<SimSerialPort<Device<F>>, Sim<Device<F>>>,
}

impl Rig {
    /// A standing robot, the firmware (software in the loop, as [`Sil::new`]
    /// builds it) Idle, faults per `opts`.
    pub fn new(opts: &EmulateOptions) -> anyhow::Result<Self> {
        Rig::with_firmware(Sil::new(opts)?, opts)
    }
}

impl<F: Firmware> Rig<F> {
    /// A standing robot driven by `fw`, faults per `opts`.
    pub fn with_firmware(fw: F, opts: &EmulateOptions) -> anyhow::Result<Self> {
        let dev = Device::with_firmware(fw, opts)?;
        let sim = Sim::new(Medium::Serial { baud: opts.baud }, dev, Duration::from_micros(PERIOD_US));
        let f = FaultConfig { drop: opts.loss, corrupt: opts.corrupt, ..FaultConfig::NONE };
        sim.set_faults(f, f, opts.seed);
        let transport = SerialTransport::new(sim.serial_port(), sim.clone(), "emulated serial");
        Ok(Rig { sim, transport })
    }
}

/// The table's planned forward distance per cycle: how far the torso moves
/// if the stance feet do not slip — the stance feet's summed travel back
/// relative to their hips (planar leg kinematics of flexion and knee) over
/// their summed stance fractions of the cycle.
pub fn planned_distance_per_cycle(table: &GaitTable) -> f64 {
    let legs = builtin::legs();
    let foot_x = |i: usize, leg: usize| -> f64 {
        let q = table.samples.get(i).map_or(&[][..], |s| s.q.as_slice());
        let (h, k) = (q.get(3 * leg + 1).copied().unwrap_or(0.0) as f64, q.get(3 * leg + 2).copied().unwrap_or(0.0) as f64);
        -(builtin::THIGH_LENGTH * h.sin() + legs[leg].shank_length * (h + k).sin())
    };
    stance_travel(table, foot_x)
}

/// [`planned_distance_per_cycle`] for the emulated `robot`: for a URDF
/// robot with each foot's forward position relative to the torso from the
/// forward kinematics of `model`, the plant's (level torso).
pub fn planned_distance(robot: &EmuRobot, model: &RobotModel, table: &GaitTable) -> anyhow::Result<f64> {
    if *robot == EmuRobot::Quadruped {
        return Ok(planned_distance_per_cycle(table));
    }
    let feet = robot.feet();
    let mut x = Vec::with_capacity(table.samples.len());
    for s in &table.samples {
        let joints: Vec<f64> = s.q.iter().map(|v| f64::from(*v)).collect();
        x.push(stance::feet_in_base(model, &feet, &joints)?.iter().map(|p| p.x).collect::<Vec<f64>>());
    }
    Ok(stance_travel(table, |i, leg| x.get(i).and_then(|f| f.get(leg)).copied().unwrap_or(0.0)))
}

/// The forward distance per cycle from `foot_x(sample, foot)` (m, forward
/// position of the foot relative to the torso at a sample).
fn stance_travel(table: &GaitTable, foot_x: impl Fn(usize, usize) -> f64) -> f64 {
    let n = table.samples.len();
    if n < 2 {
        return 0.0;
    }
    // every stance foot moves back relative to the hips at the torso's
    // speed, so the summed stance travel of all feet is the distance times
    // the summed stance fractions (2 for a trot of duty factor 0.5)
    let (mut travel, mut stance_intervals) = (0.0, 0usize);
    for leg in 0..4.min(table.feet.len()) {
        for i in 0..n {
            let (a, b) = (&table.samples[i], &table.samples[(i + 1) % n]);
            if a.contacts.get(leg) == Some(&true) && b.contacts.get(leg) == Some(&true) {
                travel += foot_x(i, leg) - foot_x((i + 1) % n, leg);
                stance_intervals += 1;
            }
        }
    }
    if stance_intervals == 0 {
        return 0.0;
    }
    travel * n as f64 / stance_intervals as f64
}

fn drain(transport: &mut impl Transport) {
    while let Ok(Some(_)) = transport.recv(Duration::ZERO) {}
}

/// Runs `table` (or, with `stand_only`, only the standing pose) in software
/// in the loop and reports.
pub fn run(table: Option<&GaitTable>, opts: &EmulateOptions) -> anyhow::Result<EmulateReport> {
    run_with(Sil::new(opts)?, table, opts)
}

/// Runs the scenario of [`run`] with the firmware side `fw`.
pub fn run_with<F: Firmware>(fw: F, table: Option<&GaitTable>, opts: &EmulateOptions) -> anyhow::Result<EmulateReport> {
    let mut rig = Rig::with_firmware(fw, opts)?;
    let sim = rig.sim.clone();
    let mut stance = "default".to_string();
    let feet = opts.robot.feet();
    if let (Some(table), true, false) = (table, opts.stand_in_table, opts.stand_only) {
        let first = table.samples.first().context("the table has no samples")?;
        let joints: Vec<f64> = first.q.iter().map(|x| f64::from(*x)).collect();
        stance = sim
            .with_device(|d| -> anyhow::Result<String> {
                let (q, spread) = stance::stand_in(d.sim.model(), &feet, &joints)?;
                if spread <= stance::MAX_FOOT_SPREAD {
                    d.sim.set_state(0.0, &q, &[0.0; NV])?;
                    return Ok(format!("the table's first posture (feet within {:.1} mm of the ground)", spread * 1e3));
                }
                // a gait that never has four feet down (the amble): its
                // first posture on three feet, if that stands
                // the table's planned contacts at its first sample, as bits
                // in the robot's foot order
                let planned = feet.iter().enumerate().fold(0u8, |bits, (i, name)| {
                    let down = table.feet.iter().position(|f| f == name).and_then(|k| first.contacts.get(k)).copied().unwrap_or(false);
                    if down { bits | (1 << i) } else { bits }
                });
                match stance::stand_on_three(d.sim.model(), &feet, &joints, planned)? {
                    Some(t) if t.margin >= stance::MIN_STATIC_MARGIN => {
                        d.sim.set_state(0.0, &t.q, &[0.0; NV])?;
                        Ok(format!(
                            "the table's first posture on three feet ({} {:.1} mm up; centre of mass {:.1} mm inside the support triangle)",
                            feet.get(t.lifted).map_or("?", String::as_str),
                            t.lift * 1e3,
                            t.margin * 1e3
                        ))
                    }
                    _ => Ok(format!("default (the table's first posture has a foot {:.1} mm above the others and does not stand on three)", spread * 1e3)),
                }
            })
            .context("standing the robot in the table's first posture")?;
    }
    // the upload id and the first sequence number from the seed, not random:
    // their encoded lengths set the upload's time on the simulated line, and
    // with it the control step that takes `Start` (random ones made repeated
    // runs of one table differ, and a chaotic gait then walk or fall)
    let ids = opts.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let uopts = UploadOptions {
        timeout: Duration::from_millis(100),
        max_retries: 20,
        keepalive: Duration::from_millis(5),
        upload_id: Some((ids >> 16) as u16),
        ..UploadOptions::default()
    };
    let mut session = Session::with_first_seq(&mut rig.transport, (ids >> 48) as u16);
    // the firmware's first step is at t = 0: hold the standing posture
    session.request(Stage::Request("Hold"), HostMsg::Hold, &uopts)?;
    // then configure the controller, holding (in Idle the robot has no
    // torque, and on a lossy line the requests can take tens of ms)
    for (name, msg) in configuration_messages(opts)? {
        session.request(Stage::Request(name), msg, &uopts)?;
    }
    let stand = Duration::from_secs_f64(opts.stand_s.max(0.0));
    let mut counter = 0u32;
    let beat = |session: &mut Session<_>, counter: &mut u32, d: Duration| -> anyhow::Result<()> {
        let mut left = d;
        while !left.is_zero() {
            let dt = left.min(opts.heartbeat);
            session.send(&HostMsg::Heartbeat { counter: *counter })?;
            *counter = counter.wrapping_add(1);
            sim.run_for(dt);
            drain(session.transport());
            left -= dt;
        }
        Ok(())
    };
    beat(&mut session, &mut counter, stand)?;
    let mut upload_s = 0.0;
    let mut planned = 0.0;
    let mut second = None;
    if let (Some(table), false) = (table, opts.stand_only) {
        let (header, samples) = table.to_wire()?;
        let t0 = session.transport().now();
        session.upload(&header, &samples, &uopts, &mut |_, _| {})?;
        upload_s = (session.transport().now() - t0).as_secs_f64();
        // the committed table becomes active at the controller's next step
        // (in Hold every step is a boundary): let a few periods pass
        beat(&mut session, &mut counter, Duration::from_millis(5))?;
        session.request(Stage::Request("Start"), HostMsg::Start, &uopts)?;
        // the approach to the table's first sample: the gait clock waits
        // (the link acknowledges Start before the controller's next step
        // takes it: allow a few periods for Track to begin)
        let asked = session.transport().now();
        let approach_end = asked + Duration::from_secs_f64(2.0 * f64::from(MAX_APPROACH_S) + 0.05);
        while session.transport().now() < approach_end {
            let (started, mode) = sim.with_device(|d| (d.log.gait_start_s.is_some(), d.log.mode));
            let waiting = mode == Some(ControlMode::Track) || (mode == Some(ControlMode::Hold) && session.transport().now() < asked + Duration::from_millis(20));
            if started || !waiting {
                break;
            }
            beat(&mut session, &mut counter, opts.heartbeat.min(Duration::from_millis(5)))?;
        }
        let period = table.period as f64;
        // the clock wraps at the step after the last one of a cycle
        let run_for = Duration::from_secs_f64(period * opts.cycles as f64) + Duration::from_micros(2 * PERIOD_US);
        planned = sim.with_device(|d| planned_distance(&opts.robot, d.sim.model(), table))? * opts.cycles as f64;
        // timed from the gait's start (the first step after the approach),
        // which the device logged
        let start = sim.with_device(|d| d.log.gait_start_s).map_or_else(|| session.transport().now(), Duration::from_secs_f64);
        let end = start + run_for;
        if let Some(n) = opts.nan_after_start {
            let at = (start + n).as_micros() as u64 / PERIOD_US;
            sim.with_device(|d| d.nan_at_step = Some(at));
        }
        match opts.cut_after_start {
            Some(c) if c < run_for => {
                let d = (start + c).saturating_sub(session.transport().now());
                beat(&mut session, &mut counter, d)?;
                let cut = FaultConfig { drop: 1.0, ..FaultConfig::NONE };
                sim.reconfigure_faults(cut, cut);
                let d = end.saturating_sub(session.transport().now());
                beat(&mut session, &mut counter, d)?;
            }
            _ => match &opts.second_upload {
                Some((after, header, samples)) if *after < run_for => {
                    let d = (start + *after).saturating_sub(session.transport().now());
                    beat(&mut session, &mut counter, d)?;
                    let t0 = session.transport().now();
                    let second_opts = UploadOptions { upload_id: uopts.upload_id.map(|id| id.wrapping_add(1)), ..uopts };
                    let r = session.upload(header, samples, &second_opts, &mut |_, _| {});
                    second = Some(r.map(|_| t0.as_secs_f64()).map_err(|e| e.to_string()));
                    let left = end.saturating_sub(session.transport().now());
                    beat(&mut session, &mut counter, left)?;
                }
                _ => {
                    let d = end.saturating_sub(session.transport().now());
                    beat(&mut session, &mut counter, d)?
                }
            },
        }
    }
    let frames_sent = session.transport().counters().frames_sent;
    let frames_retransmitted = session.retransmissions();
    drop(session);
    let counts = sim.fault_counts();
    if let Some(e) = sim.with_device(|d| d.log.failed.clone()) {
        anyhow::bail!("the firmware failed: {e}");
    }
    let report = sim.with_device(|d| {
        let l = &d.log;
        let n = l.track_steps.max(1) as f64;
        let rms: Vec<f64> = l.sum_sq.iter().map(|s| (s / n).sqrt()).collect();
        let all = (l.sum_sq.iter().sum::<f64>() / (n * NJ as f64)).sqrt();
        let q = d.sim.q();
        let end_s = d.steps as f64 * PERIOD_US as f64 * 1e-6;
        EmulateReport {
            law: format!("{:?}", opts.law),
            plant: opts.plant,
            plant_lag_s: if l.fell.is_some() { 0.0 } else { (end_s - d.sim.time()).max(0.0) },
            fell: l.fell.is_some(),
            fall_reason: l.fell.clone(),
            distance_m: if l.gait_start_s.is_some() { q.first().copied().unwrap_or(0.0) - l.start_x } else { 0.0 },
            planned_distance_m: planned,
            tracking_rms_rad: rms,
            tracking_max_rad: l.max_abs.to_vec(),
            tracking_rms_all_rad: all,
            peak_speed_ratio: l.peak_speed_ratio.to_vec(),
            min_s_h: l.min_s_h,
            frames_sent,
            frames_retransmitted,
            frames_received_from_firmware: l.frames_out,
            transitions: l.transitions.clone(),
            missed_transitions: l.missed_transitions,
            cycles_completed: l.cycles,
            track_steps: l.track_steps,
            start_s: l.start_s,
            stance: stance.clone(),
            gait_start_s: l.gait_start_s,
            end_s,
            final_mode: l.mode.map_or("Idle".into(), |m| format!("{m:?}")),
            final_height_m: q.get(2).copied().unwrap_or(0.0),
            upload_s,
            injected_dropped: counts.iter().map(|c| c.dropped).sum(),
            injected_corrupted: counts.iter().map(|c| c.corrupted).sum(),
            instructions_per_step: InstructionStats::of(l.instructions.iter().filter(|(m, _)| *m == ControlMode::Track).map(|(_, i)| *i)),
            instructions_per_hold_step: InstructionStats::of(l.instructions.iter().filter(|(m, _)| *m == ControlMode::Hold).map(|(_, i)| *i)),
            activations: l.activations.clone(),
            second_upload: second.clone(),
        }
    });
    Ok(report)
}

/// The first transition into Damp at or after `t_s`, with its cause.
pub fn first_damp_after(report: &EmulateReport, t_s: f64) -> Option<&TransitionRecord> {
    report.transitions.iter().find(|t| t.to == "Damp" && t.t_s >= t_s - 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emulate_stands_in_hold() {
        let opts = EmulateOptions { stand_s: 0.3, stand_only: true, ..EmulateOptions::default() };
        let r = run(None, &opts).unwrap();
        assert!(!r.fell, "{r:?}");
        assert_eq!(r.final_mode, "Hold");
    }

    #[test]
    fn emulate_planned_distance_of_the_trot_is_stride_over_duty() {
        for duty in [0.5, 0.6, 0.75] {
            let p = trot_table::TrotParams { duty, ..trot_table::TrotParams::default() };
            let d = planned_distance_per_cycle(&trot_table::trot_table(&p));
            // the torso moves `stride` during each stance of `duty` periods
            let want = p.speed() * p.period;
            assert!((want - p.stride / duty).abs() < 1e-12);
            assert!((d - want).abs() < 0.02 * want, "duty {duty}: {d} vs {want}");
        }
    }
}
