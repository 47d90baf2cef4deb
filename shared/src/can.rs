//! CAN framing: one envelope segmented into classic (8-byte) or CAN-FD (64-byte) frames.
//!
//! Every frame's first payload byte is a segment header: bit 7 set on the first
//! frame of a message, bits 0..=6 the frame's index in the message modulo 128
//! (index 0 is only the first frame's; after 127 comes 1).
//! The first frame then carries the envelope's length (u16 LE). An envelope of
//! at most 7 bytes goes in a single frame with header `0xC0` and no length. The envelope's
//! own CRC-32 covers the whole message. A receiver keeps one [`Reassembler`]
//! per CAN identifier, so an urgent message can overtake table data between
//! two of its frames.
//!
//! Identifiers (11-bit, lower wins arbitration), `+ node` (0..=15):
//!
//! | id      | direction | messages |
//! |---------|-----------|----------|
//! | `0x010` | host → fw | Stop, Hold, Damp, Abort, Heartbeat |
//! | `0x080` | fw → host | Ack, Refuse, Identity, Header, Samples, Status |
//! | `0x200` | host → fw | GetIdentity, Begin, Commit, Start, SetGains, ReadHeader, ReadSamples, GetStatus, SetArmature, SetLaw |
//! | `0x280` | fw → host | Telemetry |
//! | `0x300` | host → fw | Chunk (table data) |

use heapless::Vec;

use crate::envelope::FrameError;
use crate::msg::{DevMsg, HostMsg};

/// Payload bytes of a classic CAN frame.
pub const CLASSIC_MTU: usize = 8;
/// Payload bytes of a CAN-FD frame.
pub const FD_MTU: usize = 64;
/// Segment-header flag of a message's first frame.
pub const START: u8 = 0x80;
/// Segment header of a message that fits one frame whole (envelope <= 7 bytes):
/// no length field, the frame's data length gives it.
pub const SINGLE: u8 = 0xC0;

/// The priority class of a message, which picks its CAN identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Class {
    /// Host → fw: stop, hold, damp, abort, heartbeat. Wins over everything.
    Urgent,
    /// Fw → host: answers.
    Reply,
    /// Host → fw: commands other than urgent ones and table data.
    Control,
    /// Fw → host: telemetry.
    Telemetry,
    /// Host → fw: table chunks. Loses to everything.
    Bulk,
}

impl Class {
    /// Base identifier of the class (node 0).
    pub const fn base(self) -> u16 {
        match self {
            Class::Urgent => 0x010,
            Class::Reply => 0x080,
            Class::Control => 0x200,
            Class::Telemetry => 0x280,
            Class::Bulk => 0x300,
        }
    }

    /// The 11-bit identifier of this class for `node` (0..=15; higher bits ignored).
    pub const fn id(self, node: u8) -> u16 {
        self.base() | (node & 0x0F) as u16
    }

    /// The class and node of an identifier, if it is one of ours.
    pub const fn of_id(id: u16) -> Option<(Class, u8)> {
        let node = (id & 0x0F) as u8;
        let class = match id & !0x0F {
            0x010 => Class::Urgent,
            0x080 => Class::Reply,
            0x200 => Class::Control,
            0x280 => Class::Telemetry,
            0x300 => Class::Bulk,
            _ => return None,
        };
        Some((class, node))
    }

    /// The class a host message travels in.
    pub fn of_host(msg: &HostMsg) -> Class {
        match msg {
            HostMsg::Stop
            | HostMsg::Hold
            | HostMsg::Damp
            | HostMsg::Abort { .. }
            | HostMsg::Heartbeat { .. } => Class::Urgent,
            HostMsg::Chunk { .. } => Class::Bulk,
            _ => Class::Control,
        }
    }

    /// The class a firmware message travels in.
    pub fn of_dev(msg: &DevMsg) -> Class {
        match msg {
            DevMsg::Telemetry(_) => Class::Telemetry,
            _ => Class::Reply,
        }
    }
}

/// Smallest valid CAN-FD data length that holds `n` bytes (`n <= 64`).
pub const fn fd_len(n: usize) -> usize {
    match n {
        0..=8 => n,
        9..=12 => 12,
        13..=16 => 16,
        17..=20 => 20,
        21..=24 => 24,
        25..=32 => 32,
        33..=48 => 48,
        _ => 64,
    }
}

