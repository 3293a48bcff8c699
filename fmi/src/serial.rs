//! Explicit, versioned serialisation of FMU state: little-endian fields
//! written one by one, never a memcpy of a struct. The instance wraps the
//! model's bytes in a header (magic, layer version, GUID, model state
//! version, payload length, checksum) so truncated or foreign bytes are refused.

use std::fmt;

/// Why serialised bytes were refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SerialError {
    Truncated { needed: usize, available: usize },
    Invalid(String),
}

impl fmt::Display for SerialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SerialError::Truncated { needed, available } => {
                write!(f, "serialized state is truncated: needed {needed} more bytes, {available} left")
            }
            SerialError::Invalid(m) => write!(f, "serialized state is invalid: {m}"),
        }
    }
}

impl std::error::Error for SerialError {}

/// Appends fields to a byte buffer.
#[derive(Debug, Default, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    pub fn new() -> Self {
        Writer { buf: Vec::new() }
    }
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        for &x in v {
            self.f64(x);
        }
    }
    pub fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.buf.extend_from_slice(s.as_bytes());
    }
    pub fn raw(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }
}

/// Reads fields back, failing on truncation or malformed values.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Reader { buf, pos: 0 }
    }
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], SerialError> {
        if self.remaining() < n {
            return Err(SerialError::Truncated { needed: n, available: self.remaining() });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    pub fn u8(&mut self) -> Result<u8, SerialError> {
        Ok(self.take(1)?[0])
    }
    pub fn bool(&mut self) -> Result<bool, SerialError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(SerialError::Invalid(format!("boolean byte {b}"))),
        }
    }
    pub fn u32(&mut self) -> Result<u32, SerialError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    pub fn i32(&mut self) -> Result<i32, SerialError> {
        Ok(i32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    pub fn u64(&mut self) -> Result<u64, SerialError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    pub fn f64(&mut self) -> Result<f64, SerialError> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// A length-prefixed f64 array whose length must be `expected`.
    pub fn f64s_exact(&mut self, expected: usize) -> Result<Vec<f64>, SerialError> {
        let n = self.u32()? as usize;
        if n != expected {
            return Err(SerialError::Invalid(format!("array of {n} values where {expected} were expected")));
        }
        (0..n).map(|_| self.f64()).collect()
    }
    /// Fills `out` from a length-prefixed f64 array of exactly `out.len()` values.
    pub fn f64_into(&mut self, out: &mut [f64]) -> Result<(), SerialError> {
        let v = self.f64s_exact(out.len())?;
        out.copy_from_slice(&v);
        Ok(())
    }
    pub fn str(&mut self) -> Result<String, SerialError> {
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| SerialError::Invalid("string is not UTF-8".into()))
    }
    pub fn raw(&mut self, n: usize) -> Result<&'a [u8], SerialError> {
        self.take(n)
    }
    /// Fails unless every byte was consumed.
    pub fn finish(&self) -> Result<(), SerialError> {
        if self.remaining() == 0 {
            Ok(())
        } else {
            Err(SerialError::Invalid(format!("{} trailing bytes", self.remaining())))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let mut w = Writer::new();
        w.f64(-1.5);
        w.u32(7);
        w.bool(true);
        w.str("héllo");
        w.f64s(&[1.0, f64::MIN_POSITIVE]);
        let b = w.into_bytes();
        let mut r = Reader::new(&b);
        assert_eq!(r.f64().unwrap(), -1.5);
        assert_eq!(r.u32().unwrap(), 7);
        assert!(r.bool().unwrap());
        assert_eq!(r.str().unwrap(), "héllo");
        assert_eq!(r.f64s_exact(2).unwrap(), vec![1.0, f64::MIN_POSITIVE]);
        r.finish().unwrap();
        for cut in 0..b.len() {
            let mut r = Reader::new(&b[..cut]);
            let res = (|| {
                r.f64()?;
                r.u32()?;
                r.bool()?;
                r.str()?;
                r.f64s_exact(2)?;
                Ok::<_, SerialError>(())
            })();
            assert!(res.is_err(), "truncated at {cut} was accepted");
        }
    }

    #[test]
    fn rejects_bad_boolean_and_length() {
        assert!(Reader::new(&[2]).bool().is_err());
        let mut w = Writer::new();
        w.f64s(&[1.0]);
        assert!(Reader::new(w.bytes()).f64s_exact(2).is_err());
    }
}
