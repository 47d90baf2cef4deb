#![no_std]
#![doc = "Strider's wire contract: the types both the firmware and the host speak."]
#![doc = ""]
#![doc = "See `PROTOCOL.md` beside this crate for the byte-by-byte description."]
#![warn(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic))]

#[cfg(feature = "std")]
extern crate std;

pub mod can;
pub mod crc;
pub mod envelope;
pub mod gait;
pub mod hash;
pub mod msg;
pub mod schema;
pub mod serial;

/// Most actuated joints a gait table (and the firmware) can hold.
/// The quadruped has 12; a bigger robot changes this constant.
pub const MAX_JOINTS: usize = 12;
/// Most feet whose contact flags a sample carries (one bit each in a `u8`).
pub const MAX_FEET: usize = 4;
/// Samples the firmware's table buffer holds (12 joints x 200 samples fit).
pub const MAX_SAMPLES: usize = 256;
/// Most samples one `Chunk` (or `Samples`) message carries.
pub const MAX_CHUNK_SAMPLES: usize = 8;
/// Most bytes of one postcard-encoded message body (a full chunk with gains fits).
pub const MAX_BODY: usize = 2112;
/// Bytes an envelope adds to a body: sequence number (2) and CRC-32 (4).
pub const ENVELOPE_OVERHEAD: usize = 6;
/// Most bytes of one envelope (sequence number, body, CRC).
pub const MAX_ENVELOPE: usize = MAX_BODY + ENVELOPE_OVERHEAD;
/// Version of the gait-table format (`TableHeader::format_version`).
pub const FORMAT_VERSION: u16 = 1;
/// Version of the wire protocol, reported in `Identity`.
pub const PROTOCOL_VERSION: u16 = 3;
