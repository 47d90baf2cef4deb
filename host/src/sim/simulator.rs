//! The event-driven simulation loop.
//!
//! Between events, the state `x = [q; v]` is integrated by RK4 on a fixed grid
//! or by Dormand-Prince 5(4) with step-size control. After every step the
//! event functions of [`super::events`] are evaluated; if one crossed zero,
//! the step is redone to the located event time, the contact mode changes
//! (touchdown: the impact map, eq. 7, then contact; liftoff: free; slip:
//! Coulomb sliding; stick: held again), the new mode is made consistent
//! (feet that would pull are released, forces outside the cone slide), and
//! integration restarts. Output samples and controller samples fall on exact
//! step ends.

use super::config::SimConfig;
use super::contact_mode::{ContactMode, ContactState, EventKind, EventRecord, Foot};
use super::controller::{ActuatorFn, Controller};
use super::error::{check_finite, check_len, check_time, SimError};
use super::events::{event_kind, event_values, locate, normal_speed, split_force, tangential_velocity, touchdown_value};
use super::integrator::{dopri5_step, rk4_step, Integrator, Ode, Stages};
use super::mode_dynamics::{FootKin, Plant};
use super::terrain::Terrain;
use super::trajectory::{Sample, Trajectory};
use strider_firmware::dynamics::{
    center_of_mass, centroidal_momentum, forward_kinematics, kinetic_energy, potential_energy, ContactKind,
};
use strider_firmware::model::Model;

/// How deep a foot of the initial state may be in the ground before
/// [`Simulator::set_state`] refuses it (m); feet within this distance of the
/// ground start in contact.
pub const INITIAL_CONTACT_DISTANCE: f64 = 1e-7;

/// A normal impulse below minus this pulls (N·s).
const IMPULSE_TOLERANCE: f64 = 1e-12;

/// The hybrid simulator of a robot with at most `NB` bodies and `NV` dofs.
pub struct Simulator<const NB: usize, const NV: usize> {
    plant: Plant<NB, NV>,
    t: f64,
    x: Vec<f64>,
    f0: Option<Vec<f64>>,
    g0: Vec<f64>,
    h: f64,
    st: Stages,
    x1: Vec<f64>,
    kin: Vec<FootKin>,
    events: Vec<EventRecord>,
    grid_t0: f64,
    grid_n: u64,
    next_control: f64,
    steps: u64,
    evals_at_instant: usize,
    initialized: bool,
    /// Spare buffers for the derivative and the event values at a step's
    /// end, and the normalized state a sampled controller reads: kept so
    /// that a step allocates nothing.
    f_spare: Vec<f64>,
    g_spare: Vec<f64>,
    ctl_x: Vec<f64>,
}

impl<const NB: usize, const NV: usize> Simulator<NB, NV> {
    /// A simulator of `model` whose feet are the frames named in `feet`, each
    /// with its contact kind, on level ground at `z = 0`, with zero torque.
    pub fn new(model: Model<f64, NB, NV>, feet: &[(&str, ContactKind)], config: SimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let mut fs = Vec::new();
        for (name, kind) in feet {
            let frame = model.frame_index(name).ok_or_else(|| SimError::NoSuchFrame(name.to_string()))?;
            fs.push(Foot { name: name.to_string(), frame, kind: *kind });
        }
        let rows: usize = fs.iter().map(|f| f.kind.rows()).sum();
        if rows > super::mode_dynamics::NC {
            return Err(SimError::BadConfig(format!("{rows} contact rows exceed the capacity")));
        }
        let n = model.nq() + model.nv();
        let mut x = vec![0.0; n];
        model.neutral(&mut x[..model.nq()])?;
        let h = config.dt;
        let plant = Plant::new(model, fs, config);
        Ok(Simulator {
            plant,
            t: 0.0,
            x,
            f0: None,
            g0: Vec::new(),
            h,
            st: Stages::new(n),
            x1: vec![0.0; n],
            kin: Vec::new(),
            events: Vec::new(),
            grid_t0: 0.0,
            grid_n: 0,
            next_control: 0.0,
            steps: 0,
            evals_at_instant: 0,
            initialized: false,
            f_spare: Vec::new(),
            g_spare: Vec::new(),
            ctl_x: Vec::new(),
        })
    }

