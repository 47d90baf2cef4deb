//! Strider's board firmware: the link on UART0, the control loop on SysTick.
//!
//! Reference board: Arm MPS2 with the AN500 image (Cortex-M7), as
//! `qemu-system-arm -machine mps2-an500` emulates it. UART0 (CMSDK APB UART at
//! 0x4000_4000) carries the COBS-framed wire protocol; UART1 (0x4000_5000) is
//! a text console (boot banner, step timing, the benchmark); UART2
//! (0x4000_6000) is the robot bus of processor-in-the-loop runs
//! (`strider_firmware::control::robot_bus`). See README.md.
#![no_std]
#![no_main]

mod app;
#[cfg(feature = "bench")]
mod bench;
mod board;
mod mps2;
mod robot;

use core::fmt::Write as _;
use cortex_m_rt::entry;
use strider_firmware::control::{quadruped_controller, quadruped_link_config, QuadrupedController};
use strider_firmware::link::serial::{SerialEnd, SERIAL_FRAME_MAX};
use strider_firmware::link::Link;

/// Link watchdog: damping 50 ms after the last valid frame... once the host
/// has spoken at all (the link reports `NeverSeen` before that).
const WATCHDOG_US: u64 = 40_000;
const BAUD: u32 = 115_200;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // No torque is commanded from here on: the motor drivers' own watchdog
    // (on a real board) or nothing (QEMU) takes over.
    loop {
        cortex_m::asm::nop();
    }
}

fn halt(console: &mut impl core::fmt::Write, what: &str) -> ! {
    let _ = writeln!(console, "strider-board: {what}");
    loop {
        cortex_m::asm::nop();
    }
}

/// The core this runs on, from the CPUID register's part number (bits
/// 15:4): the same binary boots on `mps2-an500` (Cortex-M7) and, built with
/// `target-cpu=cortex-m4`, on `mps2-an386` (Cortex-M4F).
fn core_name(cpuid: u32) -> &'static str {
    match (cpuid >> 4) & 0xFFF {
        0xC24 => "Cortex-M4",
        0xC27 => "Cortex-M7",
        0xC23 => "Cortex-M3",
        0xC20 => "Cortex-M0",
        _ => "an unknown Arm core",
    }
}

#[entry]
fn main() -> ! {
    // SAFETY: the two UARTs of the MPS2 board, used only here
    let uart = unsafe { mps2::CmsdkUart::new(mps2::UART0, BAUD) };
    let mut console = unsafe { mps2::CmsdkUart::new(mps2::UART1, BAUD) };
    let bus = unsafe { mps2::CmsdkUart::new(mps2::UART2, BAUD) };
    let Some(cp) = cortex_m::Peripherals::take() else { halt(&mut console, "no core peripherals") };
    let _ = writeln!(console, "strider-board {}: boot ({})", env!("CARGO_PKG_VERSION"), core_name(cp.CPUID.base.read()));
    let Ok(cfg) = quadruped_link_config(WATCHDOG_US, [0, 1, 0]) else { halt(&mut console, "link config") };
    let Some(link) = cortex_m::singleton!(: Link = Link::new(cfg)) else { halt(&mut console, "link") };
    let Some(serial) = cortex_m::singleton!(: SerialEnd = SerialEnd::new()) else { halt(&mut console, "serial") };
    let Some(frame) = cortex_m::singleton!(: [u8; SERIAL_FRAME_MAX] = [0; SERIAL_FRAME_MAX]) else { halt(&mut console, "frame") };
    let Ok(c) = quadruped_controller(None) else { halt(&mut console, "controller") };
    let Some(ctl) = cortex_m::singleton!(: QuadrupedController = c) else { halt(&mut console, "controller") };
    let syst = cp.SYST;
    #[cfg(feature = "bench")]
    let syst = {
        use strider_firmware::model::Data;
        use strider_shared::MAX_ENVELOPE;
        let Ok(mut c) = quadruped_controller(None) else { halt(&mut console, "bench controller") };
        let mut cc = *c.config();
        cc.telemetry_every = 1;
        let Ok(m) = strider_firmware::control::quadruped::model::<f32>() else { halt(&mut console, "bench model") };
        if let Ok(b) = strider_firmware::control::Controller::new(m, cc, &strider_firmware::control::quadruped::FOOT_FRAMES) {
            c = b;
        }
        let Some(bctl) = cortex_m::singleton!(: QuadrupedController = c) else { halt(&mut console, "bench") };
        let Some(data) = cortex_m::singleton!(: Data<f32, 9, 18> = Data::new()) else { halt(&mut console, "bench") };
        let Some(env) = cortex_m::singleton!(: [u8; MAX_ENVELOPE] = [0; MAX_ENVELOPE]) else { halt(&mut console, "bench") };
        // the bench drives the link without heartbeats: a watchdog longer than the run
        let Ok(bcfg) = quadruped_link_config(60_000_000, [0, 1, 0]) else { halt(&mut console, "bench") };
        let Some(blink) = cortex_m::singleton!(: Link = Link::new(bcfg)) else { halt(&mut console, "bench") };
        bench::run(syst, &mut console, blink, serial, bctl, data, frame, env)
    };
    let timer = mps2::SysTickTimer::new(syst, ctl.config().rate_hz);
    let _ = writeln!(console, "strider-board: control loop at {} Hz, link on UART0 at {} baud", ctl.config().rate_hz, BAUD);
    app::run(uart, bus, mps2::INSTRUCTIONS_PER_CLOCK, console, timer, robot::StandingRobot::new(), link, serial, ctl, frame, 100)
}
