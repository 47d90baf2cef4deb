//! Talking to the firmware over a [`Transport`]: requests with retries, and the
//! table upload with windowed acknowledgements.
//!
//! Upload: `Begin` (acknowledged before anything else is sent), then the chunks
//! with up to `window` unacknowledged at a time, each retransmitted (same
//! sequence number: the firmware's handling is idempotent) when its answer is
//! later than `timeout`, at most `max_retries` times; then `Commit`. A refusal
//! ends the upload at once with the firmware's reason. Whatever happens, the
//! firmware's running table is unchanged unless the commit was acknowledged.

use std::collections::BTreeMap;
use std::fmt;
use std::time::Duration;

use strider_shared::can::Class;
use strider_shared::envelope::{seal, unseal};
use strider_shared::gait::{samples_crc, Sample, TableHeader};
use strider_shared::msg::{DevMsg, HostMsg, Identity, Reason, Status, TableId};
use strider_shared::{MAX_CHUNK_SAMPLES, MAX_ENVELOPE};

use super::{Transport, TransportError};

/// How to upload.
#[derive(Debug, Clone, Copy)]
pub struct UploadOptions {
    /// Chunks in flight without an acknowledgement.
    pub window: usize,
    /// Time to wait for an answer before retransmitting.
    pub timeout: Duration,
    /// Retransmissions of one message before giving up.
    pub max_retries: u32,
    /// Samples per chunk (1..=[`MAX_CHUNK_SAMPLES`]).
    pub chunk_samples: usize,
    /// Upload id; `None`: a random one.
    pub upload_id: Option<u16>,
    /// Send a heartbeat when nothing was sent for this long while waiting, so
    /// the firmware's watchdog (and its upload) stays alive through backoffs.
    pub keepalive: Duration,
}

impl Default for UploadOptions {
    fn default() -> Self {
        UploadOptions { window: 4, timeout: Duration::from_millis(200), max_retries: 10, chunk_samples: MAX_CHUNK_SAMPLES, upload_id: None, keepalive: Duration::from_millis(50) }
    }
}

/// What an upload did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UploadReport {
    /// The table's id on the firmware.
    pub id: TableId,
    /// Samples uploaded.
    pub samples: usize,
    /// Bytes of table data: postcard of the header and of every sample.
    pub table_bytes: usize,
    /// Messages sent (retransmissions included).
    pub messages: u64,
    /// Bytes put on the wire by the host.
    pub bytes: u64,
    /// Frames put on the wire by the host.
    pub frames: u64,
    /// Retransmitted messages.
    pub retransmissions: u64,
    /// From `Begin` to the commit's acknowledgement, on the transport's clock.
    pub elapsed: Duration,
}

impl UploadReport {
    /// Table bytes per second.
    pub fn throughput(&self) -> f64 {
        self.table_bytes as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// Which step of a conversation failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The upload's `Begin`.
    Begin,
    /// The chunk starting at this sample.
    Chunk(u16),
    /// The `Commit`.
    Commit,
    /// Another request.
    Request(&'static str),
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Stage::Begin => write!(f, "the upload's header (Begin)"),
            Stage::Chunk(first) => write!(f, "the chunk at sample {first}"),
            Stage::Commit => write!(f, "the commit"),
            Stage::Request(what) => write!(f, "{what}"),
        }
    }
}

fn at(sample: &Option<u16>, joint: &Option<u8>) -> String {
    match (sample, joint) {
        (Some(s), Some(j)) => format!(" at sample {s}, joint {j}"),
        (Some(s), None) => format!(" at sample {s}"),
        (None, Some(j)) => format!(" at joint {j}"),
        (None, None) => String::new(),
    }
}

