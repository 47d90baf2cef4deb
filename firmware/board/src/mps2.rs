//! The MPS2 port: CMSDK APB UARTs and the SysTick timer. Everything
//! board-specific is in this file; the rest of the firmware sees only the
//! `embedded-io` traits and [`crate::board::ControlTimer`].

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::exception;
use embedded_io::{ErrorType, Read, ReadReady, Write, WriteReady};

use crate::board::ControlTimer;

/// The MPS2 system (and SysTick core) clock, Hz.
pub const SYSCLK_HZ: u32 = 25_000_000;
/// UART0 (the link) and UART1 (the text console).
pub const UART0: usize = 0x4000_4000;
/// UART1, the text console.
pub const UART1: usize = 0x4000_5000;
/// UART2, the robot bus of processor-in-the-loop runs.
pub const UART2: usize = 0x4000_6000;
/// Instructions per core clock under `qemu-system-arm -icount shift=0` (one
/// instruction per virtual ns, 40 ns per 25 MHz clock); on hardware the
/// "instructions" of the robot bus are clocks × this.
pub const INSTRUCTIONS_PER_CLOCK: u32 = 40;

const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;

/// A CMSDK APB UART, polled.
pub struct CmsdkUart {
    base: usize,
}

impl CmsdkUart {
    /// Takes the UART at `base`, enables TX and RX at `baud`.
    ///
    /// # Safety
    /// `base` must be a CMSDK APB UART that nothing else drives.
    pub unsafe fn new(base: usize, baud: u32) -> Self {
        let u = CmsdkUart { base };
        u.write_reg(BAUDDIV, (SYSCLK_HZ / baud.max(1)).max(16));
        u.write_reg(CTRL, CTRL_TX_EN | CTRL_RX_EN);
        u
    }
    fn reg(&self, off: usize) -> *mut u32 {
        (self.base + off) as *mut u32
    }
    fn read_reg(&self, off: usize) -> u32 {
        // SAFETY: a device register of the UART this value owns
        unsafe { core::ptr::read_volatile(self.reg(off)) }
    }
    fn write_reg(&self, off: usize, v: u32) {
        // SAFETY: as above
        unsafe { core::ptr::write_volatile(self.reg(off), v) }
    }
}

impl ErrorType for CmsdkUart {
    type Error = core::convert::Infallible;
}

impl ReadReady for CmsdkUart {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(self.read_reg(STATE) & STATE_RX_FULL != 0)
    }
}

impl Read for CmsdkUart {
    /// Reads the bytes that are there (at least one: blocks until one is).
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let mut n = 0;
        for b in buf.iter_mut() {
            if n > 0 && self.read_reg(STATE) & STATE_RX_FULL == 0 {
                break;
            }
            while self.read_reg(STATE) & STATE_RX_FULL == 0 {}
            *b = (self.read_reg(DATA) & 0xFF) as u8;
            n += 1;
        }
        Ok(n)
    }
}

impl WriteReady for CmsdkUart {
    fn write_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(self.read_reg(STATE) & STATE_TX_FULL == 0)
    }
}

impl Write for CmsdkUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        for b in buf {
            while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
            self.write_reg(DATA, u32::from(*b));
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
        Ok(())
    }
}

impl core::fmt::Write for CmsdkUart {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let _ = Write::write(self, s.as_bytes());
        Ok(())
    }
}

static TICKS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    TICKS.fetch_add(1, Ordering::Relaxed);
}

/// The control-rate timer on SysTick (core clock), one interrupt per period.
pub struct SysTickTimer {
    _syst: SYST,
    reload: u32,
    seen: u32,
}

impl SysTickTimer {
    /// SysTick interrupting at `rate_hz`.
    pub fn new(mut syst: SYST, rate_hz: u32) -> Self {
        let reload = SYSCLK_HZ / rate_hz.max(1);
        syst.disable_counter();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(reload - 1);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        SysTickTimer { _syst: syst, reload, seen: 0 }
    }

}

impl ControlTimer for SysTickTimer {
    fn tick(&mut self) -> bool {
        let t = TICKS.load(Ordering::Relaxed);
        if t != self.seen {
            self.seen = t;
            true
        } else {
            false
        }
    }
    fn now_us(&self) -> u64 {
        // ticks, then the counter, then ticks again: consistent across a wrap
        loop {
            let t0 = TICKS.load(Ordering::Relaxed);
            let cv = SYST::get_current();
            let t1 = TICKS.load(Ordering::Relaxed);
            if t0 == t1 {
                let period_us = 1_000_000 / (SYSCLK_HZ / self.reload) as u64;
                let into = u64::from(self.reload - 1 - cv.min(self.reload - 1)) * period_us / u64::from(self.reload);
                return u64::from(t0) * period_us + into;
            }
        }
    }
    fn quiet(&mut self) {
        self._syst.disable_interrupt();
    }
    fn counter(&self) -> u32 {
        SYST::get_current()
    }
    fn counter_elapsed(&self, start: u32, end: u32) -> u32 {
        // a down counter from reload − 1 to 0: at most one wrap in a span
        // shorter than a period
        if start >= end {
            start - end
        } else {
            start + (self.reload - end)
        }
    }
}

#[cfg(feature = "bench")]
/// SysTick as a free-running down counter of core clocks, no interrupt: the
/// benchmark's stopwatch (24 bits: spans up to 0.67 s at 25 MHz).
pub struct Stopwatch {
    _syst: SYST,
}

#[cfg(feature = "bench")]
impl Stopwatch {
    /// Starts the counter.
    pub fn new(mut syst: SYST) -> Self {
        syst.disable_interrupt();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        Stopwatch { _syst: syst }
    }
    /// The counter now.
    #[inline(always)]
    pub fn now(&self) -> u32 {
        SYST::get_current()
    }
    /// Gives SysTick back.
    pub fn into_syst(self) -> SYST {
        self._syst
    }
    /// Core clocks from `start` to `end` (readings of [`Stopwatch::now`]).
    pub fn elapsed(start: u32, end: u32) -> u32 {
        start.wrapping_sub(end) & 0x00FF_FFFF
    }
}
