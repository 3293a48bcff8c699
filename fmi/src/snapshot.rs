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
use crate::serial::{Field, Reader, SerialError, Writer};
use crate::serial_record;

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

impl Field for State {
    /// The state's [`State::code`]; `Fatal` is refused on reading (it cannot be restored).
    fn write(&self, w: &mut Writer) {
        w.u8(self.code());
    }
    fn read(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        let code = r.u8()?;
        match State::from_code(code) {
            None => Err(SerialError::Invalid(format!("state code {code}"))),
            Some(State::Fatal) => Err(SerialError::Invalid("a state saved in Fatal cannot be restored".into())),
            Some(state) => Ok(state),
        }
    }
}

serial_record! {
    /// The layer fields of the payload, in the order of the bytes: [`Core`] with each optional
    /// time as a flag and a value (0 when undefined).
    #[derive(Debug, Clone, PartialEq)]
    struct CoreRecord {
        state: State,
        time: f64,
        start_time: f64,
        stop_time_defined: bool,
        stop_time: f64,
        tolerance_defined: bool,
        tolerance: f64,
        terminated: bool,
        last_successful_time: f64,
    }
    check = CoreRecord::check;
}

impl CoreRecord {
    /// Every time is finite (an undefined one too).
    fn check(&self) -> Result<(), SerialError> {
        let times = [self.time, self.start_time, self.stop_time, self.tolerance, self.last_successful_time];
        if !times.iter().all(|x| x.is_finite()) {
            return Err(SerialError::Invalid("non-finite time".into()));
        }
        Ok(())
    }
}

impl From<&Core> for CoreRecord {
    fn from(c: &Core) -> Self {
        let Core { state, time, start_time, stop_time, tolerance, terminated, last_successful_time } = *c;
        CoreRecord {
            state,
            time,
            start_time,
            stop_time_defined: stop_time.is_some(),
            stop_time: stop_time.unwrap_or(0.0),
            tolerance_defined: tolerance.is_some(),
            tolerance: tolerance.unwrap_or(0.0),
            terminated,
            last_successful_time,
        }
    }
}

impl From<CoreRecord> for Core {
    fn from(r: CoreRecord) -> Self {
        let CoreRecord {
            state,
            time,
            start_time,
            stop_time_defined,
            stop_time,
            tolerance_defined,
            tolerance,
            terminated,
            last_successful_time,
        } = r;
        Core {
            state,
            time,
            start_time,
            stop_time: stop_time_defined.then_some(stop_time),
            tolerance: tolerance_defined.then_some(tolerance),
            terminated,
            last_successful_time,
        }
    }
}

/// Serialises a snapshot.
pub fn encode<M: CoSimModel>(s: &Snapshot<M>) -> Vec<u8> {
    let info = M::info();
    let mut payload = Writer::new();
    CoreRecord::from(&s.core).write(&mut payload);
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
    let magic =
        r.raw(MAGIC.len()).map_err(|_| format!("{} bytes are too short to be a serialized FMU state", bytes.len()))?;
    if magic != MAGIC {
        return Err("these bytes are not a serialized FMU state of this FMI layer (bad magic)".into());
    }
    let version = r.u32().map_err(truncated)?;
    if version != LAYER_VERSION {
        return Err(format!(
            "serialized FMU state has layer format version {version}; this FMU reads version {LAYER_VERSION}"
        ));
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
        return Err(format!(
            "serialized FMU state has model state version {state_version}; this FMU reads version {}",
            M::STATE_VERSION
        ));
    }
    let mut p = Reader::new(payload);
    let core =
        CoreRecord::read(&mut p).map(Core::from).map_err(|e| format!("serialized FMU state: layer fields: {e}"))?;
    let model = M::deserialize(&mut p).map_err(|e| format!("serialized FMU state: model payload: {e}"))?;
    p.finish().map_err(|e| format!("serialized FMU state: model payload: {e}"))?;
    Ok(Snapshot { model, core })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn changed() -> Core {
        Core {
            state: State::StepFailed,
            time: 1.5,
            start_time: 0.25,
            stop_time: Some(4.0),
            tolerance: Some(1e-7),
            terminated: true,
            last_successful_time: 1.25,
        }
    }

    #[test]
    fn layer_fields_round_trip_with_every_field_changed() {
        let c = changed();
        let (record, default) = (CoreRecord::from(&c), CoreRecord::from(&Core::default()));
        assert!(record.same_fields(&default).is_empty(), "unchanged: {:?}", record.same_fields(&default));
        let mut w = Writer::new();
        record.write(&mut w);
        let mut r = Reader::new(w.bytes());
        let back = Core::from(CoreRecord::read(&mut r).unwrap());
        r.finish().unwrap();
        assert_eq!(back, c);
        assert_eq!(Core::from(CoreRecord::from(&Core::default())), Core::default());
    }

    #[test]
    fn layer_fields_keep_their_byte_layout() {
        let c = changed();
        let mut w = Writer::new();
        CoreRecord::from(&c).write(&mut w);
        let mut by_hand = Writer::new();
        by_hand.u8(State::StepFailed.code());
        by_hand.f64(1.5);
        by_hand.f64(0.25);
        by_hand.bool(true);
        by_hand.f64(4.0);
        by_hand.bool(true);
        by_hand.f64(1e-7);
        by_hand.bool(true);
        by_hand.f64(1.25);
        assert_eq!(w.bytes(), by_hand.bytes());
        let b = w.into_bytes();
        for cut in 0..b.len() {
            assert!(CoreRecord::read(&mut Reader::new(&b[..cut])).is_err(), "truncated at {cut} was accepted");
        }
    }

    #[test]
    fn layer_fields_refuse_bad_codes_and_non_finite_times() {
        let bytes = |c: &Core, edit: &dyn Fn(&mut Vec<u8>)| {
            let mut w = Writer::new();
            CoreRecord::from(c).write(&mut w);
            let mut b = w.into_bytes();
            edit(&mut b);
            CoreRecord::read(&mut Reader::new(&b)).map(|_| ())
        };
        let c = changed();
        assert_eq!(bytes(&c, &|b| b[0] = 99), Err(SerialError::Invalid("state code 99".into())));
        assert_eq!(
            bytes(&c, &|b| b[0] = State::Fatal.code()),
            Err(SerialError::Invalid("a state saved in Fatal cannot be restored".into()))
        );
        let undefined_nan = Core { stop_time: None, ..c.clone() };
        let nan = f64::NAN.to_bits().to_le_bytes();
        assert_eq!(
            bytes(&undefined_nan, &|b| b[18..26].copy_from_slice(&nan)),
            Err(SerialError::Invalid("non-finite time".into()))
        );
        assert_eq!(bytes(&c, &|b| b[17] = 2), Err(SerialError::Invalid("boolean byte 2".into())));
    }
}