/// Why a conversation with the firmware failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UploadError {
    /// The transport failed.
    #[error("transport: {0}")]
    Transport(#[from] TransportError),
    /// The firmware refused a message.
    #[error("the firmware refused {stage}: {reason:?}{}; its running table is unchanged", at(.sample, .joint))]
    Refused {
        /// What was refused.
        stage: Stage,
        /// The firmware's reason code.
        reason: Reason,
        /// The sample at fault.
        sample: Option<u16>,
        /// The joint at fault.
        joint: Option<u8>,
    },
    /// No answer within the retries.
    #[error("no answer to {stage} after {retries} retransmissions: link lost; the firmware's running table is unchanged")]
    NoAnswer {
        /// What went unanswered.
        stage: Stage,
        /// Retransmissions made.
        retries: u32,
    },
    /// The firmware cannot take the table (found before uploading).
    #[error("the firmware cannot take this table: {0}")]
    Incompatible(String),
    /// An answer of the wrong kind.
    #[error("unexpected answer to {stage}: {got}")]
    Unexpected {
        /// The request.
        stage: Stage,
        /// What came.
        got: String,
    },
}

struct Outstanding {
    stage: Stage,
    class: Class,
    envelope: Vec<u8>,
    sent_at: Duration,
    deadline: Duration,
    retries: u32,
    busy: u32,
    samples: usize,
}

/// Times a `Busy` refusal is asked again before giving up (about 5 s in all).
const BUSY_RETRIES: u32 = 12;

/// Retransmission timer (Jacobson/Karels, RFC 6298): a smoothed round-trip time
/// and its variation, measured on answers to messages sent once (Karn's rule).
/// The timeout is `srtt + 4 rttvar`, never below the configured one, doubled
/// for each retransmission of the same message (at most 4x).
#[derive(Debug, Clone, Copy)]
struct Rto {
    min: Duration,
    srtt: Option<Duration>,
    rttvar: Duration,
}

impl Rto {
    fn new(min: Duration) -> Self {
        Rto { min, srtt: None, rttvar: Duration::ZERO }
    }
    fn sample(&mut self, rtt: Duration) {
        match self.srtt {
            None => {
                self.srtt = Some(rtt);
                self.rttvar = rtt / 2;
            }
            Some(s) => {
                let diff = s.abs_diff(rtt);
                self.rttvar = (self.rttvar * 3 + diff) / 4;
                self.srtt = Some((s * 7 + rtt) / 8);
            }
        }
    }
    fn timeout(&self, retries: u32) -> Duration {
        let base = self.srtt.map_or(self.min, |s| (s + self.rttvar * 4).max(self.min));
        base * (1u32 << retries.min(2))
    }
}

/// A conversation with the firmware: sequence numbers and retransmission counts.
pub struct Session<'a, T: Transport + ?Sized> {
    t: &'a mut T,
    seq: u16,
    retransmissions: u64,
    bad_crc: u64,
    rto: Option<Rto>,
    /// Telemetry received while waiting for answers (latest last; bounded).
    pub telemetry: Vec<strider_shared::msg::Telemetry>,
}

impl<'a, T: Transport + ?Sized> Session<'a, T> {
    /// A session on `t`, with sequence numbers from a random start.
    pub fn new(t: &'a mut T) -> Self {
        Self::with_first_seq(t, rand::random())
    }

    /// A session on `t` whose first sequence number is `seq`: reproducible
    /// runs (the emulator). A message's encoded length depends on its
    /// sequence number and upload id (postcard varints), and with it the time
    /// the message takes on a simulated line.
    pub fn with_first_seq(t: &'a mut T, seq: u16) -> Self {
        Session { t, seq, retransmissions: 0, bad_crc: 0, rto: None, telemetry: Vec::new() }
    }

    /// The transport.
    pub fn transport(&mut self) -> &mut T {
        self.t
    }

    /// Retransmissions so far.
    pub fn retransmissions(&self) -> u64 {
        self.retransmissions
    }

    /// Answers dropped for a bad CRC so far.
    pub fn bad_crc(&self) -> u64 {
        self.bad_crc
    }