    /// Replace the ground.
    pub fn set_terrain(&mut self, terrain: impl Terrain + 'static) {
        self.plant.terrain = Box::new(terrain);
        self.initialized = false;
    }
    /// Replace the controller.
    pub fn set_controller(&mut self, controller: impl Controller + 'static) {
        self.plant.controller = Box::new(controller);
        self.f0 = None;
    }
    /// Set an actuator model applied after the effort limits.
    pub fn set_actuator(&mut self, actuator: ActuatorFn) {
        self.plant.actuator = Some(actuator);
        self.f0 = None;
    }
    /// The model.
    pub fn model(&self) -> &Model<f64, NB, NV> {
        &self.plant.model
    }

    /// The plant (model, workspaces, feet, ground), for the simulator's own
    /// modules.
    pub(crate) fn plant_mut(&mut self) -> &mut Plant<NB, NV> {
        &mut self.plant
    }
    /// The settings.
    pub fn config(&self) -> &SimConfig {
        &self.plant.cfg
    }
    /// The feet.
    pub fn feet(&self) -> &[Foot] {
        &self.plant.feet
    }
    /// Time (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Configuration (length nq).
    pub fn q(&self) -> &[f64] {
        &self.x[..self.plant.model.nq()]
    }
    /// Velocity (length nv).
    pub fn v(&self) -> &[f64] {
        &self.x[self.plant.model.nq()..]
    }
    /// The contact state of each foot (forces from the last evaluation).
    pub fn contacts(&self) -> &[ContactState] {
        &self.plant.modes
    }
    /// Every event located since the last [`Simulator::set_state`].
    pub fn events(&self) -> &[EventRecord] {
        &self.events
    }
    /// Accepted steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Set the state at time `t`: checks it (finite, sizes, feet not inside
    /// the ground), normalizes the quaternions, puts the feet that touch the
    /// ground (within [`INITIAL_CONTACT_DISTANCE`]) in contact — through an
    /// impact if they move into it — and makes the contact modes consistent.
    pub fn set_state(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        let (nq, nv) = (self.plant.model.nq(), self.plant.model.nv());
        check_len("q", q.len(), nq)?;
        check_len("v", v.len(), nv)?;
        check_finite("q", q)?;
        check_finite("v", v)?;
        if !t.is_finite() {
            return Err(SimError::BadTime { what: "t", value: t });
        }
        let mut x = [q, v].concat();
        self.plant.model.normalize(&mut x[..nq])?;
        check_finite("q (normalized)", &x[..nq])?;
        for m in self.plant.modes.iter_mut() {
            *m = ContactState::free();
        }
        // a new run: its own event log (and chatter window)
        self.events.clear();
        let mut kin = Vec::new();
        self.plant.foot_kinematics(&x[..nq], &x[nq..], &mut kin)?;
        let mut touching = Vec::new();
        for (i, k) in kin.iter().enumerate() {
            let g = self.plant.ground(k.p[0], k.p[1])?;
            let h = k.p[2] - g;
            if h < -INITIAL_CONTACT_DISTANCE {
                return Err(SimError::InitialPenetration { foot: self.plant.feet[i].name.clone(), depth: -h });
            }
            if h <= INITIAL_CONTACT_DISTANCE {
                touching.push(i);
            }
        }
        self.t = t;
        self.x = x;
        self.grid_t0 = t;
        self.grid_n = 0;
        self.next_control = t;
        self.h = self.plant.cfg.dt;
        self.f0 = None;
        self.evals_at_instant = 0;
        if !touching.is_empty() {
            self.touchdown(&touching)?;
        }
        self.resolve_modes()?;
        self.initialized = true;
        self.refresh()?;
        Ok(())
    }

    /// Evaluate the dynamics at the current state (forces, torques, events).
    fn refresh(&mut self) -> Result<(), SimError> {
        self.sample_controller(true)?;
        self.evaluate()
    }

    /// [`Simulator::refresh`] with the torques just sampled at this state.
    fn evaluate(&mut self) -> Result<(), SimError> {
        let mut f = self.spare_f();
        self.plant.rhs(self.t, &self.x, &mut f)?;
        let nq = self.plant.model.nq();
        self.plant.foot_kinematics(&self.x[..nq], &self.x[nq..], &mut self.kin)?;
        self.update_positions();
        let mut g = core::mem::take(&mut self.g_spare);
        event_values(&self.plant.feet, &self.plant.modes, &self.kin, &*self.plant.terrain, &self.plant.cfg, &mut g)?;
        self.keep_step_end(f, g);
        Ok(())
    }

