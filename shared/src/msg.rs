//! The messages: host to firmware ([`HostMsg`]) and firmware to host ([`DevMsg`]).
//!
//! Variant order is the wire tag (postcard writes the variant index as a varint):
//! append new variants at the end, never reorder. The golden-byte tests in
//! `tests/golden.rs` fail if an encoding changes.

use heapless::Vec;
use serde::{Deserialize, Serialize};

use crate::gait::{Sample, TableHeader};
use crate::{MAX_CHUNK_SAMPLES, MAX_JOINTS};

/// A message from the host to the firmware.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
// No heap on the firmware: a message is as big as its largest variant, on purpose.
#[allow(clippy::large_enum_variant)]
pub enum HostMsg {
    /// Ask for [`DevMsg::Identity`].
    GetIdentity,
    /// Start an upload: the receiving buffer is cleared and the header checked.
    Begin {
        /// Chosen by the host, different for each upload; every chunk carries it.
        upload_id: u16,
        /// The table's header.
        header: TableHeader,
    },
    /// Samples `first..first + samples.len()` of the upload `upload_id`.
    Chunk {
        /// The upload this chunk belongs to.
        upload_id: u16,
        /// Index of the first sample in the chunk.
        first: u16,
        /// The samples.
        samples: Vec<Sample, MAX_CHUNK_SAMPLES>,
    },
    /// End of the upload: check it whole and make it pending for activation.
    Commit {
        /// The upload.
        upload_id: u16,
        /// Samples the host sent (must equal the header's count).
        sample_count: u16,
        /// [`crate::gait::samples_crc`] of all samples.
        crc: u32,
    },
    /// Drop the upload in progress (the running table is untouched).
    Abort {
        /// The upload.
        upload_id: u16,
    },
    /// Start tracking the active table.
    Start,
    /// Stop: hold nothing, torques to zero after a controlled ramp (firmware's choice).
    Stop,
    /// Hold the current posture.
    Hold,
    /// Damping mode: pure joint damping, the safe state.
    Damp,
    /// Set the controller's default gains (per joint).
    SetGains {
        /// Proportional gains.
        kp: Vec<f32, MAX_JOINTS>,
        /// Derivative gains.
        kd: Vec<f32, MAX_JOINTS>,
    },
    /// Keep the link alive.
    Heartbeat {
        /// Free-running counter of the host.
        counter: u32,
    },
    /// Ask for the active table's header ([`DevMsg::Header`]).
    ReadHeader,
    /// Ask for samples of the active table ([`DevMsg::Samples`]).
    ReadSamples {
        /// First sample.
        first: u16,
        /// How many (at most [`MAX_CHUNK_SAMPLES`]).
        count: u8,
    },
    /// Ask for [`DevMsg::Status`].
    GetStatus,
    /// Set the drives' armature (protocol v3): per actuated joint, in the
    /// table's joint order, the rotor inertia the joint sees through its
    /// gear, `J_rotor·N²` (kg·m², or kg for a prismatic joint), finite and
    /// in `[0, MAX_ARMATURE]`. It adds to the diagonal of the mass matrix
    /// of the controller's model (computed torque, the Hold's torques). The
    /// controller takes it in any mode but Track (while tracking it is
    /// dropped and counted as a refused command).
    SetArmature {
        /// Armature per joint, `joint_count` entries.
        armature: Vec<f32, MAX_JOINTS>,
    },
    /// Set the torque law (protocol v3). The controller takes it in any mode
    /// but Track (while tracking it is dropped and counted as a refused
    /// command).
    SetLaw {
        /// The law.
        law: ControlLaw,
    },
}

/// The torque law of [`HostMsg::SetLaw`] (protocol v3; the tag is the wire code).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControlLaw {
    /// Decentralized PD with the table's feed-forward torques (the paper's Fig. 5).
    PdFeedForward,
    /// Centralized computed torque with the model (Fig. 6).
    ComputedTorque,
}

/// The largest armature [`HostMsg::SetArmature`] takes, kg·m²: far above any
/// legged robot's drive (a 1e-4 kg·m² rotor through a 100:1 gear is 1 kg·m²),
/// so that a corrupted or mistyped value is refused, not applied.
pub const MAX_ARMATURE: f32 = 10.0;