    fn seal(&mut self, msg: &HostMsg) -> Result<(u16, Vec<u8>), TransportError> {
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        let mut buf = vec![0u8; MAX_ENVELOPE];
        let n = seal(seq, msg, &mut buf).map_err(|_| TransportError::TooLong)?;
        buf.truncate(n);
        Ok((seq, buf))
    }

    /// Sends `msg` once and does not wait for an answer.
    pub fn send(&mut self, msg: &HostMsg) -> Result<u16, TransportError> {
        let (seq, env) = self.seal(msg)?;
        self.t.send(Class::of_host(msg), &env)?;
        Ok(seq)
    }

    fn receive(&mut self, timeout: Duration) -> Result<Option<DevMsg>, TransportError> {
        let Some(env) = self.t.recv(timeout)? else { return Ok(None) };
        match unseal::<DevMsg>(&env) {
            Ok((_, DevMsg::Telemetry(tm))) => {
                if self.telemetry.len() >= 1024 {
                    self.telemetry.remove(0);
                }
                self.telemetry.push(tm);
                Ok(None)
            }
            Ok((_, m)) => Ok(Some(m)),
            Err(_) => {
                self.bad_crc += 1;
                Ok(None)
            }
        }
    }

    /// Sends `msgs` with at most `window` unanswered, retransmitting late ones.
    /// Calls `progress(samples)` for each acknowledged message carrying samples.
    /// Returns the answers in the order of `msgs`.
    fn windowed(
        &mut self,
        msgs: Vec<(Stage, usize, HostMsg)>,
        opts: &UploadOptions,
        progress: &mut dyn FnMut(usize),
    ) -> Result<Vec<DevMsg>, UploadError> {
        let mut rto = self.rto.unwrap_or(Rto::new(opts.timeout));
        rto.min = opts.timeout;
        let r = self.windowed_with(msgs, opts, progress, &mut rto);
        self.rto = Some(rto);
        r
    }

    fn windowed_with(
        &mut self,
        msgs: Vec<(Stage, usize, HostMsg)>,
        opts: &UploadOptions,
        progress: &mut dyn FnMut(usize),
        rto: &mut Rto,
    ) -> Result<Vec<DevMsg>, UploadError> {
        let mut answers: Vec<Option<DevMsg>> = vec![None; msgs.len()];
        let mut out: BTreeMap<u16, (usize, Outstanding)> = BTreeMap::new();
        let mut next = 0;
        let window = opts.window.max(1);
        let mut last_send = self.t.now();
        while next < msgs.len() || !out.is_empty() {
            while out.len() < window && next < msgs.len() {
                let Some((stage, samples, msg)) = msgs.get(next) else { break };
                let (seq, envelope) = self.seal(msg)?;
                let class = Class::of_host(msg);
                self.t.send(class, &envelope)?;
                let sent_at = self.t.now();
                last_send = sent_at;
                let deadline = sent_at + rto.timeout(0);
                out.insert(seq, (next, Outstanding { stage: *stage, class, envelope, sent_at, deadline, retries: 0, busy: 0, samples: *samples }));
                next += 1;
            }
            let earliest = out.values().map(|(_, o)| o.deadline).min().unwrap_or_default();
            let wait = earliest.min(last_send + opts.keepalive).saturating_sub(self.t.now());
            if let Some(m) = self.receive(wait)? {
                let Some(seq) = m.answers() else { continue };
                let Some((idx, o)) = out.remove(&seq) else { continue }; // late or duplicate answer
                match m {
                    DevMsg::Refuse { reason: Reason::Busy, .. } => {
                        // A committed table waits for its boundary (up to a gait period):
                        // ask again after 10, 20, 40 … 640 ms, for about 5 s in all.
                        let mut o = o;
                        o.busy += 1;
                        if o.busy > BUSY_RETRIES {
                            return Err(UploadError::Refused { stage: o.stage, reason: Reason::Busy, sample: None, joint: None });
                        }
                        o.deadline = self.t.now() + Duration::from_millis(10 << (o.busy - 1).min(6));
                        o.retries = o.retries.saturating_sub(1); // its resend below is not for a loss
                        out.insert(seq, (idx, o));
                        continue;
                    }
                    DevMsg::Refuse { reason, sample, joint, .. } => {
                        return Err(UploadError::Refused { stage: o.stage, reason, sample, joint });
                    }
                    m => {
                        if o.retries == 0 {
                            rto.sample(self.t.now().saturating_sub(o.sent_at));
                        }
                        progress(o.samples);
                        if let Some(slot) = answers.get_mut(idx) {
                            *slot = Some(m);
                        }
                    }
                }
                continue;
            }
            let now = self.t.now();
            if now >= last_send + opts.keepalive {
                let counter = self.seq.into();
                self.send(&HostMsg::Heartbeat { counter })?;
                last_send = now;
            }
            let late: Vec<u16> = out.iter().filter(|(_, (_, o))| o.deadline <= now).map(|(s, _)| *s).collect();
            for seq in late {
                if let Some((_, o)) = out.get_mut(&seq) {
                    if o.retries >= opts.max_retries {
                        return Err(UploadError::NoAnswer { stage: o.stage, retries: o.retries });
                    }
                    o.retries += 1;
                    self.retransmissions += 1;
                    self.t.send(o.class, &o.envelope)?;
                    last_send = self.t.now();
                    o.deadline = last_send + rto.timeout(o.retries);
                }
            }
        }
        Ok(answers.into_iter().flatten().collect())
    }

