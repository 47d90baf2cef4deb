//! The control loop: one [`Controller::step`] per control period.

use super::approach::{self, Approach};
use super::computed_torque::{computed_torque, contact_points};
use super::config::{joint_limits, ControlConfig, Law};
use super::contact_forces::{ContactForces, FootPoint};
use super::foot_placement::FootPlacement;
use super::hold;
use super::touchdown::TouchdownWait;
use super::interpolate::Interpolator;
use super::limits::clamp_torques;
use super::measurement::Measurement;
use super::mode::{CauseExt, ControlMode, Transition};
use super::monitor::{check_measurement, joint_overspeed, FallDetector};
use super::pd::{damping, pd_feed_forward};
use super::phase::{Advance, GaitClock};
use super::port::LinkPort;
use super::reference::Reference;
use super::stability::stability;
use super::telemetry::record;
use crate::dynamics::forward_kinematics;
use crate::link::Command;
use crate::model::{Data, Joint, Model, ModelError};
use crate::spatial::Vec3;
use heapless::{Deque, Vec};
use strider_shared::gait::GaitTable;
use strider_shared::msg::{Fault, TableId, TransitionCause};
use strider_shared::{MAX_FEET, MAX_JOINTS};

/// Transitions the controller keeps (oldest dropped first).
pub const TRANSITION_LOG: usize = 16;
/// Most transitions one step can make (a safety one, then commands).
pub const MAX_STEP_TRANSITIONS: usize = 4;

/// Why a controller cannot be made for a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ControlError {
    /// The first body is not a Bryant-angle free-flyer.
    NotBryantBase,
    /// More actuated joints than [`MAX_JOINTS`].
    TooManyJoints,
    /// More feet than [`MAX_FEET`].
    TooManyFeet,
    /// A foot frame that the model does not have.
    NoSuchFrame,
    /// The model itself.
    Model(ModelError),
}

impl From<ModelError> for ControlError {
    fn from(e: ModelError) -> Self {
        ControlError::Model(e)
    }
}

/// Counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ControlStats {
    /// Steps run.
    pub steps: u32,
    /// Transitions made.
    pub transitions: u32,
    /// Host commands the transition table did not allow (or Start without a usable table).
    pub refused_commands: u32,
    /// Tables activated (at boundaries).
    pub table_switches: u32,
    /// Steps in which at least one torque was clamped.
    pub clamped_steps: u32,
    /// Telemetry records queued.
    pub telemetry: u32,
}

/// Everything one step produced.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutput {
    /// Commanded joint torques, N·m (first `n`): what to apply.
    pub tau: [f32; MAX_JOINTS],
    /// Actuated joints.
    pub n: usize,
    /// Mode after the step.
    pub mode: ControlMode,
    /// Fault code of the last safety transition (`Fault::None` after a command).
    pub fault: Fault,
    /// The reference tracked (Hold and Track).
    pub reference: Reference,
    /// `q_ref − q` per joint (zero outside Hold and Track).
    pub tracking_error: [f32; MAX_JOINTS],
    /// S_H, kg·m²/s (Hold and Track, two or more feet down).
    pub s_h: Option<f32>,
    /// The ZMP of the computed contact forces (computed torque only).
    pub zmp: Option<Vec3<f32>>,
    /// Centre of mass (world, m; Hold and Track).
    pub com: Vec3<f32>,
    /// The contact forces of the computed-torque solve.
    pub forces: ContactForces,
    /// Joints whose torque was clamped (bit mask).
    pub clamped: u16,
    /// Transitions made in this step.
    pub transitions: Vec<Transition, MAX_STEP_TRANSITIONS>,
    /// A table activated at this step's boundary.
    pub activated: Option<TableId>,
    /// Time within the gait period after the step, s.
    pub phase: f32,
    /// Completed gait cycles of the active table.
    pub cycles: u32,
    /// The approach to the table's first sample after a Start from Hold is
    /// running (the gait clock waits at phase 0; see [`super::approach`]).
    pub approaching: bool,
}

impl StepOutput {
    fn new(n: usize) -> Self {
        StepOutput {
            tau: [0.0; MAX_JOINTS],
            n,
            mode: ControlMode::Idle,
            fault: Fault::None,
            reference: Reference::new(),
            tracking_error: [0.0; MAX_JOINTS],
            s_h: None,
            zmp: None,
            com: Vec3::zeros(),
            forces: ContactForces::none(),
            clamped: 0,
            transitions: Vec::new(),
            activated: None,
            phase: 0.0,
            cycles: 0,
            approaching: false,
        }
    }
}