/// Why the firmware refused a message. The discriminant is the wire code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
#[repr(u8)]
pub enum Reason {
    /// The message did not decode.
    Malformed = 0,
    /// The table's format version is not this firmware's.
    FormatVersion = 1,
    /// The message schema hash differs from the firmware's.
    SchemaMismatch = 2,
    /// The table was made for another robot model.
    ModelMismatch = 3,
    /// Joint count differs from the robot's, or a sample's joint count from the header's.
    JointCount = 4,
    /// More joints, feet, samples or chunk samples than the firmware holds.
    OverCapacity = 5,
    /// A table with no samples.
    Empty = 6,
    /// A value is NaN or infinite.
    NotFinite = 7,
    /// Limits out of order, negative, or beyond the firmware's actuator limits.
    BadLimits = 8,
    /// A position outside `[q_min, q_max]`.
    JointLimit = 9,
    /// |qd| above `qd_max`.
    VelocityLimit = 10,
    /// |tau_ff| above `tau_max`.
    TorqueLimit = 11,
    /// Sample times not strictly increasing, or outside `[0, period]`.
    TimeNotMonotonic = 12,
    /// A contact flag for a foot the table does not have.
    BadContacts = 13,
    /// A negative gain.
    BadGains = 14,
    /// A chunk or commit without a matching `Begin`.
    NoUpload = 15,
    /// A commit before every sample arrived, or with another sample count.
    Incomplete = 16,
    /// The commit's CRC differs from the received samples'.
    CrcMismatch = 17,
    /// A committed table waits for its cycle boundary; try again shortly.
    Busy = 18,
    /// No active table (for `Start`, `ReadHeader`, `ReadSamples`).
    NoTable = 19,
    /// Not possible in the current mode.
    BadState = 20,
    /// An armature that is negative or above [`MAX_ARMATURE`] (protocol v3).
    BadArmature = 21,
}

/// What the controller is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Powered, no torque.
    Idle,
    /// Tracking the active table.
    Running,
    /// Holding a posture.
    Holding,
    /// Joint damping (the safe state).
    Damping,
    /// Stopped after a `Stop`.
    Stopped,
    /// No torque after a fault that damping cannot handle (sensors lost, an
    /// internal error); only `Stop` leaves it (protocol version 2).
    Fault,
}

/// The fault that put the controller where it is, if any.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fault {
    /// No fault.
    None,
    /// The link watchdog expired.
    LinkTimeout,
    /// A measured position left its limits.
    JointLimit,
    /// A commanded torque hit its limit for too long.
    TorqueLimit,
    /// The stability index left its bound.
    Unstable,
    /// A measured or computed value was not finite.
    NotFinite,
    /// Any other internal fault.
    Internal,
}

/// Why the controller changed mode (protocol version 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TransitionCause {
    /// The host's `Start`.
    Start,
    /// The host's `Hold`.
    Hold,
    /// The host's `Damp`.
    Damp,
    /// The host's `Stop`.
    Stop,
    /// The link's heartbeat watchdog expired.
    LinkTimeout,
    /// The torso tilted beyond the firmware's limit.
    Tilt,
    /// The stability index stayed below its bound.
    Unstable,
    /// A measured joint position beyond its limit.
    JointLimit,
    /// A measured value was NaN or infinite.
    NotFinite,
    /// A measured value was finite but impossible (overspeed, a base far away).
    OutOfRange,
    /// Measurements stayed bad in damping.
    SensorLost,
    /// The dynamics failed or gave non-finite torques from finite inputs.
    Internal,
    /// A non-repeating table reached its end.
    TableEnded,
}

/// One mode change of the controller, as telemetry reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Transition {
    /// Firmware time of the change, microseconds (wrapping as `Telemetry::t_us`).
    pub t_us: u32,
    /// Mode before.
    pub from: Mode,
    /// Mode after.
    pub to: Mode,
    /// Why.
    pub cause: TransitionCause,
}

