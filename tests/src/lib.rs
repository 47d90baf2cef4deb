//! End-to-end test helpers for Strider (the tests live in `tests/`).
//!
//! Wire-protocol rigs: the real firmware link end (`strider_firmware::link`),
//! compiled for the host, behind the simulated medium (stepped in lock-step) or
//! behind a real pty (in a thread).

use std::io::{Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use strider_firmware::link::can::CanEnd;
use strider_firmware::link::serial::{SerialEnd, SERIAL_FRAME_MAX};
use strider_firmware::link::{Link, LinkConfig};
use strider_host::gait::GaitTable;
use strider_host::transport::can::CanTransport;
use strider_host::transport::serial::SerialTransport;
use strider_host::transport::sim::{Medium, Sim, SimDevice, SimFrame};
use strider_shared::gait::{GaitTable as WireTable, JointLimits};
use strider_shared::MAX_JOINTS;

/// The model hash the test firmware was "built for".
pub const MODEL_HASH: u32 = 0x5157_A11E;

/// The test firmware's configuration: 12 joints, limits wider than the synthetic table's.
pub fn config(watchdog: Duration) -> LinkConfig {
    LinkConfig {
        model_hash: MODEL_HASH,
        joint_count: 12,
        actuator_limits: [JointLimits { q_min: -3.0, q_max: 3.0, qd_max: 35.0, tau_max: 50.0 }; MAX_JOINTS],
        watchdog_us: watchdog.as_micros() as u64,
        firmware_version: [0, 1, 0],
    }
}

/// The 12-joint, `n`-sample synthetic table for [`MODEL_HASH`].
pub fn table(n: usize) -> GaitTable {
    GaitTable::synthetic(12, n, MODEL_HASH)
}

/// What a firmware rig saw at its cycle boundaries.
#[derive(Debug, Default)]
pub struct Observed {
    /// Every table activated, as it was when activated.
    pub activated: Vec<WireTable>,
    /// Cycles in which the watchdog asked for damping.
    pub damp_cycles: u64,
}

fn boundary(link: &mut Link, now_us: u64, seen: &mut Observed) {
    if link.take_pending_at_boundary().is_some() {
        if let Some(t) = link.active_table() {
            seen.activated.push(t.clone());
        }
    }
    if link.must_damp(now_us) {
        seen.damp_cycles += 1;
    }
}

/// The firmware's link end on a simulated CAN bus.
pub struct FwCan {
    /// The link.
    pub link: Box<Link>,
    end: Box<CanEnd>,
    /// Observations.
    pub seen: Observed,
}

impl FwCan {
    /// Node 0, classic or FD frames.
    pub fn new(fd: bool) -> Self {
        FwCan { link: Box::new(Link::new(config(Duration::from_millis(500)))), end: Box::new(CanEnd::new(0, fd)), seen: Observed::default() }
    }
}

impl SimDevice for FwCan {
    fn receive(&mut self, now_us: u64, f: &SimFrame) {
        self.end.receive_frame(&mut self.link, now_us, f.id, &f.data);
    }
    fn transmit(&mut self, _now_us: u64) -> Option<SimFrame> {
        let mut out = [0u8; 64];
        let (id, n) = self.end.transmit_frame(&mut self.link, &mut out)?;
        Some(SimFrame { id, data: out.get(..n)?.to_vec() })
    }
    fn tick(&mut self, now_us: u64) {
        boundary(&mut self.link, now_us, &mut self.seen);
    }
}

/// The firmware's link end on a simulated serial line.
pub struct FwSerial {
    /// The link.
    pub link: Box<Link>,
    end: Box<SerialEnd>,
    /// Observations.
    pub seen: Observed,
    /// A table may be activated only every this many 1 ms cycles (a gait-cycle
    /// boundary); 1 = every cycle.
    pub boundary_every: u64,
    ticks: u64,
}

impl Default for FwSerial {
    fn default() -> Self {
        FwSerial { link: Box::new(Link::new(config(Duration::from_millis(500)))), end: Box::new(SerialEnd::new()), seen: Observed::default(), boundary_every: 1, ticks: 0 }
    }
}

impl SimDevice for FwSerial {
    fn receive(&mut self, now_us: u64, f: &SimFrame) {
        self.end.receive(&mut self.link, now_us, &f.data);
    }
    fn transmit(&mut self, _now_us: u64) -> Option<SimFrame> {
        let mut out = vec![0u8; SERIAL_FRAME_MAX];
        let n = self.end.transmit(&mut self.link, &mut out)?;
        out.truncate(n);
        Some(SimFrame { id: 0, data: out })
    }
    fn tick(&mut self, now_us: u64) {
        self.ticks += 1;
        if self.ticks % self.boundary_every.max(1) == 0 {
            boundary(&mut self.link, now_us, &mut self.seen);
        } else if self.link.must_damp(now_us) {
            self.seen.damp_cycles += 1;
        }
    }
}

/// A classic (1 Mbit/s) or CAN-FD (1 / 5 Mbit/s) bus with the firmware on it, and
/// the host's transport on it. The firmware's control cycle is 1 ms.
pub fn sim_can(fd: bool) -> (Sim<FwCan>, CanTransport<strider_host::transport::sim::SimCanPort<FwCan>, Sim<FwCan>>) {
    let medium = Medium::Can { fd, nominal_bps: 1_000_000, data_bps: 5_000_000 };
    let sim = Sim::new(medium, FwCan::new(fd), Duration::from_millis(1));
    let t = CanTransport::new(sim.can_port(), sim.clone(), 0, fd, if fd { "sim CAN-FD" } else { "sim CAN" });
    (sim, t)
}

/// A serial line at `baud` with the firmware on it, and the host's transport.
pub fn sim_serial(baud: u64) -> (Sim<FwSerial>, SerialTransport<strider_host::transport::sim::SimSerialPort<FwSerial>, Sim<FwSerial>>) {
    let sim = Sim::new(Medium::Serial { baud }, FwSerial::default(), Duration::from_millis(1));
    let t = SerialTransport::new(sim.serial_port(), sim.clone(), "sim serial");
    (sim, t)
}

/// The firmware's link end in a thread on the master side of a real pty.
pub struct PtyFirmware {
    /// Path of the pty's slave side: open it with `serialport`.
    pub path: String,
    /// The firmware's link and what it saw (lock to inspect).
    pub state: Arc<Mutex<(Box<Link>, Observed)>>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    _slave: OwnedFd,
}

impl PtyFirmware {
    /// Opens a pty (raw mode) and starts the firmware on it with `watchdog`.
    pub fn start(watchdog: Duration) -> std::io::Result<Self> {
        use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
        let pty = nix::pty::openpty(None, None).map_err(std::io::Error::from)?;
        let mut tio = tcgetattr(pty.slave.as_fd()).map_err(std::io::Error::from)?;
        cfmakeraw(&mut tio);
        tcsetattr(pty.slave.as_fd(), SetArg::TCSANOW, &tio).map_err(std::io::Error::from)?;
        let path = nix::unistd::ttyname(pty.slave.as_fd()).map_err(std::io::Error::from)?.display().to_string();
        let master = std::fs::File::from(pty.master);
        let mut reader = master.try_clone()?;
        let mut writer = master;
        let state = Arc::new(Mutex::new((Box::new(Link::new(config(watchdog))), Observed::default())));
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel::<Vec<u8>>();
        let rd = std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = reader.read(&mut buf) {
                if n == 0 || tx.send(buf[..n].to_vec()).is_err() {
                    break;
                }
            }
        });
        let (st, sp) = (state.clone(), stop.clone());
        let fw = std::thread::spawn(move || {
            let start = Instant::now();
            let mut end = SerialEnd::new();
            let mut out = vec![0u8; SERIAL_FRAME_MAX];
            let mut next_cycle = Duration::ZERO;
            while !sp.load(Ordering::Relaxed) {
                let got = rx.recv_timeout(Duration::from_micros(200));
                let now = start.elapsed();
                let mut g = st.lock().unwrap_or_else(|e| e.into_inner());
                let (link, seen) = &mut *g;
                match got {
                    Ok(bytes) => end.receive(link, now.as_micros() as u64, &bytes),
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                }
                if now >= next_cycle {
                    boundary(link, now.as_micros() as u64, seen);
                    next_cycle = now + Duration::from_millis(1);
                }
                while let Some(n) = end.transmit(link, &mut out) {
                    if writer.write_all(&out[..n]).is_err() {
                        break;
                    }
                }
            }
        });
        Ok(PtyFirmware { path, state, stop, threads: vec![fw, rd], _slave: pty.slave })
    }

    /// Stops the firmware thread (the reader thread ends when the pty closes).
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if !self.threads.is_empty() {
            let fw = self.threads.remove(0);
            let _ = fw.join();
        }
    }
}