/// The onboard controller for a model with `NB` bodies and `NV` dofs whose
/// first body is a Bryant-angle free-flyer and whose other `NV − 6`
/// coordinates are the actuated joints (in the order of the gait table).
///
/// It holds the model, the dynamics workspace, the mode machine, the gait
/// clock and the posture to hold; the link (tables, commands, watchdog,
/// telemetry) is passed to every [`Controller::step`], so that a board, a
/// software-in-the-loop emulator or a test can each drive it with their own.
#[derive(Clone, Debug)]
pub struct Controller<const NB: usize, const NV: usize> {
    model: Model<f32, NB, NV>,
    data: Data<f32, NB, NV>,
    config: ControlConfig,
    foot_frames: [usize; MAX_FEET],
    nfeet: usize,
    nj: usize,
    effort: [f32; MAX_JOINTS],
    mode: ControlMode,
    fault: Fault,
    clock: GaitClock,
    interp: Interpolator,
    at_boundary: bool,
    hold_q: [f32; MAX_JOINTS],
    hold_contacts: u8,
    /// A Start from Hold: the approach is planned at the first Track step.
    approach_pending: bool,
    /// The running approach to the table's first sample.
    approach: Option<Approach>,
    fall: FallDetector,
    placement: FootPlacement,
    /// A liftoff waits for the touchdowns ([`super::touchdown`]).
    touchdown: TouchdownWait,
    /// The table's contacts at the current phase (before the measured ones
    /// replace them in the reference).
    planned: u8,
    bad_steps: u16,
    /// Consecutive steps with a joint beyond its overspeed bound.
    overspeed_steps: u16,
    out: StepOutput,
    log: Deque<Transition, TRANSITION_LOG>,
    stats: ControlStats,
}

impl<const NB: usize, const NV: usize> Controller<NB, NV> {
    /// A controller in Idle for `model` with the feet `foot_frames` (frame
    /// indices, in contact-flag bit order).
    pub fn new(model: Model<f32, NB, NV>, config: ControlConfig, foot_frames: &[usize]) -> Result<Self, ControlError> {
        if model.bodies.first().map(|b| b.joint) != Some(Joint::FreeFlyerBryant) {
            return Err(ControlError::NotBryantBase);
        }
        let nj = model.nv().saturating_sub(6);
        if nj > MAX_JOINTS {
            return Err(ControlError::TooManyJoints);
        }
        if foot_frames.len() > MAX_FEET {
            return Err(ControlError::TooManyFeet);
        }
        let mut feet = [0usize; MAX_FEET];
        for (o, f) in feet.iter_mut().zip(foot_frames) {
            if *f >= model.frames.len() {
                return Err(ControlError::NoSuchFrame);
            }
            *o = *f;
        }
        let mut effort = [f32::INFINITY; MAX_JOINTS];
        for (o, (e, _)) in effort.iter_mut().zip(joint_limits(&model)) {
            *o = e;
        }
        Ok(Controller {
            model,
            data: Data::new(),
            config,
            foot_frames: feet,
            nfeet: foot_frames.len(),
            nj,
            effort,
            mode: ControlMode::Idle,
            fault: Fault::None,
            clock: GaitClock::new(),
            interp: Interpolator::new(),
            at_boundary: true,
            hold_q: [0.0; MAX_JOINTS],
            hold_contacts: 0,
            approach_pending: false,
            approach: None,
            fall: FallDetector::default(),
            placement: FootPlacement::default(),
            touchdown: TouchdownWait::default(),
            planned: 0,
            bad_steps: 0,
            overspeed_steps: 0,
            out: StepOutput::new(nj),
            log: Deque::new(),
            stats: ControlStats::default(),
        })
    }

    /// The current mode.
    pub fn mode(&self) -> ControlMode {
        self.mode
    }
    /// The model.
    pub fn model(&self) -> &Model<f32, NB, NV> {
        &self.model
    }