/// One telemetry record (sent by the firmware at its telemetry rate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// Firmware time, microseconds (wraps after 71 minutes).
    pub t_us: u32,
    /// Mode.
    pub mode: Mode,
    /// Fault.
    pub fault: Fault,
    /// Measured positions.
    pub q: Vec<f32, MAX_JOINTS>,
    /// Measured velocities.
    pub qd: Vec<f32, MAX_JOINTS>,
    /// Measured (or commanded) torques.
    pub tau: Vec<f32, MAX_JOINTS>,
    /// Reference minus measured position, per joint.
    pub tracking_error: Vec<f32, MAX_JOINTS>,
    /// The online stability index (its definition is the controller's).
    pub stability_index: f32,
    /// Mode transitions since boot (wrapping). A host that sees this count
    /// grow by more than one between two records it received has missed
    /// that many transitions (records are replaced, latest wins).
    pub transitions: u32,
    /// The latest transition since boot, with its cause (`None` before the first).
    pub last_transition: Option<Transition>,
}

/// What the firmware is and can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Identity {
    /// Firmware version: major, minor, patch.
    pub firmware_version: [u8; 3],
    /// [`crate::PROTOCOL_VERSION`].
    pub protocol_version: u16,
    /// [`crate::FORMAT_VERSION`].
    pub format_version: u16,
    /// [`crate::schema::SCHEMA_HASH`].
    pub schema_hash: u32,
    /// Hash of the robot model the firmware was built for.
    pub model_hash: u32,
    /// Actuated joints of the robot.
    pub joint_count: u8,
    /// [`crate::MAX_JOINTS`].
    pub max_joints: u8,
    /// [`crate::MAX_FEET`].
    pub max_feet: u8,
    /// [`crate::MAX_SAMPLES`].
    pub max_samples: u16,
    /// [`crate::MAX_CHUNK_SAMPLES`].
    pub max_chunk_samples: u8,
    /// [`crate::MAX_BODY`].
    pub max_body: u16,
    /// Link watchdog, ms.
    pub watchdog_ms: u16,
}

/// Which table is meant: the upload it came from and its samples' CRC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TableId {
    /// Upload id of the `Begin`.
    pub upload_id: u16,
    /// [`crate::gait::samples_crc`].
    pub crc: u32,
}

/// The link's state (answer to `GetStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Status {
    /// The table the controller runs, if any.
    pub active: Option<TableId>,
    /// A committed table waiting for its cycle boundary.
    pub pending: Option<TableId>,
    /// The upload in progress, if any.
    pub receiving: Option<u16>,
    /// Samples received of that upload.
    pub received: u16,
}

/// A message from the firmware to the host.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)]
pub enum DevMsg {
    /// The message with sequence number `seq` was accepted.
    Ack {
        /// Sequence number of the accepted message.
        seq: u16,
    },
    /// The message with sequence number `seq` was refused.
    Refuse {
        /// Sequence number of the refused message.
        seq: u16,
        /// Why.
        reason: Reason,
        /// The sample at fault, if any.
        sample: Option<u16>,
        /// The joint at fault, if any.
        joint: Option<u8>,
    },
    /// Telemetry.
    Telemetry(Telemetry),
    /// Answer to `GetIdentity`.
    Identity {
        /// Sequence number of the request.
        seq: u16,
        /// The identity.
        identity: Identity,
    },
    /// Answer to `ReadHeader`.
    Header {
        /// Sequence number of the request.
        seq: u16,
        /// The active table.
        id: TableId,
        /// Its header.
        header: TableHeader,
    },
    /// Answer to `ReadSamples`.
    Samples {
        /// Sequence number of the request.
        seq: u16,
        /// Index of the first sample.
        first: u16,
        /// The samples.
        samples: Vec<Sample, MAX_CHUNK_SAMPLES>,
    },
    /// Answer to `GetStatus`.
    Status {
        /// Sequence number of the request.
        seq: u16,
        /// The status.
        status: Status,
    },
}

impl DevMsg {
    /// The request sequence number this message answers, if it is an answer.
    pub fn answers(&self) -> Option<u16> {
        match self {
            DevMsg::Ack { seq }
            | DevMsg::Refuse { seq, .. }
            | DevMsg::Identity { seq, .. }
            | DevMsg::Header { seq, .. }
            | DevMsg::Samples { seq, .. }
            | DevMsg::Status { seq, .. } => Some(*seq),
            DevMsg::Telemetry(_) => None,
        }
    }
}