/// The gradient of the Lagrangian `σ ∇f + Jᵀλ` of a transcription at `x`
/// (for checking its exact Hessian against differences of it).
pub fn lagrangian_gradient(tr: &strider_host::optimize::Transcription, x: &[f64], sigma: f64, lam: &[f64]) -> Vec<f64> {
    let e = tr.eval(x, true);
    let mut g: Vec<f64> = e.grad.iter().map(|v| sigma * v).collect();
    for (k, (&r, &c)) in tr.jrow.iter().zip(&tr.jcol).enumerate() {
        g[c] += lam[r] * e.jac[k];
    }
    g
}

/// The constraint Jacobian of `tr` at `x`, dense and row-major (`m × n`).
pub fn dense_jacobian(tr: &strider_host::optimize::Transcription, x: &[f64]) -> Vec<f64> {
    let e = tr.eval(x, true);
    let mut dense = vec![0.0; tr.m() * tr.n];
    for (k, (&r, &c)) in tr.jrow.iter().zip(&tr.jcol).enumerate() {
        dense[r * tr.n + c] += e.jac[k];
    }
    dense
}

/// The exact Hessian of the Lagrangian `σ f + λᵀ g` of `tr` at `x`, dense
/// and symmetric (`n × n`), from the lower triangle the transcription
/// returns (asserted).
pub fn dense_hessian(tr: &strider_host::optimize::Transcription, x: &[f64], sigma: f64, lam: &[f64]) -> Vec<f64> {
    let mut hv = vec![0.0; tr.hrow.len()];
    tr.hessian(x, sigma, lam, &mut hv);
    let n = tr.n;
    let mut dense = vec![0.0; n * n];
    for (k, (&r, &c)) in tr.hrow.iter().zip(&tr.hcol).enumerate() {
        assert!(r >= c, "lower triangle");
        dense[r * n + c] += hv[k];
        if r != c {
            dense[c * n + r] += hv[k];
        }
    }
    dense
}

