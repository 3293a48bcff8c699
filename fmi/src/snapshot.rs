//! The byte format of serialised FMU states (`fmi2SerializeFMUstate`).
//!
//! All integers little-endian, strings as `u32` length + UTF-8 bytes:
//!
//! | field | type |
//! |---|---|
//! | magic | 8 bytes `FMI2RSST` |
//! | layer format version | `u32` ([`LAYER_VERSION`]) |
//! | model identifier | string |
//! | GUID | string |
//! | model state version | `u32` (`CoSimModel::STATE_VERSION`) |
//! | payload length | `u64` |
//! | checksum | `u64`, FNV-1a 64 of every byte before it and of the payload |
//! | payload | layer fields, then the model's `serialize` bytes |
//!
//! Layer fields: state code `u8`, time `f64`, start time `f64`, stop time
//! (`bool` defined + `f64`), tolerance (`bool` + `f64`), terminated `bool`,
//! last successful time `f64`.
//!
//! Decoding checks, in this order, and refuses with a message: magic, layer
//! version, truncation of the header, payload length (truncated or
//! trailing bytes), checksum (corruption), model identifier and GUID
//! (bytes of another FMU), model state version, then the payload itself.

#![warn(missing_docs)]

use crate::instance::{Core, Snapshot, State};
use crate::model::CoSimModel;
use crate::serial::{Reader, SerialError, Writer};

/// Magic bytes opening every serialised state.
pub const MAGIC: [u8; 8] = *b"FMI2RSST";
/// Version of this layer's format; bump when the header or layer fields change.
pub const LAYER_VERSION: u32 = 1;

/// FNV-1a, 64 bit.
pub fn fnv1a64(chunks: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for c in chunks {
        for &b in *c {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

fn write_core(w: &mut Writer, c: &Core) {
    w.u8(c.state.code());
    w.f64(c.time);
    w.f64(c.start_time);
    w.bool(c.stop_time.is_some());
    w.f64(c.stop_time.unwrap_or(0.0));
    w.bool(c.tolerance.is_some());
    w.f64(c.tolerance.unwrap_or(0.0));
    w.bool(c.terminated);
    w.f64(c.last_successful_time);
}

fn read_core(r: &mut Reader<'_>) -> Result<Core, SerialError> {
    let code = r.u8()?;
    let state = State::from_code(code).ok_or_else(|| SerialError::Invalid(format!("state code {code}")))?;
    if state == State::Fatal {
        return Err(SerialError::Invalid("a state saved in Fatal cannot be restored".into()));
    }
    let time = r.f64()?;
    let start_time = r.f64()?;
    let stop_defined = r.bool()?;
    let stop = r.f64()?;
    let tol_defined = r.bool()?;
    let tol = r.f64()?;
    let terminated = r.bool()?;
    let last_successful_time = r.f64()?;
    if ![time, start_time, stop, tol, last_successful_time].iter().all(|x| x.is_finite()) {
        return Err(SerialError::Invalid("non-finite time".into()));
    }
    Ok(Core {
        state,
        time,
        start_time,
        stop_time: stop_defined.then_some(stop),
        tolerance: tol_defined.then_some(tol),
        terminated,
        last_successful_time,
    })
}

/// Serialises a snapshot.
pub fn encode<M: CoSimModel>(s: &Snapshot<M>) -> Vec<u8> {
    let info = M::info();
    let mut payload = Writer::new();
    write_core(&mut payload, &s.core);
    s.model.serialize(&mut payload);
    let payload = payload.into_bytes();
    let mut head = Writer::new();
    head.raw(&MAGIC);
    head.u32(LAYER_VERSION);
    head.str(info.model_identifier);
    head.str(info.guid);
    head.u32(M::STATE_VERSION);
    head.u64(payload.len() as u64);
    let sum = fnv1a64(&[head.bytes(), &payload]);
    head.u64(sum);
    head.raw(&payload);
    head.into_bytes()
}

fn truncated(e: SerialError) -> String {
    format!("serialized FMU state is truncated or malformed in its header ({e})")
}

/// Deserialises bytes of [`encode`], refusing anything else with a message.
pub fn decode<M: CoSimModel>(bytes: &[u8]) -> Result<Snapshot<M>, String> {
    let info = M::info();
    let mut r = Reader::new(bytes);
    let magic = r.raw(MAGIC.len()).map_err(|_| format!("{} bytes are too short to be a serialized FMU state", bytes.len()))?;
    if magic != MAGIC {
        return Err("these bytes are not a serialized FMU state of this FMI layer (bad magic)".into());
    }
    let version = r.u32().map_err(truncated)?;
    if version != LAYER_VERSION {
        return Err(format!("serialized FMU state has layer format version {version}; this FMU reads version {LAYER_VERSION}"));
    }
    let id = r.str().map_err(truncated)?;
    let guid = r.str().map_err(truncated)?;
    let state_version = r.u32().map_err(truncated)?;
    let payload_len = r.u64().map_err(truncated)?;
    let head_len = bytes.len() - r.remaining();
    let sum = r.u64().map_err(truncated)?;
    let rest = r.remaining() as u64;
    if rest < payload_len {
        return Err(format!("serialized FMU state is truncated: the payload has {rest} of {payload_len} bytes"));
    }
    if rest > payload_len {
        return Err(format!("serialized FMU state has {} bytes after its payload", rest - payload_len));
    }
    let payload = r.raw(rest as usize).map_err(truncated)?;
    if fnv1a64(&[&bytes[..head_len], payload]) != sum {
        return Err("serialized FMU state is corrupted (checksum mismatch)".into());
    }
    if id != info.model_identifier || guid != info.guid {
        return Err(format!(
            "serialized FMU state belongs to another FMU ({id} {guid}); this is {} {}",
            info.model_identifier, info.guid
        ));
    }
    if state_version != M::STATE_VERSION {
        return Err(format!("serialized FMU state has model state version {state_version}; this FMU reads version {}", M::STATE_VERSION));
    }
    let mut p = Reader::new(payload);
    let core = read_core(&mut p).map_err(|e| format!("serialized FMU state: layer fields: {e}"))?;
    let model = M::deserialize(&mut p).map_err(|e| format!("serialized FMU state: model payload: {e}"))?;
    p.finish().map_err(|e| format!("serialized FMU state: model payload: {e}"))?;
    Ok(Snapshot { model, core })
}
