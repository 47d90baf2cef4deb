//! The firmware's end of the wire protocol.
//!
//! [`Link`] is transport-agnostic: it takes verified envelopes in
//! ([`Link::handle_envelope`]) and hands envelopes out ([`Link::poll_outgoing`]).
//! [`serial::SerialEnd`] and [`can::CanEnd`] do the framing for each transport.
//!
//! What the control loop calls, once per cycle, in this order:
//!
//! 1. [`Link::take_pending_at_boundary`] — activates a committed table (an index
//!    flip); then [`Link::active_table`] is the table to interpolate this cycle.
//! 2. [`Link::must_damp`] (or [`Link::health`]) — `true` when the heartbeat
//!    watchdog expired: go to damping.
//! 3. [`Link::take_command`] — start/stop/hold/damp/set-gains from the host.
//! 4. [`Link::send_telemetry`] — queue this cycle's telemetry (latest wins).
//!
//! Nothing here allocates or panics; every input, however malformed, ends in a
//! counter, a refusal or nothing.

pub mod can;
pub mod serial;
pub mod store;
pub mod upload;
pub mod watchdog;

use heapless::{Deque, Vec};
use strider_shared::envelope::{decode_body, open, seal};
use strider_shared::gait::{
    check_header, check_order, check_sample, samples_crc, Expect, GaitTable, JointLimits, Sample, TableError,
};
use strider_shared::msg::{ControlLaw, DevMsg, HostMsg, Identity, Reason, Status, Telemetry, TableId, MAX_ARMATURE};
use strider_shared::schema::SCHEMA_HASH;
use strider_shared::{can::Class, FORMAT_VERSION, MAX_BODY, MAX_CHUNK_SAMPLES, MAX_FEET, MAX_JOINTS, MAX_SAMPLES, PROTOCOL_VERSION};

pub use store::TableStore;
pub use upload::Upload;
pub use watchdog::{LinkHealth, Watchdog};

/// What the firmware knows of itself and its robot.
#[derive(Debug, Clone, Copy)]
pub struct LinkConfig {
    /// Hash of the robot model the firmware was built for.
    pub model_hash: u32,
    /// Actuated joints of the robot (at most [`MAX_JOINTS`]).
    pub joint_count: u8,
    /// The robot's actuator limits; a table's limits must lie within them.
    pub actuator_limits: [JointLimits; MAX_JOINTS],
    /// Heartbeat watchdog, microseconds.
    pub watchdog_us: u64,
    /// Firmware version: major, minor, patch.
    pub firmware_version: [u8; 3],
}

/// A command for the control loop, from the host.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Start tracking the active table.
    Start,
    /// Stop.
    Stop,
    /// Hold the posture.
    Hold,
    /// Damping.
    Damp,
    /// New default gains, one per joint.
    SetGains {
        /// Proportional gains.
        kp: Vec<f32, MAX_JOINTS>,
        /// Derivative gains.
        kd: Vec<f32, MAX_JOINTS>,
    },
    /// The drives' armature, one per joint (kg·m²), checked finite and in
    /// `[0, MAX_ARMATURE]`: see [`HostMsg::SetArmature`].
    SetArmature {
        /// Armature per joint.
        armature: Vec<f32, MAX_JOINTS>,
    },
    /// The torque law: see [`HostMsg::SetLaw`].
    SetLaw(ControlLaw),
}

/// Counters of what the link received.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Envelopes with a valid CRC.
    pub rx_ok: u32,
    /// Frames or envelopes dropped for framing, length or CRC errors.
    pub rx_bad_frame: u32,
    /// Envelopes whose body did not decode.
    pub rx_malformed: u32,
    /// Answers dropped because the outgoing queue was full.
    pub tx_dropped: u32,
    /// Tables activated.
    pub activations: u32,
}

