//! Processor in the loop, first step: the board firmware boots in
//! `qemu-system-arm -machine mps2-an500`, answers over its UART (the wire
//! protocol, COBS frames on a TCP-backed serial port), takes a table, tracks
//! it on its timer and reports in telemetry; when the host falls silent the
//! watchdog puts it in damping.
//!
//! Needs `qemu-system-arm` (scripts/install-qemu.sh) and the
//! `thumbv7em-none-eabihf` target: with `CI=true` a missing one fails the
//! test with a message that says what to install, elsewhere the test is
//! skipped with that message.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use heapless::Vec as HVec;
use strider_firmware::control::{quadruped, quadruped_link_config};
use strider_shared::envelope::{seal, unseal};
use strider_shared::gait::{samples_crc, Interpolation, JointSample, Sample, TableHeader};
use strider_shared::msg::{DevMsg, HostMsg, Mode};
use strider_shared::schema::SCHEMA_HASH;
use strider_shared::serial::{encode, encoded_max, Decoder};
use strider_shared::{FORMAT_VERSION, MAX_ENVELOPE};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// `Err(message)` when something the test needs is missing.
fn need(what: &str, ok: bool, hint: &str) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(format!("{what} is missing: {hint}"))
    }
}

fn skip_or_fail(msg: String) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true and {msg}");
    }
    // straight to the process's stderr: libtest's capture would hide an eprintln
    let _ = writeln!(std::io::stderr(), "SKIPPED (not CI): {msg}");
}

fn board_elf() -> Result<PathBuf, String> {
    let qemu = Command::new("qemu-system-arm").arg("--version").output().is_ok_and(|o| o.status.success());
    need("qemu-system-arm", qemu, "run scripts/install-qemu.sh (QEMU 10 from bookworm-backports)")?;
    let board = root().join("firmware/board");
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["build", "--release", "--locked"])
        .current_dir(&board)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("RUSTFLAGS")
        .status()
        .map_err(|e| format!("cargo: {e}"))?;
    need("a board build (thumbv7em-none-eabihf target)", status.success(), "rustup target add thumbv7em-none-eabihf")?;
    Ok(board.join("target/thumbv7em-none-eabihf/release/strider-board"))
}

/// Flash and RAM of an ELF32 (little-endian) image: flash = allocated
/// sections with contents (vector table, text, rodata, data's load image),
/// RAM = allocated sections in the RAM region (data, bss, uninit).
fn elf_sizes(elf: &Path) -> (u64, u64) {
    let b = std::fs::read(elf).unwrap();
    let u16at = |o: usize| u16::from_le_bytes([b[o], b[o + 1]]) as usize;
    let u32at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as u64;
    assert_eq!(&b[..5], b"\x7fELF\x01", "ELF32");
    let (shoff, shentsize, shnum) = (u32at(0x20) as usize, u16at(0x2E), u16at(0x30));
    let (mut flash, mut ram) = (0, 0);
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let (kind, flags, addr, size) = (u32at(h + 4), u32at(h + 8), u32at(h + 12), u32at(h + 20));
        if flags & 0x2 == 0 {
            continue; // not SHF_ALLOC
        }
        if addr >= 0x2000_0000 {
            ram += size;
        }
        if kind != 8 {
            flash += size; // not SHT_NOBITS: stored in the image
        }
    }
    (flash, ram)
}

struct Qemu {
    child: Child,
    stream: TcpStream,
    bus: TcpStream,
    decoder: Decoder<{ encoded_max(MAX_ENVELOPE) }>,
    seq: u16,
    console: PathBuf,
}

impl Drop for Qemu {
    fn drop(&mut self) {
        strider_host::emulate::pil::stop_under_timeout(&mut self.child);
    }
}

impl Qemu {
    fn start(elf: &Path) -> Qemu {
        let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let bus_port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let console = std::env::temp_dir().join(format!("strider-board-uart1-{port}.log"));
        let child = Command::new("timeout")
            .args(["120", "qemu-system-arm", "-machine", "mps2-an500", "-nographic", "-monitor", "none", "-icount", "shift=0"])
            .arg("-serial")
            .arg(format!("tcp:127.0.0.1:{port},server=on,wait=off,nodelay=on"))
            .arg("-serial")
            .arg(format!("file:{}", console.display()))
            .arg("-serial")
            .arg(format!("tcp:127.0.0.1:{bus_port},server=on,wait=off,nodelay=on"))
            .arg("-kernel")
            .arg(elf)
            .stdin(Stdio::null())
            .spawn()
            .expect("spawn qemu");
        let connect = |port: u16| {
            let t0 = Instant::now();
            let s = loop {
                match TcpStream::connect(("127.0.0.1", port)) {
                    Ok(s) => break s,
                    Err(_) if t0.elapsed() < Duration::from_secs(10) => std::thread::sleep(Duration::from_millis(50)),
                    Err(e) => panic!("qemu's UART on port {port} did not open: {e}"),
                }
            };
            s.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
            s.set_nodelay(true).unwrap();
            s
        };
        let stream = connect(port);
        let bus = connect(bus_port);
        Qemu { child, stream, bus, decoder: Decoder::new(), seq: 0, console }
    }