    /// Sets the drives' armature (kg·m², or kg for a prismatic joint), one
    /// per actuated joint in joint order (`v` index minus the base's 6),
    /// on the controller's model ([`Model::set_armature`]). All or nothing:
    /// a slice of another length, a negative or non-finite entry, or an
    /// entry for a joint no drive turns (a spherical joint) leaves the
    /// model as it was.
    pub fn set_drive_armature(&mut self, armature: &[f32]) -> Result<(), ControlError> {
        if armature.len() != self.nj {
            return Err(ControlError::TooManyJoints);
        }
        if armature.iter().any(|a| !a.is_finite() || *a < 0.0) {
            return Err(ControlError::Model(ModelError::BadArmature));
        }
        // every coordinate after the base belongs to one body; a joint no
        // drive turns (more than 2 dofs) takes none. Checked before any is
        // set, in place (a copy of the model would cost the step as much as
        // the rest of it on the board)
        let slice = |b: &crate::model::Body<f32>| armature.get(b.idx_v.saturating_sub(6)..b.idx_v.saturating_sub(6) + b.joint.nv());
        for b in self.model.bodies.iter().skip(1) {
            let a = slice(b).ok_or(ControlError::TooManyJoints)?;
            if b.joint.nv() > 2 && a.iter().any(|x| *x != 0.0) {
                return Err(ControlError::Model(ModelError::BadArmature));
            }
        }
        for b in 1..self.model.bodies.len() {
            let Some(a) = self.model.bodies.get(b).and_then(slice) else { break };
            self.model.set_armature(b, a)?;
        }
        Ok(())
    }
    /// The configuration.
    pub fn config(&self) -> &ControlConfig {
        &self.config
    }
    /// Changes the torque law (takes effect at the next step).
    pub fn set_law(&mut self, law: Law) {
        self.config.law = law;
    }
    /// The last step's output.
    pub fn output(&self) -> &StepOutput {
        &self.out
    }
    /// The last [`TRANSITION_LOG`] transitions, oldest first.
    pub fn transitions(&self) -> impl Iterator<Item = &Transition> {
        self.log.iter()
    }
    /// The counters.
    pub fn stats(&self) -> ControlStats {
        self.stats
    }
    /// Number of actuated joints.
    pub fn joints(&self) -> usize {
        self.nj
    }

    fn all_feet(&self) -> u8 {
        ((1u16 << self.nfeet.min(8)) - 1) as u8
    }

    fn usable(&self, t: Option<&GaitTable>) -> bool {
        t.is_some_and(|t| usize::from(t.header.joint_count) == self.nj && !t.samples.is_empty() && t.header.period > 0.0)
    }

    /// Makes the transition `cause` leads to from the current mode, if any.
    fn transition(&mut self, cause: TransitionCause, m: &Measurement<NV>, posture: Option<&[f32; MAX_JOINTS]>) -> bool {
        let Some(to) = self.mode.next(cause) else {
            return false;
        };
        let t = Transition { step: self.stats.steps, t_us: m.t_us, from: self.mode, to, cause };
        if self.log.is_full() {
            let _ = self.log.pop_front();
        }
        let _ = self.log.push_back(t);
        let _ = self.out.transitions.push(t);
        self.stats.transitions = self.stats.transitions.wrapping_add(1);
        self.fault = cause.fault();
        self.mode = to;
        match to {
            ControlMode::Hold => {
                match posture {
                    Some(p) => self.hold_q = *p,
                    None => {
                        for (h, q) in self.hold_q.iter_mut().zip(m.joint_q()) {
                            *h = *q;
                        }
                    }
                }
                self.hold_contacts = match m.contacts {
                    Some(c) => c,
                    None => {
                        let feet = self.foot_frames.get(..self.nfeet).unwrap_or(&[]);
                        let q = m.q.get(..self.model.nv()).unwrap_or(&[]);
                        hold::feet_down(&self.model, &mut self.data, q, feet, self.config.hold_feet_tolerance).unwrap_or(self.all_feet())
                    }
                };
                self.fall.reset();
                self.placement.reset();
                self.touchdown.reset();
            }
            ControlMode::Track => {
                self.clock.reset();
                self.interp.reset();
                self.fall.reset();
                self.placement.reset();
                self.touchdown.reset();
                self.approach_pending = t.from == ControlMode::Hold && (self.config.approach_speed > 0.0 || self.config.spin_up_s > 0.0);
                self.approach = None;
            }
            _ => {}
        }
        true
    }