/// An answer waiting to be sent; encoded only when the transport takes it.
#[derive(Debug, Clone, Copy)]
enum Reply {
    Ack(u16),
    Refuse(u16, TableError),
    Identity(u16),
    Header(u16),
    Samples { seq: u16, first: u16, count: u8 },
    Status(u16),
}

const REPLY_QUEUE: usize = 16;
const COMMAND_QUEUE: usize = 8;

/// The firmware's link end: table buffers, upload state, watchdog, queues.
#[derive(Debug)]
pub struct Link {
    config: LinkConfig,
    store: TableStore,
    upload: Option<Upload>,
    watchdog: Watchdog,
    replies: Deque<Reply, REPLY_QUEUE>,
    commands: Deque<Command, COMMAND_QUEUE>,
    telemetry: Option<Telemetry>,
    tx_seq: u16,
    stats: LinkStats,
}

impl Link {
    /// A link with no table; `const` so that it can live in a `static`.
    pub const fn new(config: LinkConfig) -> Self {
        Link {
            config,
            store: TableStore::new(),
            upload: None,
            watchdog: Watchdog::new(config.watchdog_us),
            replies: Deque::new(),
            commands: Deque::new(),
            telemetry: None,
            tx_seq: 0,
            stats: LinkStats { rx_ok: 0, rx_bad_frame: 0, rx_malformed: 0, tx_dropped: 0, activations: 0 },
        }
    }

    // ----- the control loop's side -----

    /// Call at every control-cycle boundary. Activates a committed table
    /// atomically (an index flip) and returns its id; `None`: nothing changed.
    pub fn take_pending_at_boundary(&mut self) -> Option<TableId> {
        let id = self.store.take_pending_at_boundary();
        if id.is_some() {
            self.stats.activations = self.stats.activations.wrapping_add(1);
        }
        id
    }

    /// The table to run, if any. Changes only in [`Link::take_pending_at_boundary`].
    pub fn active_table(&self) -> Option<&GaitTable> {
        self.store.active()
    }

    /// The active table's id.
    pub fn active_id(&self) -> Option<TableId> {
        self.store.active_id()
    }

    /// The watchdog's view at `now_us`. When it reports `Expired`, any upload in
    /// progress is dropped (the active table is untouched).
    pub fn health(&mut self, now_us: u64) -> LinkHealth {
        let h = self.watchdog.health(now_us);
        if h == LinkHealth::Expired {
            self.upload = None;
        }
        h
    }

    /// `true` when the heartbeat watchdog has expired: the control loop must damp.
    pub fn must_damp(&mut self, now_us: u64) -> bool {
        self.health(now_us) == LinkHealth::Expired
    }

    /// The next command from the host, in arrival order.
    pub fn take_command(&mut self) -> Option<Command> {
        self.commands.pop_front()
    }

    /// Queues telemetry to send; a record not yet sent is replaced (latest wins).
    pub fn send_telemetry(&mut self, t: Telemetry) {
        self.telemetry = Some(t);
    }

    /// The counters.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The link's status (what `GetStatus` answers).
    pub fn status(&self) -> Status {
        Status {
            active: self.store.active_id(),
            pending: self.store.pending_id(),
            receiving: self.upload.as_ref().map(|u| u.upload_id),
            received: self.upload.as_ref().map_or(0, |u| u.received_count),
        }
    }

    /// The identity this link reports.
    pub fn identity(&self) -> Identity {
        Identity {
            firmware_version: self.config.firmware_version,
            protocol_version: PROTOCOL_VERSION,
            format_version: FORMAT_VERSION,
            schema_hash: SCHEMA_HASH,
            model_hash: self.config.model_hash,
            joint_count: self.config.joint_count,
            max_joints: MAX_JOINTS as u8,
            max_feet: MAX_FEET as u8,
            max_samples: MAX_SAMPLES as u16,
            max_chunk_samples: MAX_CHUNK_SAMPLES as u8,
            max_body: MAX_BODY as u16,
            watchdog_ms: u16::try_from(self.config.watchdog_us / 1000).unwrap_or(u16::MAX),
        }
    }

