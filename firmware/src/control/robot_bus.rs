//! The robot bus of processor-in-the-loop runs: the simulated robot's state
//! to the board and the board's torques back, one frame each per control
//! step, beside the link (the board's UART2 on MPS2; the link stays on UART0).
//!
//! The host drives the time: the board runs one control step per state frame
//! it receives, with the frame's time, and answers with the torques and the
//! instructions the step took. Frames are COBS-delimited like the link's
//! serial frames, with a fixed little-endian layout and a CRC-32 (ISO-HDLC)
//! of the bytes before it:
//!
//! | frame | bytes |
//! |---|---|
//! | state, host → board | `b'S'`, `t_us: u64`, `q: [f32; NV]`, `v: [f32; NV]`, `contacts: u8` (0xFF: none), CRC-32 |
//! | torques, board → host | `b'T'`, `step: u32`, `mode: u8` ([`ControlMode`] index), `tau: [f32; NJ]`, `instructions: u32`, `cycles: u32`, `phase: f32`, `approaching: u8` (0 or 1), CRC-32 |

use super::measurement::Measurement;
use super::mode::ControlMode;
use strider_shared::crc::CRC32;

/// Bytes of a state frame for `nv` dofs before COBS.
pub const fn state_len(nv: usize) -> usize {
    1 + 8 + 8 * nv + 1 + 4
}
/// Bytes of a torque frame for `nj` joints before COBS.
pub const fn torque_len(nj: usize) -> usize {
    1 + 4 + 1 + 4 * nj + 4 + 4 + 4 + 1 + 4
}

/// What the board sends back after a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueFrame<const NJ: usize> {
    /// The controller's step count.
    pub step: u32,
    /// Mode after the step.
    pub mode: ControlMode,
    /// Joint torques, N·m.
    pub tau: [f32; NJ],
    /// Instructions the step took (0 where not measured).
    pub instructions: u32,
    /// Completed cycles of the gait clock.
    pub cycles: u32,
    /// Gait clock phase, s.
    pub phase: f32,
    /// The approach to the table's first sample runs (the clock waits).
    pub approaching: bool,
}

/// Why a frame was not accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BusError {
    /// Wrong length or kind byte.
    Malformed,
    /// CRC mismatch.
    Crc,
    /// The output buffer is too small.
    TooShort,
}

struct Writer<'a> {
    out: &'a mut [u8],
    n: usize,
}
impl Writer<'_> {
    fn put(&mut self, b: &[u8]) -> Result<(), BusError> {
        let end = self.n + b.len();
        self.out.get_mut(self.n..end).ok_or(BusError::TooShort)?.copy_from_slice(b);
        self.n = end;
        Ok(())
    }
    fn finish(mut self) -> Result<usize, BusError> {
        let crc = CRC32.checksum(self.out.get(..self.n).ok_or(BusError::TooShort)?);
        self.put(&crc.to_le_bytes())?;
        Ok(self.n)
    }
}

struct Reader<'a> {
    b: &'a [u8],
    n: usize,
}
impl Reader<'_> {
    fn take<const K: usize>(&mut self) -> Result<[u8; K], BusError> {
        let mut a = [0u8; K];
        a.copy_from_slice(self.b.get(self.n..self.n + K).ok_or(BusError::Malformed)?);
        self.n += K;
        Ok(a)
    }
    fn f32(&mut self) -> Result<f32, BusError> {
        Ok(f32::from_le_bytes(self.take()?))
    }
}

fn check(bytes: &[u8], kind: u8, len: usize) -> Result<(), BusError> {
    if bytes.len() != len || bytes.first() != Some(&kind) {
        return Err(BusError::Malformed);
    }
    let (body, crc) = bytes.split_at(len - 4);
    let want = u32::from_le_bytes(crc.try_into().map_err(|_| BusError::Malformed)?);
    if CRC32.checksum(body) != want {
        return Err(BusError::Crc);
    }
    Ok(())
}