    /// Whether a foot in contact has a force event function at or below zero
    /// at the current state (`self.g0`): a pulling normal force, or a
    /// sticking force outside the friction cone.
    fn contact_events_violated(&self) -> bool {
        self.plant.modes.iter().enumerate().any(|(i, m)| {
            let g = |k: usize| self.g0.get(2 * i + k).copied().unwrap_or(1.0);
            m.in_contact() && (g(0) <= 0.0 || (m.mode == ContactMode::Stick && g(1) <= 0.0))
        })
    }

    /// A zeroed derivative buffer of the state's length (a spare one).
    fn spare_f(&mut self) -> Vec<f64> {
        let mut f = core::mem::take(&mut self.f_spare);
        f.clear();
        f.resize(self.x.len(), 0.0);
        f
    }

    /// Keep the derivative and the event values at the current state,
    /// keeping the old buffers as spares.
    fn keep_step_end(&mut self, f: Vec<f64>, g: Vec<f64>) {
        if let Some(old) = self.f0.replace(f) {
            self.f_spare = old;
        }
        self.g_spare = core::mem::replace(&mut self.g0, g);
    }

    fn update_positions(&mut self) {
        for (m, k) in self.plant.modes.iter_mut().zip(&self.kin) {
            m.position = k.p;
        }
    }

    /// Sample a held controller when its period is due (`force`: now);
    /// returns whether it was sampled.
    fn sample_controller(&mut self, force: bool) -> Result<bool, SimError> {
        let Some(p) = self.plant.cfg.control_period else {
            self.plant.held_tau = None;
            return Ok(false);
        };
        if force || self.t >= self.next_control - 1e-12 * p.max(1.0) {
            let nq = self.plant.model.nq();
            let mut x = core::mem::take(&mut self.ctl_x);
            x.clone_from(&self.x);
            self.plant.model.normalize(&mut x[..nq])?;
            let (qn, v) = x.split_at(nq);
            // the last torques' buffer, not held while the controller runs
            let mut tau = self.plant.held_tau.take().unwrap_or_default();
            tau.clear();
            tau.resize(v.len(), 0.0);
            self.plant.torques(self.t, qn, v, &mut tau)?;
            self.plant.held_tau = Some(tau);
            self.ctl_x = x;
            if !force || self.t >= self.next_control - 1e-12 * p.max(1.0) {
                while self.next_control <= self.t + 1e-12 * p.max(1.0) {
                    self.next_control += p;
                }
            }
            self.f0 = None;
            return Ok(true);
        }
        Ok(false)
    }

    /// Touchdown of the feet `new` (indices): the impact with the feet
    /// already on the ground ([`Self::impact_set`]: which of them hold), or
    /// none if the touchdown is slower than `impact_velocity`; then the feet
    /// that hold stick and the others are released.
    fn touchdown(&mut self, new: &[usize]) -> Result<(), SimError> {
        let nq = self.plant.model.nq();
        let cand: Vec<usize> = (0..self.plant.feet.len())
            .filter(|&i| self.plant.modes[i].in_contact() || new.contains(&i))
            .collect();
        let (q, v) = (self.x[..nq].to_vec(), self.x[nq..].to_vec());
        // a touchdown at vanishing speed is a contact, not an impact
        let mut kin0 = Vec::new();
        self.plant.foot_kinematics(&q, &v, &mut kin0)?;
        let limit = self.plant.cfg.impact_velocity;
        let slow = limit > 0.0 && new.iter().all(|&i| kin0.get(i).is_some_and(|k| normal_speed(k, &*self.plant.terrain) <= limit));
        let (set, v_after) = if slow || cand.is_empty() { (cand, v.clone()) } else { self.impact_set(&q, &v, &cand)? };
        self.x[nq..].copy_from_slice(&v_after);
        let mut kin = Vec::new();
        self.plant.foot_kinematics(&q, &v_after, &mut kin)?;
        for (i, k) in kin.iter().enumerate() {
            let m = &mut self.plant.modes[i];
            if set.contains(&i) {
                if m.mode != ContactMode::Stick {
                    let g = self.plant.terrain.height(k.p[0], k.p[1]);
                    m.anchor = match self.plant.feet[i].kind {
                        ContactKind::Point => [k.p[0], k.p[1], g],
                        ContactKind::Flat => [k.p[0], k.p[1], g],
                    };
                }
                m.mode = ContactMode::Stick;
            } else if m.in_contact() || new.contains(&i) {
                m.release(self.plant.terrain.clearance(k.p), self.plant.cfg.release_depth(), self.plant.feet[i].kind);
            }
        }
        self.f0 = None;
        Ok(())
    }