    /// One control step at the measurement `m`: table boundary, watchdog,
    /// commands, monitors, torques, telemetry. Returns the output; apply
    /// `tau[..n]` to the joints until the next step.
    pub fn step<L: LinkPort>(&mut self, link: &mut L, m: &Measurement<NV>) -> &StepOutput {
        self.stats.steps = self.stats.steps.wrapping_add(1);
        self.out.transitions.clear();
        self.out.activated = None;

        // 1. a committed table starts only at a cycle boundary (any step when
        //    not tracking, the wrap of the gait clock when tracking)
        if self.mode != ControlMode::Track || self.at_boundary {
            if let Some(id) = link.take_pending_at_boundary() {
                self.out.activated = Some(id);
                self.stats.table_switches = self.stats.table_switches.wrapping_add(1);
                self.interp.reset();
                let within = link.active_table().is_some_and(|t| self.clock.within(t.header.period));
                if self.mode != ControlMode::Track || !within {
                    self.clock.reset();
                }
            }
        }
        self.at_boundary = false;

        // 2. safety events: measurement, then watchdog
        let mut safety = false;
        self.overspeed_steps = if joint_overspeed(&self.model, &self.config, m) { self.overspeed_steps.saturating_add(1) } else { 0 };
        let overspeed = self.overspeed_steps >= self.config.overspeed_steps.max(1);
        let checked = check_measurement(m).and(if overspeed { Err(TransitionCause::OutOfRange) } else { Ok(()) });
        match checked {
            Err(c) => {
                self.bad_steps = self.bad_steps.saturating_add(1);
                let cause = if self.mode == ControlMode::Damp && self.bad_steps >= self.config.sensor_fault_steps { TransitionCause::SensorLost } else { c };
                safety = self.transition(cause, m, None);
            }
            Ok(()) => self.bad_steps = 0,
        }
        let expired = link.must_damp(m.t_us);
        if !safety && expired {
            safety = self.transition(TransitionCause::LinkTimeout, m, None);
        }
        let measurement_ok = self.bad_steps == 0;

        // 3. host commands (after a safety transition only Damp and Stop)
        while let Some(c) = link.take_command() {
            let cause = match c {
                Command::SetGains { kp, kd } => {
                    for (o, g) in self.config.kp.iter_mut().zip(kp.iter()) {
                        *o = *g;
                    }
                    for (o, g) in self.config.kd.iter_mut().zip(kd.iter()) {
                        *o = *g;
                    }
                    continue;
                }
                Command::SetArmature { armature } => {
                    // a model change while tracking would step the
                    // computed torques: only outside Track
                    if self.mode == ControlMode::Track || self.set_drive_armature(&armature).is_err() {
                        self.stats.refused_commands = self.stats.refused_commands.wrapping_add(1);
                    }
                    continue;
                }
                Command::SetLaw(law) => {
                    if self.mode == ControlMode::Track {
                        self.stats.refused_commands = self.stats.refused_commands.wrapping_add(1);
                    } else {
                        self.set_law(law.into());
                    }
                    continue;
                }
                Command::Start => TransitionCause::Start,
                Command::Hold => TransitionCause::Hold,
                Command::Damp => TransitionCause::Damp,
                Command::Stop => TransitionCause::Stop,
            };
            let allowed = match cause {
                TransitionCause::Start => !safety && !expired && measurement_ok && self.usable(link.active_table()),
                TransitionCause::Hold => !safety && !expired && measurement_ok,
                _ => true,
            };
            if !(allowed && self.transition(cause, m, None)) {
                self.stats.refused_commands = self.stats.refused_commands.wrapping_add(1);
            }
        }

        // 4. torques of the mode (with the fall detector in Hold and Track)
        let r = self.run_mode(link, m);
        if let Err(cause) = r {
            let _ = self.transition(cause, m, None);
            // the new mode's torques: damping (fall) or none (fault)
            self.out.reference.n = 0;
            if self.run_mode(link, m).is_err() {
                self.out.tau = [0.0; MAX_JOINTS];
            }
        }

        // 5. the gait clock; a wrap is the next step's boundary
        let approaching = self.mode == ControlMode::Track && self.approach.is_some();
        if self.mode == ControlMode::Track {
            let (period, repeats) = link.active_table().map_or((0.0, false), |t| (t.header.period, t.header.repeats));
            let mut dt_us = self.advance_approach();
            let waits = self.config.touchdown_wait_s > 0.0 && m.contacts.is_some();
            match (waits, approaching, link.active_table()) {
                (true, false, Some(t)) => {
                    let next = self.interp.contacts_at(t, self.clock.phase() + dt_us as f32 * 1.0e-6);
                    dt_us = self.touchdown.decide(&self.config, self.planned, next, m.contacts, dt_us);
                }
                _ => self.touchdown.reset(),
            }
            match self.clock.advance(dt_us, period, repeats) {
                Advance::Within => {}
                Advance::Wrapped => self.at_boundary = true,
                Advance::Ended => {
                    self.at_boundary = true;
                    let end = self.out.reference.q;
                    let _ = self.transition(TransitionCause::TableEnded, m, Some(&end));
                }
            }
        }

        // 6. telemetry
        self.out.mode = self.mode;
        self.out.fault = self.fault;
        self.out.phase = self.clock.phase();
        self.out.cycles = self.clock.cycles();
        self.out.approaching = approaching;
        let every = self.config.telemetry_every.max(1);
        if self.stats.steps.is_multiple_of(every) || !self.out.transitions.is_empty() {
            let n = self.nj;
            let t = record(
                m.t_us,
                self.mode.wire(),
                self.fault,
                m.joint_q(),
                m.joint_v(),
                self.out.tau.get(..n).unwrap_or(&[]),
                self.out.tracking_error.get(..n).unwrap_or(&[]),
                self.out.s_h,
                self.stats.transitions,
                self.log.back().map(Transition::wire),
            );
            link.send_telemetry(t);
            self.stats.telemetry = self.stats.telemetry.wrapping_add(1);
        }
        &self.out
    }