/// Frames a message of `envelope_len` bytes takes at `mtu` payload bytes per frame.
pub const fn frame_count(envelope_len: usize, mtu: usize) -> usize {
    let first = mtu - 3;
    if envelope_len < CLASSIC_MTU || envelope_len <= first {
        1
    } else {
        1 + (envelope_len - first).div_ceil(mtu - 1)
    }
}

/// Where segmentation of an envelope stands; holds no reference to the data, so
/// a sender can keep it beside its own buffer. [`Segmenter`] pairs it with the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SegmentCursor {
    pos: usize,
    index: u8,
    mtu: usize,
    done: bool,
}

impl SegmentCursor {
    /// A cursor at the start of a message of `len` bytes, at `mtu` bytes per frame
    /// (8 for classic CAN; 8, 12, 16, 20, 24, 32, 48 or 64 for CAN-FD).
    pub fn new(len: usize, mtu: usize) -> Result<Self, FrameError> {
        if !(CLASSIC_MTU..=FD_MTU).contains(&mtu) || fd_len(mtu) != mtu || len > usize::from(u16::MAX) {
            return Err(FrameError::BadLength);
        }
        Ok(SegmentCursor { pos: 0, index: 0, mtu, done: false })
    }

    /// Whether every frame has been produced.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Writes the next frame of `data` (the same bytes every call) into `out`;
    /// returns its length (padded to a valid CAN-FD length with 0x00), or `None`
    /// after the last frame.
    pub fn next_frame(&mut self, data: &[u8], out: &mut [u8; FD_MTU]) -> Option<usize> {
        if self.done {
            return None;
        }
        if self.index == 0 && data.len() < CLASSIC_MTU {
            out[0] = SINGLE;
            out.get_mut(1..=data.len())?.copy_from_slice(data);
            self.done = true;
            return Some(data.len() + 1);
        }
        let mut n;
        if self.index == 0 {
            let len = u16::try_from(data.len()).ok()?.to_le_bytes();
            out[0] = START;
            out[1] = len[0];
            out[2] = len[1];
            n = 3;
        } else {
            out[0] = self.index & 0x7F;
            n = 1;
        }
        let take = (self.mtu - n).min(data.len().saturating_sub(self.pos));
        let src = data.get(self.pos..self.pos + take)?;
        out.get_mut(n..n + take)?.copy_from_slice(src);
        self.pos += take;
        n += take;
        let padded = fd_len(n);
        out.get_mut(n..padded)?.fill(0);
        self.index = self.index.wrapping_add(1) & 0x7F;
        if self.index == 0 {
            // Index 0 is only ever the first frame's: skip it on wrap-around.
            self.index = 1;
        }
        if self.pos >= data.len() {
            self.done = true;
        }
        Some(padded)
    }
}

/// Cuts one envelope into frames.
#[derive(Debug)]
pub struct Segmenter<'a> {
    data: &'a [u8],
    cursor: SegmentCursor,
}

impl<'a> Segmenter<'a> {
    /// A segmenter for `envelope` at `mtu` bytes per frame (see [`SegmentCursor::new`]).
    pub fn new(envelope: &'a [u8], mtu: usize) -> Result<Self, FrameError> {
        Ok(Segmenter { data: envelope, cursor: SegmentCursor::new(envelope.len(), mtu)? })
    }

    /// Writes the next frame's payload into `out`; returns its length, or `None`
    /// after the last frame.
    pub fn next_frame(&mut self, out: &mut [u8; FD_MTU]) -> Option<usize> {
        self.cursor.next_frame(self.data, out)
    }
}

/// Reassembles one identifier's frames into envelopes, in a buffer of `N` bytes.
///
/// Survives garbage (frames without a start are dropped), truncation (a new
/// start frame abandons the partial message), repeats (a frame equal in index
/// to the previous one is ignored) and losses (an index gap abandons the
/// message). The envelope's CRC is checked by [`crate::envelope::open`].
#[derive(Debug)]
pub struct Reassembler<const N: usize> {
    buf: Vec<u8, N>,
    expected: usize,
    next: u8,
    last: u8,
    active: bool,
}