    /// The feet of `cand` (on the ground or touching down) that hold through
    /// the impact at `(q, v)`, and the velocity after it: the impact with
    /// all of them, then, while a normal impulse pulls, the foot with the
    /// most negative one released and the impact solved again.
    ///
    /// Not a complementarity solution: it can release the very foot that
    /// touches down (a sticking impact, all three rows of a point foot, can
    /// need a pulling normal impulse to stop a foot that slides in). Tried
    /// this session: every subset of the feet, largest first, for one whose
    /// impulses push and whose released feet separate, else contact without
    /// an impact. It did not stop the chatter it was meant for (the demo
    /// trot's replay then chattered through force liftoffs instead; see
    /// [`SimError::Chatter`]) and it reshuffled the emulator's trots, so the
    /// greedy rule stays.
    fn impact_set(&mut self, q: &[f64], v: &[f64], cand: &[usize]) -> Result<(Vec<usize>, Vec<f64>), SimError> {
        let mut v_after = v.to_vec();
        let mut set = cand.to_vec();
        loop {
            if set.is_empty() {
                v_after.copy_from_slice(v);
                break;
            }
            let imp = self.plant.impact(self.t, q, v, &set, &mut v_after)?;
            // the most negative normal impulse pulls: release that foot
            let worst = imp.iter().enumerate().filter(|(_, l)| **l < -IMPULSE_TOLERANCE).min_by(|a, b| a.1.total_cmp(b.1)).map(|(s, _)| s);
            match worst {
                Some(s) => {
                    set.remove(s);
                }
                None => break,
            }
        }
        Ok((set, v_after))
    }

    /// [`SimError::Chatter`] if more than `max_events_per_ms` events fell
    /// within the last millisecond of simulated time.
    fn check_chatter(&self) -> Result<(), SimError> {
        let limit = self.plant.cfg.max_events_per_ms;
        if limit == 0 || self.events.len() <= limit {
            return Ok(());
        }
        match (self.events.last(), self.events.get(self.events.len() - 1 - limit)) {
            (Some(last), Some(first)) if last.t - first.t < 1e-3 => Err(SimError::Chatter { t: self.t, limit, foot: last.foot }),
            _ => Ok(()),
        }
    }

    /// Make the contact modes consistent with the forces they give: a foot
    /// that pulls is released (the most negative first), a sticking foot
    /// whose force leaves the friction cone slides.
    fn resolve_modes(&mut self) -> Result<(), SimError> {
        let nq = self.plant.model.nq();
        let nf = self.plant.feet.len();
        let mut f = vec![0.0; self.x.len()];
        for _ in 0..(4 * nf + 4) {
            if !self.plant.modes.iter().any(|m| m.in_contact()) {
                return Ok(());
            }
            self.sample_controller(true)?;
            let x = self.x.clone();
            self.plant.rhs(self.t, &x, &mut f)?;
            self.plant.foot_kinematics(&x[..nq], &x[nq..], &mut self.kin)?;
            let mut worst: Option<(usize, f64)> = None;
            let mut slip: Option<(usize, [f64; 3])> = None;
            for i in 0..nf {
                let st = &self.plant.modes[i];
                if !st.in_contact() {
                    continue;
                }
                let (fnn, ft, ftv) = split_force(&self.plant.feet[i], st, &self.kin[i], &*self.plant.terrain);
                if fnn < 0.0 && worst.is_none_or(|(_, w)| fnn < w) {
                    worst = Some((i, fnn));
                }
                if st.mode == ContactMode::Stick && self.plant.cfg.mu * fnn < ft && slip.is_none() && fnn >= 0.0 {
                    let d = [-ftv[0] / ft, -ftv[1] / ft, -ftv[2] / ft];
                    slip = Some((i, d));
                }
            }
            if let Some((i, _)) = worst {
                self.plant.modes[i].release(self.plant.terrain.clearance(self.kin[i].p), self.plant.cfg.release_depth(), self.plant.feet[i].kind);
                self.events.push(EventRecord { t: self.t, foot: i, kind: EventKind::Liftoff });
                continue;
            }
            if let Some((i, d)) = slip {
                self.plant.modes[i].mode = ContactMode::Slip;
                self.plant.modes[i].slide_dir = d;
                self.events.push(EventRecord { t: self.t, foot: i, kind: EventKind::Slip });
                continue;
            }
            self.f0 = None;
            return Ok(());
        }
        Err(SimError::TooManyEvents { t: self.t, limit: 4 * nf + 4 })
    }