    /// The torques of the current mode into `self.out`. `Err`: a fall or an
    /// internal fault that must change the mode.
    fn run_mode<L: LinkPort>(&mut self, link: &L, m: &Measurement<NV>) -> Result<(), TransitionCause> {
        let n = self.nj;
        self.out.tau = [0.0; MAX_JOINTS];
        self.out.tracking_error = [0.0; MAX_JOINTS];
        self.out.clamped = 0;
        self.out.s_h = None;
        self.out.zmp = None;
        self.out.forces = ContactForces::none();
        match self.mode {
            ControlMode::Idle | ControlMode::Fault => Ok(()),
            ControlMode::Damp => {
                damping(self.config.damping, m.joint_v(), n, &mut self.out.tau);
                let inf = [f32::INFINITY; MAX_JOINTS];
                let mut tau = self.out.tau;
                self.out.clamped = clamp_torques(&mut tau, n, m.joint_v(), &self.config.actuators, &self.effort, &inf);
                for (o, t) in self.out.tau.iter_mut().zip(tau.iter()) {
                    *o = if t.is_finite() { *t } else { 0.0 };
                }
                Ok(())
            }
            ControlMode::Hold | ControlMode::Track => self.track(link, m),
        }
    }

    /// Moves a running approach on by one period; returns how far the gait
    /// clock moves in it, µs (the period times the approach's pace).
    fn advance_approach(&mut self) -> u32 {
        let dt = self.config.dt_us();
        let Some(a) = self.approach.as_mut() else {
            return dt;
        };
        let (rate, _) = a.rate();
        a.advance(dt as f32 * 1e-6);
        if a.done() {
            self.approach = None;
        }
        (dt as f32 * rate.clamp(0.0, 1.0) + 0.5) as u32
    }

    /// After a Start from Hold the reference `r` (the table at phase 0) is
    /// replaced by the approach to it (see [`super::approach`]).
    fn approach_reference(&mut self, r: &mut Reference) {
        if self.approach_pending {
            self.approach_pending = false;
            let c = &self.config;
            let d = if c.approach_speed > 0.0 { approach::move_duration(&self.hold_q, r, &c.actuators, c.approach_speed, c.approach_min_s) } else { 0.0 };
            self.approach = Some(Approach::new(&self.hold_q, self.hold_contacts, r, d, c.spin_up_s));
        }
        if let Some(a) = &self.approach {
            a.reference(r);
        }
    }