    /// Sends one request and waits for its answer (retransmitting as needed).
    pub fn request(&mut self, stage: Stage, msg: HostMsg, opts: &UploadOptions) -> Result<DevMsg, UploadError> {
        let mut v = self.windowed(vec![(stage, 0, msg)], opts, &mut |_| {})?;
        v.pop().ok_or(UploadError::NoAnswer { stage, retries: opts.max_retries })
    }

    /// The firmware's identity.
    pub fn identity(&mut self, opts: &UploadOptions) -> Result<Identity, UploadError> {
        let stage = Stage::Request("GetIdentity");
        match self.request(stage, HostMsg::GetIdentity, opts)? {
            DevMsg::Identity { identity, .. } => Ok(identity),
            m => Err(UploadError::Unexpected { stage, got: format!("{m:?}") }),
        }
    }

    /// The firmware's link status.
    pub fn status(&mut self, opts: &UploadOptions) -> Result<Status, UploadError> {
        let stage = Stage::Request("GetStatus");
        match self.request(stage, HostMsg::GetStatus, opts)? {
            DevMsg::Status { status, .. } => Ok(status),
            m => Err(UploadError::Unexpected { stage, got: format!("{m:?}") }),
        }
    }

    /// Uploads a table (header and samples, as `GaitTable::to_wire` gives them).
    /// `progress(done, total)` is called as samples are acknowledged.
    pub fn upload(
        &mut self,
        header: &TableHeader,
        samples: &[Sample],
        opts: &UploadOptions,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<UploadReport, UploadError> {
        let before = self.t.counters();
        let retrans_before = self.retransmissions;
        let start = self.t.now();
        let upload_id = opts.upload_id.unwrap_or_else(rand::random);
        let total = samples.len();
        let crc = samples_crc(samples.iter()).ok_or(UploadError::Incompatible("a sample does not encode".into()))?;
        if let Err(e) = self.upload_inner(upload_id, crc, header, samples, opts, progress) {
            // Best effort: tell the firmware to drop the partial upload.
            let _ = self.send(&HostMsg::Abort { upload_id });
            return Err(e);
        }
        let after = self.t.counters();
        let mut table_bytes = postcard::to_stdvec(header).map(|v| v.len()).unwrap_or(0);
        table_bytes += samples.iter().map(|s| postcard::to_stdvec(s).map(|v| v.len()).unwrap_or(0)).sum::<usize>();
        Ok(UploadReport {
            id: TableId { upload_id, crc },
            samples: total,
            table_bytes,
            messages: after.messages_sent - before.messages_sent,
            bytes: after.bytes_sent - before.bytes_sent,
            frames: after.frames_sent - before.frames_sent,
            retransmissions: self.retransmissions - retrans_before,
            elapsed: self.t.now() - start,
        })
    }

    fn upload_inner(
        &mut self,
        upload_id: u16,
        crc: u32,
        header: &TableHeader,
        samples: &[Sample],
        opts: &UploadOptions,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<(), UploadError> {
        let total = samples.len();
        progress(0, total);
        self.request(Stage::Begin, HostMsg::Begin { upload_id, header: header.clone() }, opts)?;
        let per = opts.chunk_samples.clamp(1, MAX_CHUNK_SAMPLES);
        let mut msgs = Vec::new();
        for (k, c) in samples.chunks(per).enumerate() {
            let first = (k * per) as u16;
            let v = heapless::Vec::from_slice(c).map_err(|_| UploadError::Incompatible("chunk too big".into()))?;
            msgs.push((Stage::Chunk(first), c.len(), HostMsg::Chunk { upload_id, first, samples: v }));
        }
        let mut done = 0;
        self.windowed(msgs, opts, &mut |n| {
            done += n;
            progress(done, total);
        })?;
        let sample_count = u16::try_from(total).unwrap_or(u16::MAX);
        self.request(Stage::Commit, HostMsg::Commit { upload_id, sample_count, crc }, opts)?;
        Ok(())
    }

    /// Reads the active table back: its id, header and samples.
    pub fn read_table(&mut self, opts: &UploadOptions) -> Result<(TableId, TableHeader, Vec<Sample>), UploadError> {
        let stage = Stage::Request("ReadHeader");
        let (id, header) = match self.request(stage, HostMsg::ReadHeader, opts)? {
            DevMsg::Header { id, header, .. } => (id, header),
            m => return Err(UploadError::Unexpected { stage, got: format!("{m:?}") }),
        };
        let n = usize::from(header.sample_count);
        let msgs: Vec<_> = (0..n)
            .step_by(MAX_CHUNK_SAMPLES)
            .map(|first| {
                let count = (n - first).min(MAX_CHUNK_SAMPLES) as u8;
                (Stage::Request("ReadSamples"), 0, HostMsg::ReadSamples { first: first as u16, count })
            })
            .collect();
        let mut samples = Vec::with_capacity(n);
        for m in self.windowed(msgs, opts, &mut |_| {})? {
            match m {
                DevMsg::Samples { samples: s, .. } => samples.extend(s),
                m => return Err(UploadError::Unexpected { stage: Stage::Request("ReadSamples"), got: format!("{m:?}") }),
            }
        }
        Ok((id, header, samples))
    }
}

/// Checks, before uploading, that the firmware can take the table.
pub fn check_compatible(id: &Identity, header: &TableHeader, samples: usize) -> Result<(), UploadError> {
    let mut why = Vec::new();
    if id.schema_hash != header.schema_hash {
        why.push(format!("schema hash {:#010x} (firmware) vs {:#010x} (table)", id.schema_hash, header.schema_hash));
    }
    if id.model_hash != header.model_hash {
        why.push(format!("model hash {:#010x} (firmware) vs {:#010x} (table)", id.model_hash, header.model_hash));
    }
    if id.joint_count != header.joint_count {
        why.push(format!("{} joints (firmware) vs {} (table)", id.joint_count, header.joint_count));
    }
    if samples > usize::from(id.max_samples) {
        why.push(format!("{samples} samples, the firmware holds {}", id.max_samples));
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(UploadError::Incompatible(why.join("; ")))
    }
}