    /// The end of the step that starts now: the next grid point (RK4), output
    /// time or controller sample, whichever is first.
    fn step_end(&self, t_stop: f64) -> f64 {
        let mut end = t_stop;
        if self.plant.cfg.integrator == Integrator::Rk4 {
            let mut n = self.grid_n;
            let mut tg = self.grid_t0 + (n as f64) * self.plant.cfg.dt;
            while tg <= self.t + 1e-9 * self.plant.cfg.dt {
                n += 1;
                tg = self.grid_t0 + (n as f64) * self.plant.cfg.dt;
            }
            end = end.min(tg);
        }
        if self.plant.cfg.control_period.is_some() {
            end = end.min(self.next_control);
        }
        end
    }

    /// One integrator step of size `h` from the current state into `self.x1`.
    fn try_step(&mut self, h: f64) -> Result<(), SimError> {
        let x0 = core::mem::take(&mut self.x);
        let r = match self.plant.cfg.integrator {
            Integrator::Rk4 => rk4_step(&mut self.plant, self.t, &x0, self.f0.as_deref(), h, &mut self.st, &mut self.x1),
            Integrator::DormandPrince => {
                dopri5_step(&mut self.plant, self.t, &x0, self.f0.as_deref(), h, &mut self.st, &mut self.x1)
            }
        };
        self.x = x0;
        r
    }

    /// Evaluate the dynamics and event functions at `(t, x1)`.
    fn events_at(&mut self, t: f64, out: &mut Vec<f64>, f: &mut [f64]) -> Result<(), SimError> {
        let x1 = core::mem::take(&mut self.x1);
        let nq = self.plant.model.nq();
        let r = (|| {
            self.plant.rhs(t, &x1, f)?;
            self.plant.foot_kinematics(&x1[..nq], &x1[nq..], &mut self.kin)?;
            event_values(&self.plant.feet, &self.plant.modes, &self.kin, &*self.plant.terrain, &self.plant.cfg, out)
        })();
        self.x1 = x1;
        r
    }