    fn send(&mut self, msg: &HostMsg) -> u16 {
        let mut env = [0u8; MAX_ENVELOPE];
        let n = seal(self.seq, msg, &mut env).unwrap();
        let mut frame = vec![0u8; encoded_max(n)];
        let m = encode(&env[..n], &mut frame).unwrap();
        self.stream.write_all(&frame[..m]).unwrap();
        self.seq = self.seq.wrapping_add(1);
        self.seq.wrapping_sub(1)
    }

    /// Messages received within `wait`.
    fn receive(&mut self, wait: Duration) -> Vec<DevMsg> {
        let t0 = Instant::now();
        let mut out = Vec::new();
        let mut buf = [0u8; 512];
        while t0.elapsed() < wait {
            match self.stream.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => {
                    for &b in &buf[..n] {
                        if let Some(Ok(env)) = self.decoder.feed(b) {
                            if let Ok((_, m)) = unseal::<DevMsg>(env) {
                                out.push(m);
                            }
                        }
                    }
                }
                Err(_) => {}
            }
        }
        out
    }

    /// Sends `msg` and waits (up to 10 s) for the answer to it.
    fn request(&mut self, msg: &HostMsg) -> DevMsg {
        let seq = self.send(msg);
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            for m in self.receive(Duration::from_millis(20)) {
                if m.answers() == Some(seq) {
                    return m;
                }
            }
        }
        panic!("no answer to {msg:?}; console: {}", std::fs::read_to_string(&self.console).unwrap_or_default());
    }
}

fn standing_table() -> (TableHeader, Vec<Sample>) {
    let cfg = quadruped_link_config(40_000, [0, 1, 0]).unwrap();
    let q0 = quadruped::standing_joint_angles();
    let n = 16;
    let samples: Vec<Sample> = (0..n)
        .map(|k| Sample {
            t: 0.2 * k as f32 / n as f32,
            contacts: 0b1111,
            joints: q0.iter().map(|q| JointSample { q: *q, qd: 0.0, tau_ff: 0.0, gains: None }).collect(),
        })
        .collect();
    let header = TableHeader {
        format_version: FORMAT_VERSION,
        schema_hash: SCHEMA_HASH,
        model_hash: cfg.model_hash,
        joint_names_hash: 0,
        joint_count: 12,
        foot_count: 4,
        sample_count: n as u16,
        period: 0.2,
        repeats: true,
        interpolation: Interpolation::CubicHermite,
        limits: HVec::from_slice(&cfg.actuator_limits).unwrap(),
    };
    (header, samples)
}

