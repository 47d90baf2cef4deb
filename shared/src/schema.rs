//! The message schema as canonical text, and its hash.
//!
//! `SCHEMA` restates every wire type in field order. Whoever changes a wire type
//! changes this text (and `PROTOCOL.md`); the golden test on [`SCHEMA_HASH`] and
//! the golden-byte tests then fail until they are updated on purpose. A table
//! whose header carries another schema hash is refused (`SchemaMismatch`).

/// Canonical text of the wire schema (protocol version 3).
pub const SCHEMA: &str = "strider-wire v3
envelope{seq:u16le,body:postcard,crc32:u32le}
Interpolation=enum{CubicHermite}
JointLimits{q_min:f32,q_max:f32,qd_max:f32,tau_max:f32}
TableHeader{format_version:u16,schema_hash:u32,model_hash:u32,joint_names_hash:u32,joint_count:u8,foot_count:u8,sample_count:u16,period:f32,repeats:bool,interpolation:Interpolation,limits:vec<JointLimits;12>}
Gains{kp:f32,kd:f32}
JointSample{q:f32,qd:f32,tau_ff:f32,gains:option<Gains>}
Sample{t:f32,contacts:u8,joints:vec<JointSample;12>}
HostMsg=enum{GetIdentity,Begin{upload_id:u16,header:TableHeader},Chunk{upload_id:u16,first:u16,samples:vec<Sample;8>},Commit{upload_id:u16,sample_count:u16,crc:u32},Abort{upload_id:u16},Start,Stop,Hold,Damp,SetGains{kp:vec<f32;12>,kd:vec<f32;12>},Heartbeat{counter:u32},ReadHeader,ReadSamples{first:u16,count:u8},GetStatus,SetArmature{armature:vec<f32;12>},SetLaw{law:ControlLaw}}
ControlLaw=enum{PdFeedForward,ComputedTorque}
Reason=enum{Malformed,FormatVersion,SchemaMismatch,ModelMismatch,JointCount,OverCapacity,Empty,NotFinite,BadLimits,JointLimit,VelocityLimit,TorqueLimit,TimeNotMonotonic,BadContacts,BadGains,NoUpload,Incomplete,CrcMismatch,Busy,NoTable,BadState,BadArmature}
Mode=enum{Idle,Running,Holding,Damping,Stopped,Fault}
Fault=enum{None,LinkTimeout,JointLimit,TorqueLimit,Unstable,NotFinite,Internal}
TransitionCause=enum{Start,Hold,Damp,Stop,LinkTimeout,Tilt,Unstable,JointLimit,NotFinite,OutOfRange,SensorLost,Internal,TableEnded}
Transition{t_us:u32,from:Mode,to:Mode,cause:TransitionCause}
Telemetry{t_us:u32,mode:Mode,fault:Fault,q:vec<f32;12>,qd:vec<f32;12>,tau:vec<f32;12>,tracking_error:vec<f32;12>,stability_index:f32,transitions:u32,last_transition:option<Transition>}
Identity{firmware_version:[u8;3],protocol_version:u16,format_version:u16,schema_hash:u32,model_hash:u32,joint_count:u8,max_joints:u8,max_feet:u8,max_samples:u16,max_chunk_samples:u8,max_body:u16,watchdog_ms:u16}
TableId{upload_id:u16,crc:u32}
Status{active:option<TableId>,pending:option<TableId>,receiving:option<u16>,received:u16}
DevMsg=enum{Ack{seq:u16},Refuse{seq:u16,reason:Reason,sample:option<u16>,joint:option<u8>},Telemetry(Telemetry),Identity{seq:u16,identity:Identity},Header{seq:u16,id:TableId,header:TableHeader},Samples{seq:u16,first:u16,samples:vec<Sample;8>},Status{seq:u16,status:Status}}
serial=cobs(envelope)+0x00
can=segments{first:[0x80|idx7,len:u16le,data..],next:[idx7,data..]}
";

/// FNV-1a 32 of [`SCHEMA`].
pub const SCHEMA_HASH: u32 = crate::hash::fnv1a32(SCHEMA.as_bytes());