    /// Advance by one accepted step (or to the next event), no further than
    /// `t_stop`. Returns the new time.
    pub fn step(&mut self, t_stop: f64) -> Result<f64, SimError> {
        if !self.initialized {
            let (q, v) = (self.q().to_vec(), self.v().to_vec());
            self.set_state(self.t, &q, &v)?;
        }
        if !t_stop.is_finite() {
            return Err(SimError::BadTime { what: "t_stop", value: t_stop });
        }
        if t_stop <= self.t {
            return Ok(self.t);
        }
        let sampled = self.sample_controller(false)?;
        if self.f0.is_none() {
            // (a sample just taken is not taken again at the same state)
            if sampled {
                self.evaluate()?;
            } else {
                self.refresh()?;
            }
            // A new torque sample changes the contact forces at once: a held
            // foot may pull, or leave its friction cone, already at the
            // step's start. No event can cross zero inside the step then, so
            // the modes are made consistent with the new forces first.
            if self.contact_events_violated() {
                self.resolve_modes()?;
                self.refresh()?;
            }
        }
        let end = self.step_end(t_stop);
        let cfg = self.plant.cfg.clone();
        let ctl = cfg.step_control();
        let n = self.x.len();
        let mut f1 = self.spare_f();
        let mut g1 = core::mem::take(&mut self.g_spare);
        // 1. a step (adaptive: until accepted)
        let (h, h_next) = loop {
            let h = match cfg.integrator {
                Integrator::Rk4 => end - self.t,
                Integrator::DormandPrince => self.h.min(end - self.t),
            };
            if !(h > 0.0) {
                return Ok(self.t);
            }
            self.try_step(h)?;
            if self.x1.iter().any(|a| !a.is_finite()) {
                if cfg.integrator == Integrator::Rk4 {
                    return Err(SimError::Diverged { t: self.t });
                }
                self.h = h * 0.25;
                if self.h < cfg.h_min {
                    return Err(SimError::StepTooSmall { t: self.t, h });
                }
                continue;
            }
            match cfg.integrator {
                Integrator::Rk4 => break (h, cfg.dt),
                Integrator::DormandPrince => {
                    let e = ctl.error_norm(&self.x, &self.x1, &self.st.err);
                    let hn = ctl.next_h(h, e);
                    if e <= 1.0 {
                        // keep the proposal unless this step was cut short
                        let keep = if h < self.h { self.h } else { hn };
                        break (h, keep.max(cfg.h_min));
                    }
                    if h <= cfg.h_min {
                        return Err(SimError::StepTooSmall { t: self.t, h });
                    }
                    self.h = hn.max(cfg.h_min);
                }
            }
        };
        let t1 = if end - self.t <= h { end } else { self.t + h };
        // 2. events at the end of the step
        self.events_at(t1, &mut g1, &mut f1)?;
        let fired: Vec<usize> =
            (0..g1.len()).filter(|&i| g1[i] <= 0.0 && self.g0.get(i).is_some_and(|g| *g > 0.0)).collect();
        if fired.is_empty() {
            self.accept(t1, h, h_next, f1, g1);
            return Ok(self.t);
        }
        // 3. locate the earliest event by redoing the step to trial times
        let mut hi = 1.0;
        let mut cand = fired;
        let theta_tol = (cfg.event_time_tolerance / h).min(0.1);
        let g0 = self.g0.clone();
        let (theta, gs) = loop {
            // the candidate with the earliest linear estimate
            let i = *cand
                .iter()
                .min_by(|a, b| {
                    let ea = g0[**a] / (g0[**a] - g1[**a]);
                    let eb = g0[**b] / (g0[**b] - g1[**b]);
                    ea.total_cmp(&eb)
                })
                .ok_or(SimError::TooManyEvents { t: self.t, limit: 0 })?;
            let g_hi = g1[i];
            let mut scratch_g = Vec::new();
            let mut scratch_f = vec![0.0; n];
            let (th, _) = locate(
                |th| {
                    self.try_step(th * hi * h)?;
                    self.events_at(self.t + th * hi * h, &mut scratch_g, &mut scratch_f)?;
                    Ok(scratch_g[i])
                },
                g0[i],
                g_hi,
                theta_tol / hi,
            )?;
            let theta = th * hi;
            self.try_step(theta * h)?;
            let mut gs = Vec::new();
            self.events_at(self.t + theta * h, &mut gs, &mut f1)?;
            let others: Vec<usize> = (0..gs.len()).filter(|&j| j != i && gs[j] <= 0.0 && g0[j] > 0.0).collect();
            let early: Vec<usize> = others
                .iter()
                .copied()
                .filter(|&j| {
                    // another function that crossed clearly before theta
                    gs[j] < -(cfg.force_tolerance + cfg.contact_tolerance + cfg.slip_velocity).max(1e-14) * 1e3
                })
                .collect();
            if early.is_empty() || theta <= theta_tol {
                break (theta, gs);
            }
            hi = theta;
            g1 = gs;
            cand = early;
        };
        let te = self.t + theta * h;
        let gsv = gs;
        self.accept(te, theta * h, h_next.max(cfg.h_min), f1, gsv.clone());
        // 4. switch modes for every function at or below zero
        self.switch(&gsv, &g0)?;
        Ok(self.t)
    }