/// The constraint Jacobian of `tr` at `x` against central differences
/// (step `10⁻⁶ (1 + |x_c|)`), every column: asserts a relative error below
/// `tol` on every entry, calls `each(c, r, fd)` with each difference, and
/// returns the worst relative error.
pub fn check_jacobian(tr: &strider_host::optimize::Transcription, x: &[f64], tol: f64, mut each: impl FnMut(usize, usize, f64)) -> f64 {
    let dense = dense_jacobian(tr, x);
    let mut worst: f64 = 0.0;
    for c in 0..tr.n {
        let h = 1e-6 * (1.0 + x[c].abs());
        let mut xp = x.to_vec();
        xp[c] += h;
        let mut xm = x.to_vec();
        xm[c] -= h;
        let gp = tr.eval(&xp, false).g.clone();
        let gm = tr.eval(&xm, false).g.clone();
        for r in 0..tr.m() {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            let err = (fd - dense[r * tr.n + c]).abs() / (1.0 + fd.abs());
            assert!(err < tol, "d g[{r}] ({}) / d x[{c}]: fd {fd} vs ad {}", tr.row_name(r), dense[r * tr.n + c]);
            worst = worst.max(err);
            each(c, r, fd);
        }
    }
    worst
}

/// The exact Hessian of the Lagrangian of `tr` at `x` against central
/// differences of [`lagrangian_gradient`] (step `10⁻⁶ (1 + |x_c|)`), every
/// column: asserts a relative error below `tol` on every entry, calls
/// `each(c, r, exact)` with each exact entry, and returns the worst relative
/// error and the largest exact entry.
pub fn check_hessian(
    tr: &strider_host::optimize::Transcription,
    x: &[f64],
    sigma: f64,
    lam: &[f64],
    tol: f64,
    mut each: impl FnMut(usize, usize, f64),
) -> (f64, f64) {
    let n = tr.n;
    let dense = dense_hessian(tr, x, sigma, lam);
    let (mut worst, mut scale): (f64, f64) = (0.0, 0.0);
    for c in 0..n {
        let h = 1e-6 * (1.0 + x[c].abs());
        let mut xp = x.to_vec();
        xp[c] += h;
        let mut xm = x.to_vec();
        xm[c] -= h;
        let gp = lagrangian_gradient(tr, &xp, sigma, lam);
        let gm = lagrangian_gradient(tr, &xm, sigma, lam);
        for r in 0..n {
            let fd = (gp[r] - gm[r]) / (2.0 * h);
            let ad = dense[r * n + c];
            let err = (fd - ad).abs() / (1.0 + fd.abs());
            assert!(err < tol, "H[{r}][{c}]: fd {fd} vs exact {ad}");
            worst = worst.max(err);
            scale = scale.max(ad.abs());
            each(c, r, ad);
        }
    }
    (worst, scale)
}