    fn track<L: LinkPort>(&mut self, link: &L, m: &Measurement<NV>) -> Result<(), TransitionCause> {
        let n = self.nj;
        let mut kinematics_done = false;
        let mut r = if self.mode == ControlMode::Hold {
            Reference::hold(&self.hold_q, n, &self.config.kp, &self.config.kd, self.hold_contacts)
        } else {
            let mut r = Reference::new();
            let table = link.active_table().filter(|t| self.usable(Some(t))).ok_or(TransitionCause::Internal)?;
            if !self.interp.sample(table, self.clock.phase(), &self.config.kp, &self.config.kd, &mut r) || r.n != n {
                return Err(TransitionCause::Internal);
            }
            self.approach_reference(&mut r);
            self.planned = r.contacts;
            if self.approach.is_none() {
                if self.touchdown.holding() {
                    // the plan stands still in time
                    r.qd = [0.0; MAX_JOINTS];
                    r.qdd = [0.0; MAX_JOINTS];
                }
                let feet = self.foot_frames.get(..self.nfeet).unwrap_or(&[]);
                let reach = self.touchdown.reaching();
                kinematics_done = self.placement.apply(&self.model, &mut self.data, &self.config, feet, &m.q, &m.v, &mut r, reach).map_err(|_| TransitionCause::Internal)?;
            }
            r
        };
        if let Some(c) = m.contacts {
            r.contacts = c;
        }
        // PD holding a posture (Hold, the approach's move): the posture's
        // static torques on the feet down are the feed-forward
        let at_rest = self.mode == ControlMode::Hold || self.approach.as_ref().is_some_and(Approach::moving);
        let mut rest_forces = None;
        if self.config.law == Law::PdFeedForward && self.config.hold_gravity && at_rest {
            let feet = self.foot_frames.get(..self.nfeet).unwrap_or(&[]);
            let q = m.q.get(..self.model.nv()).unwrap_or(&[]);
            let f = hold::static_torques(&self.model, &mut self.data, q, feet, r.contacts, self.config.force_regularization, &mut r.tau_ff)
                .map_err(|_| TransitionCause::Internal)?;
            rest_forces = Some(f);
        }
        let mut tau = [0.0f32; MAX_JOINTS];
        let forces = match self.config.law {
            Law::PdFeedForward => {
                pd_feed_forward(&r, m.joint_q(), m.joint_v(), &mut tau);
                if !kinematics_done {
                    let nv = self.model.nv();
                    forward_kinematics(&self.model, &mut self.data, m.q.get(..nv).unwrap_or(&[]), Some(m.v.get(..nv).unwrap_or(&[])), None)
                        .map_err(|_| TransitionCause::Internal)?;
                }
                rest_forces
            }
            Law::ComputedTorque => Some(
                computed_torque(&self.model, &mut self.data, &self.config, &r, &m.q, &m.v, self.foot_frames.get(..self.nfeet).unwrap_or(&[]), &mut tau)
                    .map_err(|_| TransitionCause::Internal)?,
            ),
        };
        let mut feet = [FootPoint { foot: 0, body: 0, point: Vec3::zeros() }; MAX_FEET];
        let k = contact_points(&self.model, &self.data, self.foot_frames.get(..self.nfeet).unwrap_or(&[]), r.contacts, &mut feet)
            .map_err(|_| TransitionCause::Internal)?;
        let rep = stability(&self.model, &mut self.data, feet.get(..k).unwrap_or(&[]), forces.as_ref(), self.config.v_tip_max, self.config.ground_z)
            .map_err(|_| TransitionCause::Internal)?;
        self.out.s_h = rep.s_h;
        self.out.zmp = rep.zmp;
        self.out.com = rep.com;
        if let Some(f) = forces {
            self.out.forces = f;
        }
        for (e, (qr, qm)) in self.out.tracking_error.iter_mut().zip(r.q.iter().zip(m.joint_q())).take(n) {
            *e = qr - qm;
        }
        self.out.reference = r;
        if let Some(c) = self.fall.check(&self.model, &self.config, m, rep.s_h, u32::try_from(k).unwrap_or(0)) {
            return Err(c);
        }
        let clamped = clamp_torques(&mut tau, n, m.joint_v(), &self.config.actuators, &self.effort, &r.tau_max);
        if !tau.iter().take(n).all(|t| t.is_finite()) {
            return Err(TransitionCause::Internal);
        }
        self.out.tau = tau;
        self.out.clamped = clamped;
        if clamped != 0 {
            self.stats.clamped_steps = self.stats.clamped_steps.wrapping_add(1);
        }
        Ok(())
    }
}