    fn accept(&mut self, t1: f64, h: f64, h_next: f64, f1: Vec<f64>, g1: Vec<f64>) {
        let advanced = t1 > self.t;
        core::mem::swap(&mut self.x, &mut self.x1);
        self.t = t1;
        if self.plant.cfg.integrator == Integrator::Rk4 {
            while self.grid_t0 + ((self.grid_n + 1) as f64) * self.plant.cfg.dt <= t1 + 1e-9 * self.plant.cfg.dt {
                self.grid_n += 1;
            }
        } else {
            self.h = h_next;
        }
        let _ = h;
        self.keep_step_end(f1, g1);
        self.steps += 1;
        self.update_positions();
        self.raise_floors();
        // refresh the sliding directions
        for (i, m) in self.plant.modes.iter_mut().enumerate() {
            if m.mode == ContactMode::Slip {
                let vt = tangential_velocity(&self.kin[i], &*self.plant.terrain);
                let n = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
                if n > 10.0 * self.plant.cfg.slip_velocity {
                    m.slide_dir = [vt[0] / n, vt[1] / n, vt[2] / n];
                }
            }
        }
        if advanced && self.evals_at_instant > 0 && h > self.plant.cfg.event_time_tolerance * 10.0 {
            self.evals_at_instant = 0;
        }
    }

    /// A free foot released inside the ground touches down `release_depth`
    /// (a point foot; a flat foot: at) below the highest height it has
    /// reached since, up to the ground itself ([`ContactState::floor`]);
    /// the kept touchdown values follow.
    fn raise_floors(&mut self) {
        let depth = self.plant.cfg.release_depth();
        for (i, ((m, k), foot)) in self.plant.modes.iter_mut().zip(&self.kin).zip(&self.plant.feet).enumerate() {
            if m.mode != ContactMode::Free || m.floor >= 0.0 {
                continue;
            }
            let h = self.plant.terrain.clearance(k.p);
            let margin = if foot.kind == ContactKind::Point { depth } else { 0.0 };
            m.floor = m.floor.max(h - margin).min(0.0);
            if let Some(g) = self.g0.get_mut(2 * i) {
                *g = touchdown_value(h, m.floor, &self.plant.cfg);
            }
        }
    }

    /// Apply the mode changes of the event functions `g` that are at or below
    /// zero (and were positive at the step start, `g0`).
    fn switch(&mut self, g: &[f64], g0: &[f64]) -> Result<(), SimError> {
        self.evals_at_instant += 1;
        if self.evals_at_instant > self.plant.cfg.max_events_per_instant {
            return Err(SimError::TooManyEvents { t: self.t, limit: self.plant.cfg.max_events_per_instant });
        }
        self.check_chatter()?;
        let mut touch = Vec::new();
        for (j, (gj, g0j)) in g.iter().zip(g0).enumerate() {
            if !(*gj <= 0.0 && *g0j > 0.0) {
                continue;
            }
            let foot = j / 2;
            let mode = self.plant.modes[foot].mode;
            let kind = event_kind(mode, j);
            self.events.push(EventRecord { t: self.t, foot, kind });
            match kind {
                EventKind::Touchdown => touch.push(foot),
                EventKind::Liftoff => {
                    self.plant.modes[foot].release(self.plant.terrain.clearance(self.kin[foot].p), self.plant.cfg.release_depth(), self.plant.feet[foot].kind);
                }
                EventKind::Slip => {
                    let st = &self.plant.modes[foot];
                    let (_, ft, ftv) = split_force(&self.plant.feet[foot], st, &self.kin[foot], &*self.plant.terrain);
                    let d = if ft > 0.0 { [-ftv[0] / ft, -ftv[1] / ft, -ftv[2] / ft] } else { [1.0, 0.0, 0.0] };
                    let m = &mut self.plant.modes[foot];
                    if m.mode == ContactMode::Stick {
                        m.mode = ContactMode::Slip;
                        m.slide_dir = d;
                    }
                }
                EventKind::Stick => {
                    let p = self.kin[foot].p;
                    let gz = self.plant.terrain.height(p[0], p[1]);
                    let m = &mut self.plant.modes[foot];
                    m.mode = ContactMode::Stick;
                    m.anchor = [p[0], p[1], gz];
                }
            }
        }
        if !touch.is_empty() {
            self.touchdown(&touch)?;
        }
        self.resolve_modes()?;
        self.refresh()
    }