impl<const N: usize> Default for Reassembler<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Reassembler<N> {
    /// An idle reassembler.
    pub const fn new() -> Self {
        Reassembler { buf: Vec::new(), expected: 0, next: 0, last: 0, active: false }
    }

    /// Forgets any partial message.
    pub fn reset(&mut self) {
        self.buf.clear();
        self.active = false;
        self.expected = 0;
        self.next = 0;
        self.last = 0;
    }

    fn append(&mut self, data: &[u8]) -> Option<Result<&[u8], FrameError>> {
        let room = self.expected.saturating_sub(self.buf.len());
        let take = data.len().min(room);
        let part = data.get(..take).unwrap_or(&[]);
        if self.buf.extend_from_slice(part).is_err() {
            self.reset();
            return Some(Err(FrameError::TooLong));
        }
        self.last = self.next;
        self.next = self.next.wrapping_add(1) & 0x7F;
        if self.next == 0 {
            self.next = 1;
        }
        if self.buf.len() == self.expected {
            self.active = false;
            return Some(Ok(&self.buf));
        }
        None
    }

    /// Feeds one frame's payload. `None`: no message completed (or a repeat
    /// was ignored). `Some(Ok(env))`: a message completed. `Some(Err(_))`:
    /// the frame was invalid and any partial message was dropped.
    pub fn push(&mut self, frame: &[u8]) -> Option<Result<&[u8], FrameError>> {
        let Some((&hdr, rest)) = frame.split_first() else {
            return Some(Err(FrameError::BadLength));
        };
        if hdr & START != 0 {
            self.reset();
            if hdr == SINGLE {
                if rest.len() < crate::ENVELOPE_OVERHEAD || rest.len() >= CLASSIC_MTU {
                    return Some(Err(FrameError::BadLength));
                }
                if self.buf.extend_from_slice(rest).is_err() {
                    return Some(Err(FrameError::TooLong));
                }
                return Some(Ok(&self.buf));
            }
            if hdr != START {
                return Some(Err(FrameError::Sequence));
            }
            let (Some(&lo), Some(&hi)) = (rest.first(), rest.get(1)) else {
                return Some(Err(FrameError::BadLength));
            };
            let total = usize::from(u16::from_le_bytes([lo, hi]));
            if total > N {
                return Some(Err(FrameError::TooLong));
            }
            if total < crate::ENVELOPE_OVERHEAD {
                return Some(Err(FrameError::TooShort));
            }
            self.expected = total;
            self.active = true;
            return self.append(rest.get(2..).unwrap_or(&[]));
        }
        if hdr == self.last && self.last != 0 {
            return None; // a repeat of the frame before (also just after completion)
        }
        if !self.active {
            return Some(Err(FrameError::Sequence));
        }
        if hdr != self.next {
            self.reset();
            return Some(Err(FrameError::Sequence));
        }
        self.append(rest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(len: usize, mtu: usize) {
        let data: std::vec::Vec<u8> = (0..len).map(|i| (i * 7 + 3) as u8).collect();
        let mut seg = Segmenter::new(&data, mtu).unwrap();
        let mut r = Reassembler::<4096>::new();
        let mut out = [0u8; FD_MTU];
        let mut frames = 0;
        let mut got = None;
        while let Some(n) = seg.next_frame(&mut out) {
            frames += 1;
            assert!(n <= mtu);
            if let Some(res) = r.push(&out[..n]) {
                got = Some(res.unwrap().to_vec());
            }
        }
        assert_eq!(frames, frame_count(len, mtu));
        assert_eq!(got.unwrap(), data);
    }

    extern crate std;

    #[test]
    #[allow(clippy::unwrap_used, clippy::indexing_slicing)]
    fn segments_roundtrip() {
        for len in [6, 7, 8, 9, 10, 13, 61, 62, 200, 1000, 2118, 4000] {
            roundtrip(len, CLASSIC_MTU);
            roundtrip(len, FD_MTU);
        }
    }

    #[test]
    fn ids_order() {
        assert!(Class::Urgent.id(15) < Class::Reply.id(0));
        assert!(Class::Control.id(15) < Class::Bulk.id(0));
        assert_eq!(Class::of_id(Class::Bulk.id(3)), Some((Class::Bulk, 3)));
        assert_eq!(Class::of_id(0x7FF), None);
    }
}