/// Writes a state frame (before COBS) into `out`; returns its length.
pub fn encode_state<const NV: usize>(m: &Measurement<NV>, out: &mut [u8]) -> Result<usize, BusError> {
    let mut w = Writer { out, n: 0 };
    w.put(b"S")?;
    w.put(&m.t_us.to_le_bytes())?;
    for x in m.q.iter().chain(m.v.iter()) {
        w.put(&x.to_le_bytes())?;
    }
    w.put(&[m.contacts.unwrap_or(0xFF)])?;
    w.finish()
}

/// Reads a state frame.
pub fn decode_state<const NV: usize>(bytes: &[u8]) -> Result<Measurement<NV>, BusError> {
    check(bytes, b'S', state_len(NV))?;
    let mut r = Reader { b: bytes, n: 1 };
    let t_us = u64::from_le_bytes(r.take()?);
    let mut m = Measurement { t_us, q: [0.0; NV], v: [0.0; NV], contacts: None };
    for x in m.q.iter_mut() {
        *x = r.f32()?;
    }
    for x in m.v.iter_mut() {
        *x = r.f32()?;
    }
    let [c] = r.take::<1>()?;
    m.contacts = if c == 0xFF { None } else { Some(c) };
    Ok(m)
}

fn mode_code(m: ControlMode) -> u8 {
    match m {
        ControlMode::Idle => 0,
        ControlMode::Hold => 1,
        ControlMode::Track => 2,
        ControlMode::Damp => 3,
        ControlMode::Fault => 4,
    }
}

fn mode_of(c: u8) -> Result<ControlMode, BusError> {
    Ok(match c {
        0 => ControlMode::Idle,
        1 => ControlMode::Hold,
        2 => ControlMode::Track,
        3 => ControlMode::Damp,
        4 => ControlMode::Fault,
        _ => return Err(BusError::Malformed),
    })
}

/// Writes a torque frame (before COBS) into `out`; returns its length.
pub fn encode_torques<const NJ: usize>(t: &TorqueFrame<NJ>, out: &mut [u8]) -> Result<usize, BusError> {
    let mut w = Writer { out, n: 0 };
    w.put(b"T")?;
    w.put(&t.step.to_le_bytes())?;
    w.put(&[mode_code(t.mode)])?;
    for x in t.tau.iter() {
        w.put(&x.to_le_bytes())?;
    }
    w.put(&t.instructions.to_le_bytes())?;
    w.put(&t.cycles.to_le_bytes())?;
    w.put(&t.phase.to_le_bytes())?;
    w.put(&[u8::from(t.approaching)])?;
    w.finish()
}

/// Reads a torque frame.
pub fn decode_torques<const NJ: usize>(bytes: &[u8]) -> Result<TorqueFrame<NJ>, BusError> {
    check(bytes, b'T', torque_len(NJ))?;
    let mut r = Reader { b: bytes, n: 1 };
    let step = u32::from_le_bytes(r.take()?);
    let [mc] = r.take::<1>()?;
    let mut tau = [0.0; NJ];
    for x in tau.iter_mut() {
        *x = r.f32()?;
    }
    let instructions = u32::from_le_bytes(r.take()?);
    let cycles = u32::from_le_bytes(r.take()?);
    let phase = r.f32()?;
    let approaching = match r.take::<1>()? {
        [0] => false,
        [1] => true,
        _ => return Err(BusError::Malformed),
    };
    Ok(TorqueFrame { step, mode: mode_of(mc)?, tau, instructions, cycles, phase, approaching })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_frame_round_trips_and_rejects_damage() {
        let t = TorqueFrame::<3> { step: 7, mode: ControlMode::Track, tau: [0.5, -1.0, 2.0], instructions: 31_000, cycles: 4, phase: 0.25, approaching: true };
        let mut raw = [0u8; torque_len(3)];
        let n = encode_torques(&t, &mut raw).unwrap();
        assert_eq!(n, torque_len(3));
        assert_eq!(decode_torques::<3>(&raw).unwrap(), t);
        let mut bad = raw;
        bad[5] ^= 1;
        assert_eq!(decode_torques::<3>(&bad), Err(BusError::Crc));
        assert_eq!(decode_torques::<3>(raw.get(..n - 1).unwrap()), Err(BusError::Malformed));
        let mut short = [0u8; 8];
        assert_eq!(encode_torques(&t, &mut short), Err(BusError::TooShort));
    }
}