    /// Integrate to `t_end`, calling `observer` with a sample at every
    /// multiple of `output_dt` (and at the start).
    pub fn run_with(
        &mut self,
        t_end: f64,
        output_dt: f64,
        mut observer: impl FnMut(&Sample),
    ) -> Result<(), SimError> {
        check_time("output_dt", output_dt)?;
        if !t_end.is_finite() {
            return Err(SimError::BadTime { what: "t_end", value: t_end });
        }
        if !self.initialized {
            let (q, v) = (self.q().to_vec(), self.v().to_vec());
            self.set_state(self.t, &q, &v)?;
        }
        let t0 = self.t;
        let mut k: u64 = 0;
        observer(&self.sample()?);
        loop {
            let t_out = (t0 + ((k + 1) as f64) * output_dt).min(t_end);
            while self.t < t_out - 1e-12 * output_dt {
                self.step(t_out)?;
            }
            k += 1;
            observer(&self.sample()?);
            if t_out >= t_end {
                break;
            }
        }
        Ok(())
    }

    /// Integrate to `t_end` and return the trajectory sampled every `output_dt`.
    pub fn run(&mut self, t_end: f64, output_dt: f64) -> Result<Trajectory, SimError> {
        let mut tr = Trajectory::new(self.plant.feet.iter().map(|f| f.name.clone()).collect());
        let first_event = self.events.len();
        self.run_with(t_end, output_dt, |s| tr.samples.push(s.clone()))?;
        tr.events = self.events[first_event..].to_vec();
        Ok(tr)
    }

    /// A sample of the current state (dynamics evaluated at it).
    pub fn sample(&mut self) -> Result<Sample, SimError> {
        if self.f0.is_none() {
            self.refresh()?;
        }
        let f0 = self.f0.clone().unwrap_or_default();
        // the last evaluation may have been a stage: evaluate here
        let x = self.x.clone();
        let mut f = vec![0.0; x.len()];
        self.plant.rhs(self.t, &x, &mut f)?;
        let nq = self.plant.model.nq();
        self.plant.foot_kinematics(&x[..nq], &x[nq..], &mut self.kin)?;
        self.update_positions();
        let _ = f0;
        Ok(Sample {
            t: self.t,
            q: x[..nq].to_vec(),
            v: x[nq..].to_vec(),
            tau: self.plant.last_tau.clone(),
            ddq: self.plant.last_ddq.clone(),
            contacts: self.plant.modes.clone(),
        })
    }

    /// The impact map (eq. 7) at `(q, v)` when the feet `feet` (indices into
    /// [`Simulator::feet`]) close, all held: the velocity after the impact and
    /// each foot's normal impulse (N·s). The simulator's state is not changed.
    pub fn impact_map(&mut self, q: &[f64], v: &[f64], feet: &[usize]) -> Result<(Vec<f64>, Vec<f64>), SimError> {
        let (nq, nv) = (self.plant.model.nq(), self.plant.model.nv());
        check_len("q", q.len(), nq)?;
        check_len("v", v.len(), nv)?;
        check_finite("q", q)?;
        check_finite("v", v)?;
        if let Some(&bad) = feet.iter().find(|&&i| i >= self.plant.feet.len()) {
            return Err(SimError::BadConfig(format!("no foot {bad}")));
        }
        let mut va = vec![0.0; nv];
        let imp = self.plant.impact(self.t, q, v, feet, &mut va)?;
        Ok((va, imp))
    }

    /// Total mechanical energy (J): kinetic plus potential, at the current state.
    pub fn energy(&mut self) -> Result<f64, SimError> {
        let nq = self.plant.model.nq();
        let mut qn = self.x[..nq].to_vec();
        self.plant.model.normalize(&mut qn)?;
        let v = self.x[nq..].to_vec();
        let p = &mut self.plant;
        forward_kinematics(&p.model, &mut p.data, &qn, Some(&v), None)?;
        Ok(kinetic_energy(&p.model, &p.data, &v) + potential_energy(&p.model, &p.data))
    }

    /// Centroidal momentum `[p; L_G]` (world axes; angular about the CoM) and
    /// the CoM, at the current state.
    pub fn centroidal(&mut self) -> Result<([f64; 6], [f64; 3]), SimError> {
        let nq = self.plant.model.nq();
        let mut qn = self.x[..nq].to_vec();
        self.plant.model.normalize(&mut qn)?;
        let v = self.x[nq..].to_vec();
        let p = &mut self.plant;
        forward_kinematics(&p.model, &mut p.data, &qn, Some(&v), None)?;
        center_of_mass(&p.model, &mut p.data)?;
        centroidal_momentum(&p.model, &mut p.data)?;
        Ok((p.data.hg.to_array(), p.data.com.to_array()))
    }
}
