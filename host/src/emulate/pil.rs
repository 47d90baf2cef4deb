//! Processor in the loop: the board firmware (`firmware/board`) in
//! `qemu-system-arm -machine mps2-an500`, in lock-step with the simulator.
//!
//! The plant, the emulated serial line and the scenario are software in the
//! loop's ([`super::run_with`]); only the [`Firmware`] differs. [`Pil`] holds
//! QEMU (under `timeout`, `-icount shift=0`: one instruction per virtual ns,
//! so the board's SysTick measures instructions exactly and runs repeat) with
//! two UARTs on TCP ports of 127.0.0.1:
//!
//! * UART0, the link: every frame that reaches the device on the emulated
//!   line is written to the board, and when it is a valid envelope (the board
//!   answers every one exactly once) the answer is awaited before the
//!   emulator goes on, so the host sees it at the same control time as in
//!   software in the loop;
//! * UART2, the robot bus (`strider_firmware::control::robot_bus`): each
//!   control period the simulated measurement goes out as a state frame, and
//!   the board runs one step on it and answers with the torques and the
//!   instructions the step took. The board steps only on a state frame, so
//!   nothing depends on wall-clock time.
//!
//! In lock-step the board sends telemetry at every step (see the board's
//! `app.rs`): the emulator scores every step from it (tracking error, S_H,
//! fault), as software in the loop scores every `StepOutput`, and passes to
//! the host's transport only the records the firmware's configured rate
//! (`telemetry_every`, and at every transition) would send, so the emulated
//! line carries what it carries in software in the loop.
//!
//! Transitions are the board's own, as software in the loop reports the
//! controller's: each record's `transitions` counter tells how many the
//! firmware made since the previous record the emulator read, and its
//! `last_transition` gives the latest with its cause. When the counter grew
//! by more than one (two transitions in one step, or records that did not
//! reach the emulator), only the latest is known: the others are counted in
//! [`EmulateReport::missed_transitions`](super::EmulateReport), not guessed.
//! Completed cycles, the gait phase and the approach flag come in each
//! torque frame of the robot bus.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::io::{ErrorKind, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use strider_firmware::control::mode::ControlMode;
use strider_firmware::control::robot_bus::{decode_torques, encode_state, state_len, torque_len, TorqueFrame};
use strider_firmware::control::{quadruped, ControlConfig, Measurement};
use strider_shared::envelope::{open, unseal};
use strider_shared::msg::{DevMsg, Telemetry};
use strider_shared::serial::{encode, encoded_max, Decoder};
use strider_shared::MAX_ENVELOPE;

use super::{run_with, EmulateOptions, EmulateReport, Firmware, StepRecord, TransitionRecord, NJ, NV, STABLE_KD};
use crate::gait::GaitTable;

/// The board's link watchdog (`firmware/board/src/main.rs`), the one PIL runs with.
pub const BOARD_WATCHDOG: Duration = Duration::from_millis(40);
/// The board's joint derivative gain: the control crate's default (its
/// damping mode has the crate's default too), which the board runs (`quadruped_controller(None)`).
pub const BOARD_KD: f32 = STABLE_KD;

const FRAME_MAX: usize = encoded_max(MAX_ENVELOPE);

/// How to run the board.
#[derive(Clone, Debug)]
pub struct PilOptions {
    /// The board firmware's ELF.
    pub board_elf: PathBuf,
    /// The QEMU binary.
    pub qemu: String,
    /// Wall-clock limit of the QEMU process (`timeout`).
    pub wall_limit: Duration,
    /// Wall-clock limit for one answer of the board (a step, a link reply).
    pub reply_timeout: Duration,
}

impl PilOptions {
    /// The board built in this checkout, `qemu-system-arm` from `PATH`.
    pub fn new(board_elf: PathBuf) -> Self {
        PilOptions { board_elf, qemu: "qemu-system-arm".into(), wall_limit: Duration::from_secs(600), reply_timeout: Duration::from_secs(10) }
    }
}

/// The board firmware's package in this checkout.
pub fn board_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware/board")
}

/// Where `cargo build --release` in [`board_dir`] puts the board's ELF.
pub fn board_elf_path() -> PathBuf {
    board_dir().join("target/thumbv7em-none-eabihf/release/strider-board")
}

/// The command that builds the board firmware, for messages.
pub const BUILD_COMMAND: &str = "(cd firmware/board && cargo build --release --locked)  # needs `rustup target add thumbv7em-none-eabihf`";