#[test]
fn board_boots_in_qemu_answers_tracks_and_damps_when_the_link_goes_quiet() {
    let elf = match board_elf() {
        Ok(e) => e,
        Err(msg) => return skip_or_fail(msg),
    };
    let (flash, ram) = elf_sizes(&elf);
    eprintln!("board binary: flash {flash} B, RAM {ram} B (static)");
    assert!(flash > 10_000 && ram > 100_000, "flash {flash} RAM {ram}");
    let mut q = Qemu::start(&elf);
    // identity over the UART
    let DevMsg::Identity { identity, .. } = q.request(&HostMsg::GetIdentity) else { panic!("not an identity") };
    assert_eq!(identity.model_hash, quadruped::QUADRUPED.hash());
    assert_eq!(identity.joint_count, 12);
    assert_eq!(identity.schema_hash, SCHEMA_HASH);
    // upload a standing table, start it
    let (header, samples) = standing_table();
    assert!(matches!(q.request(&HostMsg::Begin { upload_id: 7, header }), DevMsg::Ack { .. }));
    for (k, c) in samples.chunks(8).enumerate() {
        let msg = HostMsg::Chunk { upload_id: 7, first: (k * 8) as u16, samples: HVec::from_slice(c).unwrap() };
        assert!(matches!(q.request(&msg), DevMsg::Ack { .. }));
    }
    let crc = samples_crc(samples.iter()).unwrap();
    assert!(matches!(q.request(&HostMsg::Commit { upload_id: 7, sample_count: 16, crc }), DevMsg::Ack { .. }));
    // active at the next boundary (the board is idle: its next step)
    let t0 = Instant::now();
    loop {
        if let DevMsg::Status { status, .. } = q.request(&HostMsg::GetStatus) {
            if status.active.is_some_and(|a| a.upload_id == 7) {
                break;
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(10), "table never became active");
    }
    assert!(matches!(q.request(&HostMsg::Start), DevMsg::Ack { .. }));
    // telemetry says Running while heartbeats flow
    let mut running = 0;
    let t0 = Instant::now();
    while running < 5 && t0.elapsed() < Duration::from_secs(20) {
        q.send(&HostMsg::Heartbeat { counter: 0 });
        for m in q.receive(Duration::from_millis(10)) {
            if let DevMsg::Telemetry(t) = m {
                assert_ne!(t.mode, Mode::Damping, "damped while the link was alive: {t:?}");
                if t.mode == Mode::Running {
                    running += 1;
                    assert!(t.stability_index.is_finite() && t.tau.iter().all(|x| x.is_finite()), "{t:?}");
                }
            }
        }
    }
    assert!(running >= 5, "no Running telemetry; console: {}", std::fs::read_to_string(&q.console).unwrap_or_default());
    // the host falls silent: damping, fault LinkTimeout
    let t0 = Instant::now();
    let mut damped = false;
    while !damped && t0.elapsed() < Duration::from_secs(20) {
        for m in q.receive(Duration::from_millis(50)) {
            if let DevMsg::Telemetry(t) = m {
                if t.mode == Mode::Damping {
                    assert_eq!(t.fault, strider_shared::msg::Fault::LinkTimeout);
                    damped = true;
                }
            }
        }
    }
    assert!(damped, "no damping after the link went quiet");
    let console = std::fs::read_to_string(&q.console).unwrap_or_default();
    assert!(console.contains("strider-board"), "console: {console}");
    eprintln!("board console:\n{console}");
}

/// Processor in the loop, lock-step: the host sends the robot's state on the
/// robot bus (UART2), the board answers each with one step's torques and its
/// instruction count.
#[test]
fn board_runs_in_lock_step_on_the_robot_bus() {
    use strider_firmware::control::robot_bus::{decode_torques, encode_state, state_len};
    use strider_firmware::control::{ControlMode, Measurement};
    let elf = match board_elf() {
        Ok(e) => e,
        Err(msg) => return skip_or_fail(msg),
    };
    let mut q = Qemu::start(&elf);
    let DevMsg::Identity { .. } = q.request(&HostMsg::GetIdentity) else { panic!("not an identity") };
    let mut x = [0.0f32; quadruped::NV];
    x[2] = quadruped::STANDING_HEIGHT as f32;
    x[6..].copy_from_slice(&quadruped::standing_joint_angles());
    let mut dec: Decoder<256> = Decoder::new();
    let mut modes = Vec::new();
    let mut instructions = Vec::new();
    let mut last_tau = [0.0f32; 12];
    for k in 0..60u64 {
        if k == 5 {
            q.send(&HostMsg::Hold);
        }
        if k % 5 == 0 {
            q.send(&HostMsg::Heartbeat { counter: k as u32 });
        }
        let _ = q.receive(Duration::from_millis(1));
        let m = Measurement::at_rest(k * 1000, x);
        let mut raw = [0u8; state_len(quadruped::NV)];
        let n = encode_state(&m, &mut raw).unwrap();
        let mut f = vec![0u8; encoded_max(n)];
        let l = encode(&raw[..n], &mut f).unwrap();
        q.bus.write_all(&f[..l]).unwrap();
        // exactly one torque frame per state frame
        let t0 = Instant::now();
        let reply = 'wait: loop {
            let mut b = [0u8; 128];
            if let Ok(n) = q.bus.read(&mut b) {
                for &c in &b[..n] {
                    if let Some(Ok(fr)) = dec.feed(c) {
                        break 'wait decode_torques::<12>(fr).unwrap();
                    }
                }
            }
            assert!(t0.elapsed() < Duration::from_secs(10), "no torque frame for state {k}");
        };
        modes.push(reply.mode);
        instructions.push(reply.instructions);
        last_tau = reply.tau;
    }
    assert_eq!(modes[0], ControlMode::Idle);
    assert_eq!(*modes.last().unwrap(), ControlMode::Hold, "{modes:?}");
    assert!(last_tau.iter().all(|t| t.is_finite()) && last_tau.iter().any(|t| *t != 0.0), "{last_tau:?}");
    let hold_max = instructions[10..].iter().max().copied().unwrap();
    assert!(hold_max > 5_000 && hold_max < 60_000, "instructions per Hold step: {instructions:?}");
    eprintln!("instructions per step (Idle, then Hold with computed torque): {instructions:?}");
}