/// A tuning aid for the emulator tests: applies `key=value` pairs read from
/// the environment variable `var` (whitespace-separated) to the firmware's
/// settings. Unset or empty: nothing changes (what CI runs). Keys:
/// `kv` `ptau` `pmax` `pspeed` `level` (foot placement), `spin`, `kp` `kd`
/// (joint PD, all joints), `bkp` `bkd` (base levelling), `ctkp` `ctkd` `pd`
/// (computed torque: acceleration gains, parallel joint PD), `beta`
/// (`base_null_level`), `levelbase` (the level base instead of the
/// contact-consistent one), `wait` `reach` `reachmax` (touchdown wait),
/// `osteps` `ofactor` (overspeed monitor). Other keys are ignored.
pub fn apply_tuning(var: &str, c: &mut strider_firmware::control::ControlConfig) {
    for kv in std::env::var(var).unwrap_or_default().split_whitespace() {
        let Some((k, v)) = kv.split_once('=') else { continue };
        let x: f32 = v.parse().unwrap_or(0.0);
        match k {
            "kv" => c.placement_gain = x,
            "ptau" => c.placement_tau = x,
            "pmax" => c.placement_max = x,
            "pspeed" => c.placement_speed = x,
            "spin" => c.spin_up_s = x,
            "kp" => c.kp = [x; MAX_JOINTS],
            "kd" => c.kd = [x; MAX_JOINTS],
            "level" => c.placement_level = x,
            "bkp" => c.base_kp = x,
            "bkd" => c.base_kd = x,
            "ctkp" => c.ct_kp = x,
            "ctkd" => c.ct_kd = x,
            "pd" => c.ct_joint_pd = x,
            "beta" => c.base_null_level = x,
            "levelbase" => c.ct_base = strider_firmware::control::BaseAcceleration::Level,
            "wait" => c.touchdown_wait_s = x,
            "reach" => c.reach_speed = x,
            "reachmax" => c.reach_max = x,
            "osteps" => c.overspeed_steps = x as u16,
            "ofactor" => c.overspeed_factor = x,
            _ => {}
        }
    }
}