    // ----- the transport's side -----

    /// A frame was dropped by the framing layer (bad COBS, CAN sequence, length).
    pub fn note_bad_frame(&mut self) {
        self.stats.rx_bad_frame = self.stats.rx_bad_frame.wrapping_add(1);
    }

    /// Handles one received envelope (CRC checked here) at time `now_us`.
    pub fn handle_envelope(&mut self, now_us: u64, envelope: &[u8]) {
        let Ok((seq, body)) = open(envelope) else {
            self.note_bad_frame();
            return;
        };
        self.stats.rx_ok = self.stats.rx_ok.wrapping_add(1);
        self.watchdog.feed(now_us);
        match decode_body::<HostMsg>(body) {
            Ok(msg) => self.handle(seq, msg),
            Err(_) => {
                self.stats.rx_malformed = self.stats.rx_malformed.wrapping_add(1);
                self.reply(Reply::Refuse(seq, TableError::table(Reason::Malformed)));
            }
        }
    }

    fn reply(&mut self, r: Reply) {
        if self.replies.push_back(r).is_err() {
            self.stats.tx_dropped = self.stats.tx_dropped.wrapping_add(1);
        }
    }

    fn ack_or_refuse(&mut self, seq: u16, r: Result<(), TableError>) {
        match r {
            Ok(()) => self.reply(Reply::Ack(seq)),
            Err(e) => self.reply(Reply::Refuse(seq, e)),
        }
    }

    fn command(&mut self, seq: u16, c: Command) {
        if self.commands.push_back(c).is_ok() {
            self.reply(Reply::Ack(seq));
        } else {
            self.reply(Reply::Refuse(seq, TableError::table(Reason::Busy)));
        }
    }