/// Builds (or brings up to date) the board firmware with cargo and returns its
/// ELF; the error names the command to run by hand.
pub fn build_board() -> anyhow::Result<PathBuf> {
    let dir = board_dir();
    if !dir.join("Cargo.toml").is_file() {
        bail!("the board firmware's sources are not at {} (pass --board FILE, built by {BUILD_COMMAND})", dir.display());
    }
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(&cargo)
        .args(["build", "--release", "--locked", "--quiet"])
        .current_dir(&dir)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("RUSTFLAGS")
        .stdout(Stdio::null())
        .output()
        .with_context(|| format!("cannot run {cargo} to build the board firmware; build it with {BUILD_COMMAND}"))?;
    if !out.status.success() {
        bail!("building the board firmware failed; build it with {BUILD_COMMAND}:\n{}", String::from_utf8_lossy(&out.stderr));
    }
    let elf = board_elf_path();
    if !elf.is_file() {
        bail!("the board build left no {}; build it with {BUILD_COMMAND}", elf.display());
    }
    Ok(elf)
}

/// The version line of `qemu`, or an error that says how to install it.
pub fn qemu_version(qemu: &str) -> anyhow::Result<String> {
    let hint = "install it with scripts/install-qemu.sh (QEMU 10 from bookworm-backports)";
    let out = Command::new(qemu).arg("--version").output().with_context(|| format!("{qemu} is missing: {hint}"))?;
    if !out.status.success() {
        bail!("{qemu} --version failed: {hint}");
    }
    Ok(String::from_utf8_lossy(&out.stdout).lines().next().unwrap_or_default().to_string())
}

/// QEMU running the board, its link (UART0) and robot bus (UART2).
struct Qemu {
    child: Child,
    link: Option<TcpStream>,
    bus: Option<TcpStream>,
    console: PathBuf,
}

fn free_port() -> anyhow::Result<u16> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

impl Qemu {
    fn start(o: &PilOptions) -> anyhow::Result<Qemu> {
        if !o.board_elf.is_file() {
            bail!("no board firmware at {}; build it with {BUILD_COMMAND}", o.board_elf.display());
        }
        qemu_version(&o.qemu)?;
        let (port, bus_port) = (free_port()?, free_port()?);
        let console = std::env::temp_dir().join(format!("strider-pil-uart1-{}-{port}.log", std::process::id()));
        let child = Command::new("timeout")
            .arg(o.wall_limit.as_secs().max(1).to_string())
            .arg(&o.qemu)
            .args(["-machine", "mps2-an500", "-nographic", "-monitor", "none", "-icount", "shift=0"])
            .arg("-serial")
            .arg(format!("tcp:127.0.0.1:{port},server=on,wait=off,nodelay=on"))
            .arg("-serial")
            .arg(format!("file:{}", console.display()))
            .arg("-serial")
            .arg(format!("tcp:127.0.0.1:{bus_port},server=on,wait=off,nodelay=on"))
            .arg("-kernel")
            .arg(&o.board_elf)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .context("cannot start `timeout` (coreutils) with qemu-system-arm")?;
        let mut q = Qemu { child, link: None, bus: None, console };
        // on an error `q` is dropped, which stops QEMU
        q.link = Some(q.connect(port)?);
        q.bus = Some(q.connect(bus_port)?);
        Ok(q)
    }