    fn expect(&self) -> Expect<'_> {
        let n = usize::from(self.config.joint_count).min(MAX_JOINTS);
        Expect {
            schema_hash: SCHEMA_HASH,
            model_hash: self.config.model_hash,
            joint_count: self.config.joint_count,
            actuator_limits: self.config.actuator_limits.get(..n).unwrap_or(&[]),
        }
    }

    fn handle(&mut self, seq: u16, msg: HostMsg) {
        match msg {
            HostMsg::GetIdentity => self.reply(Reply::Identity(seq)),
            HostMsg::GetStatus => self.reply(Reply::Status(seq)),
            HostMsg::Begin { upload_id, header } => {
                let r = self.begin(upload_id, header);
                self.ack_or_refuse(seq, r);
            }
            HostMsg::Chunk { upload_id, first, samples } => {
                let r = self.chunk(upload_id, first, &samples);
                self.ack_or_refuse(seq, r);
            }
            HostMsg::Commit { upload_id, sample_count, crc } => {
                let r = self.commit(upload_id, sample_count, crc);
                self.ack_or_refuse(seq, r);
            }
            HostMsg::Abort { upload_id } => {
                if self.upload.as_ref().is_some_and(|u| u.upload_id == upload_id) {
                    self.upload = None;
                }
                self.reply(Reply::Ack(seq));
            }
            HostMsg::Start => {
                if self.store.active().is_some() {
                    self.command(seq, Command::Start);
                } else {
                    self.reply(Reply::Refuse(seq, TableError::table(Reason::NoTable)));
                }
            }
            HostMsg::Stop => self.command(seq, Command::Stop),
            HostMsg::Hold => self.command(seq, Command::Hold),
            HostMsg::Damp => self.command(seq, Command::Damp),
            HostMsg::SetGains { kp, kd } => {
                let n = usize::from(self.config.joint_count);
                if kp.len() != n || kd.len() != n {
                    self.reply(Reply::Refuse(seq, TableError::table(Reason::JointCount)));
                } else if let Some(j) = kp.iter().chain(kd.iter()).position(|g| !g.is_finite() || *g < 0.0) {
                    let joint = u8::try_from(j % n.max(1)).ok();
                    self.reply(Reply::Refuse(seq, TableError { reason: Reason::BadGains, sample: None, joint }));
                } else {
                    self.command(seq, Command::SetGains { kp, kd });
                }
            }
            HostMsg::SetArmature { armature } => {
                if armature.len() != usize::from(self.config.joint_count) {
                    self.reply(Reply::Refuse(seq, TableError::table(Reason::JointCount)));
                } else if let Some(j) = armature.iter().position(|a| !a.is_finite()) {
                    self.reply(Reply::Refuse(seq, TableError { reason: Reason::NotFinite, sample: None, joint: u8::try_from(j).ok() }));
                } else if let Some(j) = armature.iter().position(|a| !(0.0..=MAX_ARMATURE).contains(a)) {
                    self.reply(Reply::Refuse(seq, TableError { reason: Reason::BadArmature, sample: None, joint: u8::try_from(j).ok() }));
                } else {
                    self.command(seq, Command::SetArmature { armature });
                }
            }
            HostMsg::SetLaw { law } => self.command(seq, Command::SetLaw(law)),
            HostMsg::Heartbeat { .. } => self.reply(Reply::Ack(seq)),
            HostMsg::ReadHeader => {
                if self.store.active().is_some() {
                    self.reply(Reply::Header(seq));
                } else {
                    self.reply(Reply::Refuse(seq, TableError::table(Reason::NoTable)));
                }
            }
            HostMsg::ReadSamples { first, count } => {
                let r = match self.store.active() {
                    None => Err(TableError::table(Reason::NoTable)),
                    Some(t) => {
                        let end = usize::from(first) + usize::from(count);
                        if usize::from(count) > MAX_CHUNK_SAMPLES || end > t.samples.len() {
                            Err(TableError::at(Reason::OverCapacity, first, None))
                        } else {
                            Ok(())
                        }
                    }
                };
                match r {
                    Ok(()) => self.reply(Reply::Samples { seq, first, count }),
                    Err(e) => self.reply(Reply::Refuse(seq, e)),
                }
            }
        }
    }

    fn begin(&mut self, upload_id: u16, header: strider_shared::gait::TableHeader) -> Result<(), TableError> {
        // A repeated Begin of the upload in progress must not lose its chunks.
        if let (Some(u), Some(spare)) = (&self.upload, self.store.spare()) {
            if u.upload_id == upload_id && spare.header == header {
                return Ok(());
            }
        }
        // A late repeat of the Begin of an upload already committed: nothing to do
        // (starting over would make its own retransmitted commit fail).
        let done = |id: Option<TableId>| id.is_some_and(|t| t.upload_id == upload_id);
        if self.upload.is_none() && (done(self.store.pending_id()) || done(self.store.active_id())) {
            return Ok(());
        }
        if self.store.is_pending() {
            return Err(TableError::table(Reason::Busy));
        }
        check_header(&header, &self.expect())?;
        let sample_count = header.sample_count;
        let spare = self.store.spare_mut().ok_or(TableError::table(Reason::Busy))?;
        spare.samples.clear();
        for _ in 0..sample_count {
            spare.samples.push(Sample::EMPTY).map_err(|_| TableError::table(Reason::OverCapacity))?;
        }
        spare.header = header;
        self.upload = Some(Upload::new(upload_id, sample_count));
        Ok(())
    }

    fn chunk(&mut self, upload_id: u16, first: u16, samples: &[Sample]) -> Result<(), TableError> {
        let Some(upload) = self.upload.as_mut().filter(|u| u.upload_id == upload_id) else {
            return Err(TableError::table(Reason::NoUpload));
        };
        let spare = self.store.spare_mut().ok_or(TableError::table(Reason::Busy))?;
        let count = u16::try_from(samples.len()).map_err(|_| TableError::table(Reason::OverCapacity))?;
        if first.checked_add(count).is_none_or(|end| end > upload.sample_count) {
            let e = TableError::at(Reason::OverCapacity, first, None);
            upload.failed.get_or_insert(e);
            return Err(e);
        }
        for (k, s) in samples.iter().enumerate() {
            let i = first.saturating_add(u16::try_from(k).unwrap_or(u16::MAX));
            if let Err(e) = check_sample(&spare.header, i, s) {
                upload.failed.get_or_insert(e);
                return Err(e);
            }
        }
        for (k, s) in samples.iter().enumerate() {
            let i = first.saturating_add(u16::try_from(k).unwrap_or(u16::MAX));
            if let Some(slot) = spare.samples.get_mut(usize::from(i)) {
                slot.clone_from(s);
                upload.mark(i);
            }
        }
        Ok(())
    }

    fn commit(&mut self, upload_id: u16, sample_count: u16, crc: u32) -> Result<(), TableError> {
        let done = TableId { upload_id, crc };
        if self.store.pending_id() == Some(done) || self.store.active_id() == Some(done) {
            return Ok(()); // a repeated commit of a table already committed
        }
        let Some(upload) = self.upload.as_ref().filter(|u| u.upload_id == upload_id) else {
            return Err(TableError::table(Reason::NoUpload));
        };
        if let Some(e) = upload.failed {
            return Err(e);
        }
        if sample_count != upload.sample_count {
            return Err(TableError::table(Reason::Incomplete));
        }
        if let Some(i) = upload.first_missing() {
            return Err(TableError::at(Reason::Incomplete, i, None));
        }
        let spare = self.store.spare().ok_or(TableError::table(Reason::Busy))?;
        check_order(spare.samples.iter())?;
        if samples_crc(spare.samples.iter()) != Some(crc) {
            return Err(TableError::table(Reason::CrcMismatch));
        }
        self.store.commit_spare(done);
        self.upload = None;
        Ok(())
    }

    /// Encodes the next outgoing message (answers first, then telemetry) into
    /// `out` as an envelope; returns its priority class and length.
    pub fn poll_outgoing(&mut self, out: &mut [u8]) -> Option<(Class, usize)> {
        let msg = if let Some(r) = self.replies.pop_front() {
            self.render(r)
        } else {
            DevMsg::Telemetry(self.telemetry.take()?)
        };
        let seq = self.tx_seq;
        self.tx_seq = self.tx_seq.wrapping_add(1);
        match seal(seq, &msg, out) {
            Ok(n) => Some((Class::of_dev(&msg), n)),
            Err(_) => {
                self.stats.tx_dropped = self.stats.tx_dropped.wrapping_add(1);
                None
            }
        }
    }

    fn render(&self, r: Reply) -> DevMsg {
        let refuse = |seq, e: TableError| DevMsg::Refuse { seq, reason: e.reason, sample: e.sample, joint: e.joint };
        match r {
            Reply::Ack(seq) => DevMsg::Ack { seq },
            Reply::Refuse(seq, e) => refuse(seq, e),
            Reply::Identity(seq) => DevMsg::Identity { seq, identity: self.identity() },
            Reply::Status(seq) => DevMsg::Status { seq, status: self.status() },
            Reply::Header(seq) => match (self.store.active(), self.store.active_id()) {
                (Some(t), Some(id)) => DevMsg::Header { seq, id, header: t.header.clone() },
                _ => refuse(seq, TableError::table(Reason::NoTable)),
            },
            Reply::Samples { seq, first, count } => {
                let Some(t) = self.store.active() else {
                    return refuse(seq, TableError::table(Reason::NoTable));
                };
                let start = usize::from(first);
                let end = start + usize::from(count);
                let mut samples = Vec::new();
                for s in t.samples.get(start..end).unwrap_or(&[]) {
                    if samples.push(s.clone()).is_err() {
                        break;
                    }
                }
                DevMsg::Samples { seq, first, samples }
            }
        }
    }
}

#[cfg(test)]
mod tests;