    fn connect(&mut self, port: u16) -> anyhow::Result<TcpStream> {
        let t0 = Instant::now();
        loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => {
                    s.set_nodelay(true)?;
                    s.set_read_timeout(Some(Duration::from_millis(20)))?;
                    return Ok(s);
                }
                Err(e) => {
                    if let Ok(Some(st)) = self.child.try_wait() {
                        let mut err = String::new();
                        if let Some(mut s) = self.child.stderr.take() {
                            let _ = s.read_to_string(&mut err);
                        }
                        bail!("qemu-system-arm exited ({st}) before its UART on port {port} opened: {err}");
                    }
                    if t0.elapsed() > Duration::from_secs(10) {
                        bail!("qemu's UART on port {port} did not open within 10 s: {e}");
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        }
    }

    fn console(&self) -> String {
        std::fs::read_to_string(&self.console).unwrap_or_default()
    }

    fn stop(&mut self) {
        stop_under_timeout(&mut self.child);
    }
}

/// Stops a process started as `timeout N qemu-system-arm …`: SIGTERM to
/// `timeout`, which passes it on to QEMU (a SIGKILL would leave QEMU running,
/// orphaned, until its own limit), then reaps it (SIGKILL after 5 s).
pub fn stop_under_timeout(child: &mut Child) {
    let _ = Command::new("kill").arg("-TERM").arg(child.id().to_string()).status();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(5) {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
}

impl Qemu {
    fn link(&mut self) -> std::io::Result<&mut TcpStream> {
        self.link.as_mut().ok_or_else(|| std::io::Error::from(ErrorKind::NotConnected))
    }
    fn bus(&mut self) -> std::io::Result<&mut TcpStream> {
        self.bus.as_mut().ok_or_else(|| std::io::Error::from(ErrorKind::NotConnected))
    }
}

impl Drop for Qemu {
    fn drop(&mut self) {
        self.stop();
        let _ = std::fs::remove_file(&self.console);
    }
}

/// The board in QEMU as the emulator's firmware side.
pub struct Pil {
    qemu: Qemu,
    reply_timeout: Duration,
    /// What the board's link decoder sees (the same bytes): predicts its answers.
    down: Box<Decoder<FRAME_MAX>>,
    up: Box<Decoder<FRAME_MAX>>,
    up_raw: Vec<u8>,
    bus: Box<Decoder<{ encoded_max(torque_len(NJ)) }>>,
    /// Answers still owed by the board.
    owed: usize,
    /// Frames for the host's transport.
    out: VecDeque<Vec<u8>>,
    /// Telemetry records not yet matched to a step.
    telemetry: VecDeque<(Telemetry, Vec<u8>)>,
    /// The `transitions` counter of the last telemetry record read (the
    /// board's controller starts afresh, at 0, in lock-step).
    transitions_seen: u32,
    telemetry_every: u32,
    failed: Rc<RefCell<Option<String>>>,
}

impl Pil {
    /// Starts the board in QEMU.
    pub fn start(o: &PilOptions) -> anyhow::Result<Self> {
        let model = quadruped::model::<f32>().map_err(|e| anyhow::anyhow!("model: {e:?}"))?;
        let telemetry_every = ControlConfig::for_model(&model).telemetry_every.max(1);
        Ok(Pil {
            qemu: Qemu::start(o)?,
            reply_timeout: o.reply_timeout,
            down: Box::new(Decoder::new()),
            up: Box::new(Decoder::new()),
            up_raw: Vec::new(),
            bus: Box::new(Decoder::new()),
            owed: 0,
            out: VecDeque::new(),
            telemetry: VecDeque::new(),
            transitions_seen: 0,
            telemetry_every,
            failed: Rc::default(),
        })
    }

    /// The board's console (UART1) so far.
    pub fn console(&self) -> String {
        self.qemu.console()
    }

    fn fail(&mut self, what: String) -> anyhow::Error {
        let msg = format!("{what}; board console:\n{}", self.qemu.console());
        *self.failed.borrow_mut() = Some(msg.clone());
        anyhow::anyhow!(msg)
    }

    /// Reads what the board sent on the link; answers settle `owed`.
    fn read_link(&mut self) -> anyhow::Result<()> {
        let mut buf = [0u8; 1024];
        let n = match self.qemu.link()?.read(&mut buf) {
            Ok(0) => bail!("the board's link (UART0) closed"),
            Ok(n) => n,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => return Ok(()),
            Err(e) => return Err(e.into()),
        };
        for &b in buf.get(..n).unwrap_or(&[]) {
            self.up_raw.push(b);
            let got = match self.up.feed(b) {
                Some(Ok(env)) => Some(unseal::<DevMsg>(env).ok().map(|(_, m)| m)),
                Some(Err(_)) => Some(None),
                None => None,
            };
            let Some(msg) = got else { continue };
            let raw = std::mem::take(&mut self.up_raw);
            match msg {
                Some(DevMsg::Telemetry(t)) => self.telemetry.push_back((t, raw)),
                Some(m) => {
                    if m.answers().is_some() {
                        self.owed = self.owed.saturating_sub(1);
                    }
                    self.out.push_back(raw);
                }
                // a frame the board garbled: the host's transport drops it too
                None => self.out.push_back(raw),
            }
        }
        Ok(())
    }

    fn settle(&mut self) -> anyhow::Result<()> {
        let t0 = Instant::now();
        while self.owed > 0 {
            if let Err(e) = self.read_link() {
                return Err(self.fail(format!("link: {e}")));
            }
            if t0.elapsed() > self.reply_timeout {
                return Err(self.fail(format!("the board did not answer {} link message(s) within {:?}", self.owed, self.reply_timeout)));
            }
        }
        Ok(())
    }

    fn exchange(&mut self, m: &Measurement<NV>) -> anyhow::Result<(TorqueFrame<NJ>, Telemetry, Vec<u8>)> {
        let mut raw = [0u8; state_len(NV)];
        let n = encode_state(m, &mut raw).map_err(|e| anyhow::anyhow!("state frame: {e:?}"))?;
        let mut f = [0u8; encoded_max(state_len(NV))];
        let k = encode(raw.get(..n).unwrap_or(&[]), &mut f).map_err(|_| anyhow::anyhow!("state frame: COBS"))?;
        self.qemu.bus()?.write_all(f.get(..k).unwrap_or(&[])).context("robot bus (UART2)")?;
        let t0 = Instant::now();
        let torques = 'wait: loop {
            let mut b = [0u8; 256];
            match self.qemu.bus()?.read(&mut b) {
                Ok(0) => bail!("the board's robot bus (UART2) closed"),
                Ok(n) => {
                    for &c in b.get(..n).unwrap_or(&[]) {
                        if let Some(Ok(fr)) = self.bus.feed(c) {
                            match decode_torques::<NJ>(fr) {
                                Ok(t) => break 'wait t,
                                Err(e) => bail!("a bad torque frame from the board: {e:?}"),
                            }
                        }
                    }
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => {}
                Err(e) => return Err(e.into()),
            }
            if t0.elapsed() > self.reply_timeout {
                bail!("no torque frame from the board within {:?}", self.reply_timeout);
            }
        };
        // the step's telemetry was written before its torque frame
        let want = (m.t_us & 0xFFFF_FFFF) as u32;
        loop {
            while let Some((t, raw)) = self.telemetry.pop_front() {
                if t.t_us == want {
                    return Ok((torques, t, raw));
                }
            }
            self.read_link()?;
            if t0.elapsed() > self.reply_timeout {
                bail!("no telemetry from the board for the step at {} µs within {:?}", m.t_us, self.reply_timeout);
            }
        }
    }
}

/// The transitions a telemetry record shows since the record whose counter
/// was `seen`: the latest one, if the counter moved, as the report gives it,
/// and how many more the firmware made that the record does not show.
fn transitions_since(seen: u32, t: &Telemetry) -> (Option<TransitionRecord>, u32) {
    let made = t.transitions.wrapping_sub(seen);
    let Some(last) = t.last_transition.filter(|_| made > 0) else {
        // a counter that moved without a last transition: none can be shown
        return (None, made);
    };
    let name = |m| ControlMode::from_wire(m).map_or_else(|| format!("{m:?}"), |c| format!("{c:?}"));
    let record = TransitionRecord { t_s: 0.0, from: name(last.from), to: name(last.to), cause: format!("{:?}", last.cause) };
    (Some(record), made - 1)
}

impl Firmware for Pil {
    fn receive(&mut self, _now_us: u64, bytes: &[u8]) {
        if self.failed.borrow().is_some() {
            return;
        }
        // a leading delimiter ends whatever a corrupted frame left open, as
        // the emulated line's frames are separate
        let mut frame = Vec::with_capacity(bytes.len() + 1);
        frame.push(0);
        frame.extend_from_slice(bytes);
        for &b in &frame {
            if let Some(Ok(env)) = self.down.feed(b) {
                if open(env).is_ok() {
                    self.owed += 1;
                }
            }
        }
        if let Err(e) = self.qemu.link().and_then(|l| l.write_all(&frame)) {
            let _ = self.fail(format!("link (UART0): {e}"));
            return;
        }
        let _ = self.settle();
    }

    fn transmit(&mut self) -> Option<Vec<u8>> {
        self.out.pop_front()
    }

    fn step(&mut self, m: &Measurement<NV>) -> anyhow::Result<StepRecord> {
        if let Some(f) = self.failed.borrow().clone() {
            bail!("{f}");
        }
        self.settle()?;
        let (tq, t, raw) = match self.exchange(m) {
            Ok(x) => x,
            Err(e) => return Err(self.fail(format!("robot bus: {e:#}"))),
        };
        let moved = t.transitions != self.transitions_seen;
        let (latest, missed_transitions) = transitions_since(self.transitions_seen, &t);
        self.transitions_seen = t.transitions;
        // the records the firmware's configured rate sends reach the host
        if tq.step.is_multiple_of(self.telemetry_every) || moved {
            self.out.push_back(raw);
        }
        let scored = matches!(tq.mode, ControlMode::Hold | ControlMode::Track);
        Ok(StepRecord {
            tau: tq.tau,
            mode: tq.mode,
            transitions: latest.into_iter().collect(),
            missed_transitions,
            tracking_error: std::array::from_fn(|j| if scored { t.tracking_error.get(j).copied().unwrap_or(0.0) } else { 0.0 }),
            s_h: t.stability_index.is_finite().then_some(t.stability_index),
            cycles: tq.cycles,
            approaching: tq.approaching,
            instructions: Some(tq.instructions),
            trace: None,
        })
    }
}

/// `Err` naming the option when `opts` asks for what the board firmware
/// cannot be told over the link: another robot than the built-in
/// quadruped. (The law, the gains and the drives' armature reach it as
/// `SetLaw`, `SetGains` and `SetArmature`.)
pub fn check(opts: &EmulateOptions) -> anyhow::Result<()> {
    if opts.robot != super::EmuRobot::Quadruped {
        bail!("--pil runs the board firmware, which carries the built-in quadruped only; --urdf is software in the loop only");
    }
    Ok(())
}

/// Runs the scenario of [`super::run`] with the board firmware in QEMU.
///
/// The board's controller is the one it was built with (computed torque,
/// kd [`BOARD_KD`], the default damping, watchdog [`BOARD_WATCHDOG`]),
/// configured over the link as software in the loop is built: the law, the
/// joint gains of `opts` (`kd`, `knee_gains`, and the gains `configure`
/// sets; its other settings stay the board's) and the drives' armature. An
/// option that would need another firmware build is an error (`--urdf`);
/// `opts.watchdog` is taken as the board's.
pub fn run(table: Option<&GaitTable>, opts: &EmulateOptions, o: &PilOptions) -> anyhow::Result<EmulateReport> {
    check(opts)?;
    let opts = EmulateOptions { watchdog: BOARD_WATCHDOG, ..opts.clone() };
    let pil = Pil::start(o)?;
    let failed = pil.failed.clone();
    // a board that stopped answering shows as a host-side timeout: say why
    run_with(pil, table, &opts).map_err(|e| match failed.borrow().clone() {
        Some(f) => anyhow::anyhow!("processor in the loop failed: {f}"),
        None => e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use strider_firmware::control::telemetry::record;
    use strider_shared::msg::{Fault, Mode, Transition, TransitionCause};

    fn telemetry(transitions: u32, last: Option<(Mode, Mode, TransitionCause)>) -> Telemetry {
        let last = last.map(|(from, to, cause)| Transition { t_us: 7000, from, to, cause });
        record(7000, Mode::Damping, Fault::None, &[], &[], &[], &[], None, transitions, last)
    }

    #[test]
    fn pil_transitions_are_the_telemetry_ones_in_the_controller_names() {
        let t = telemetry(3, Some((Mode::Running, Mode::Damping, TransitionCause::Tilt)));
        let (r, missed) = transitions_since(2, &t);
        let r = r.expect("the latest transition");
        assert_eq!((r.from.as_str(), r.to.as_str(), r.cause.as_str(), missed), ("Track", "Damp", "Tilt", 0));
        // the counter did not move: the record's last transition is an old one
        assert_eq!(transitions_since(3, &t), (None, 0));
    }

    #[test]
    fn pil_a_counter_gap_is_counted_not_guessed() {
        // a step with NotFinite (Track → Damp) and then Stop (Damp → Idle)
        let t = telemetry(5, Some((Mode::Damping, Mode::Idle, TransitionCause::Stop)));
        let (r, missed) = transitions_since(3, &t);
        assert_eq!(r.map(|r| (r.from, r.to, r.cause)), Some(("Damp".into(), "Idle".into(), "Stop".into())));
        assert_eq!(missed, 1);
        // the counter wraps
        let t = telemetry(1, Some((Mode::Idle, Mode::Holding, TransitionCause::Hold)));
        assert_eq!(transitions_since(u32::MAX, &t).1, 1);
        // a moved counter without a transition shows none and misses them all
        assert_eq!(transitions_since(0, &telemetry(2, None)), (None, 2));
    }
}
