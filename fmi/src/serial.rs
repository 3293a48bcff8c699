//! Explicit, versioned serialisation of FMU state: little-endian fields
//! written one by one, never a memcpy of a struct. The instance wraps the
//! model's bytes in a header (magic, layer version, GUID, model state
//! version, payload length, checksum) so truncated or foreign bytes are refused.
//!
//! A state's bytes are described once, as a list of typed fields: [`Field`] gives each type its
//! encoding in both directions, and [`serial_record!`](crate::serial_record) declares a struct
//! whose fields, in declaration order, are the bytes. Writing and reading are generated from the
//! same list, so they cannot drift apart; a model converts its state to and from such a record.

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

/// A value with one byte encoding, written by [`Field::write`] and read back by [`Field::read`].
///
/// The encodings: the scalars as [`Writer`] writes them (`bool` one byte 0 or 1, integers and
/// `f64` little-endian), `String` as `u32` length + UTF-8, `[f64; N]` as `u32` length + values
/// (the length must be `N` on reading), `Option<T>` as `bool` present, then `T` if present, and a
/// [`serial_record!`](crate::serial_record) as its fields in order. Reading refuses truncated or
/// malformed bytes; a non-finite `f64` is accepted (records refuse them where they must not be).
pub trait Field: Sized {
    /// Appends the value's bytes.
    fn write(&self, w: &mut Writer);
    /// Reads a value written by [`Field::write`].
    fn read(r: &mut Reader<'_>) -> Result<Self, SerialError>;
}

/// The encoding of a `T` that has no [`Field`] of its own (a type of another crate, e.g. an enum
/// written as its code): a record's field `name: T as C` is written and read by `C`.
pub trait Codec<T> {
    /// Appends the value's bytes.
    fn write(value: &T, w: &mut Writer);
    /// Reads a value written by [`Codec::write`].
    fn read(r: &mut Reader<'_>) -> Result<T, SerialError>;
}

macro_rules! scalar_fields {
    ($($ty:ty => $method:ident),* $(,)?) => {
        $(impl Field for $ty {
            fn write(&self, w: &mut Writer) {
                w.$method(*self);
            }
            fn read(r: &mut Reader<'_>) -> Result<Self, SerialError> {
                r.$method()
            }
        })*
    };
}

scalar_fields!(f64 => f64, u8 => u8, bool => bool, u32 => u32, i32 => i32, u64 => u64);

impl Field for String {
    fn write(&self, w: &mut Writer) {
        w.str(self);
    }
    fn read(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        r.str()
    }
}

impl<const N: usize> Field for [f64; N] {
    fn write(&self, w: &mut Writer) {
        w.f64s(self);
    }
    fn read(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        let mut a = [0.0; N];
        r.f64_into(&mut a)?;
        Ok(a)
    }
}

impl<T: Field> Field for Option<T> {
    fn write(&self, w: &mut Writer) {
        w.bool(self.is_some());
        if let Some(x) = self {
            x.write(w);
        }
    }
    fn read(r: &mut Reader<'_>) -> Result<Self, SerialError> {
        if r.bool()? {
            Ok(Some(T::read(r)?))
        } else {
            Ok(None)
        }
    }
}

/// Declares a struct whose fields, in declaration order, are its serialised bytes, and derives
/// its [`Field`] (both directions) from that one list.
///
/// Every field type is a [`Field`], or `T as C` with `C` a [`Codec<T>`](Codec). An optional
/// `check = path;` after the struct names a `fn(&Self) -> Result<(), SerialError>` run on every
/// record read, before the bytes after it are. The struct also gets `FIELDS` (the field names)
/// and `same_fields` (the fields in which two records agree: the field types must be
/// `PartialEq`), for round-trip tests that change every field.
///
/// ```
/// fmi::serial_record! {
///     /// A position.
///     #[derive(Debug, Clone, PartialEq)]
///     pub struct Point {
///         pub t: f64,
///         pub x: [f64; 2],
///         pub label: Option<String>,
///     }
///     check = Point::finite;
/// }
/// impl Point {
///     fn finite(&self) -> Result<(), fmi::serial::SerialError> {
///         match self.t.is_finite() {
///             true => Ok(()),
///             false => Err(fmi::serial::SerialError::Invalid("non-finite time".into())),
///         }
///     }
/// }
/// use fmi::serial::{Field, Reader, Writer};
/// let p = Point { t: 1.0, x: [2.0, 3.0], label: None };
/// let mut w = Writer::new();
/// p.write(&mut w);
/// assert_eq!(Point::read(&mut Reader::new(w.bytes())).unwrap(), p);
/// assert_eq!(Point::FIELDS, ["t", "x", "label"]);
/// ```
#[macro_export]
macro_rules! serial_record {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $($(#[$fmeta:meta])* $fvis:vis $field:ident : $ty:ty $(as $codec:ty)?),* $(,)?
        }
        $(check = $check:path;)?
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $($(#[$fmeta])* $fvis $field: $ty,)*
        }

        #[allow(dead_code)]
        impl $name {
            /// The fields, in the order of the bytes.
            pub const FIELDS: &'static [&'static str] = &[$(stringify!($field)),*];

            /// The fields in which `self` and `other` agree.
            pub fn same_fields(&self, other: &Self) -> ::std::vec::Vec<&'static str> {
                let mut same = ::std::vec::Vec::new();
                $(if self.$field == other.$field {
                    same.push(stringify!($field));
                })*
                same
            }
        }

        impl $crate::serial::Field for $name {
            fn write(&self, w: &mut $crate::serial::Writer) {
                $($crate::__serial_field!(write w, &self.$field, $ty $(, $codec)?);)*
            }

            fn read(r: &mut $crate::serial::Reader<'_>) -> ::std::result::Result<Self, $crate::serial::SerialError> {
                let record = $name {
                    $($field: $crate::__serial_field!(read r, $ty $(, $codec)?)?,)*
                };
                $($check(&record)?;)?
                Ok(record)
            }
        }
    };
}

/// One field of [`serial_record!`]: by its type's [`Field`] or by a [`Codec`].
#[doc(hidden)]
#[macro_export]
macro_rules! __serial_field {
    (write $w:ident, $v:expr, $ty:ty) => {
        <$ty as $crate::serial::Field>::write($v, $w)
    };
    (write $w:ident, $v:expr, $ty:ty, $codec:ty) => {
        <$codec as $crate::serial::Codec<$ty>>::write($v, $w)
    };
    (read $r:ident, $ty:ty) => {
        <$ty as $crate::serial::Field>::read($r)
    };
    (read $r:ident, $ty:ty, $codec:ty) => {
        <$codec as $crate::serial::Codec<$ty>>::read($r)
    };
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

    struct Parity;

    impl Codec<bool> for Parity {
        fn write(value: &bool, w: &mut Writer) {
            w.u32(if *value { 1 } else { 2 });
        }
        fn read(r: &mut Reader<'_>) -> Result<bool, SerialError> {
            match r.u32()? {
                1 => Ok(true),
                2 => Ok(false),
                c => Err(SerialError::Invalid(format!("parity code {c}"))),
            }
        }
    }

    crate::serial_record! {
        #[derive(Debug, Clone, PartialEq, Default)]
        struct Inner {
            a: u8,
            odd: bool as Parity,
        }
    }

    crate::serial_record! {
        #[derive(Debug, Clone, PartialEq, Default)]
        struct Outer {
            t: f64,
            x: [f64; 2],
            n: i32,
            inner: Option<Inner>,
            name: String,
        }
        check = Outer::check;
    }

    impl Outer {
        fn check(&self) -> Result<(), SerialError> {
            if self.n < 0 {
                return Err(SerialError::Invalid("negative n".into()));
            }
            Ok(())
        }
    }

    #[test]
    fn records_are_their_fields_in_order() {
        let o = Outer { t: 0.5, x: [1.0, -2.0], n: 3, inner: Some(Inner { a: 7, odd: true }), name: "é".into() };
        assert!(o.same_fields(&Outer::default()).is_empty());
        assert_eq!(Outer::FIELDS, ["t", "x", "n", "inner", "name"]);
        let mut w = Writer::new();
        o.write(&mut w);
        let mut by_hand = Writer::new();
        by_hand.f64(0.5);
        by_hand.f64s(&[1.0, -2.0]);
        by_hand.i32(3);
        by_hand.bool(true);
        by_hand.u8(7);
        by_hand.u32(1);
        by_hand.str("é");
        assert_eq!(w.bytes(), by_hand.bytes());
        let b = w.into_bytes();
        let mut r = Reader::new(&b);
        assert_eq!(Outer::read(&mut r).unwrap(), o);
        r.finish().unwrap();
        for cut in 0..b.len() {
            assert!(Outer::read(&mut Reader::new(&b[..cut])).is_err(), "truncated at {cut} was accepted");
        }
        let bad = Outer { n: -1, ..o.clone() };
        let mut w = Writer::new();
        bad.write(&mut w);
        assert_eq!(Outer::read(&mut Reader::new(w.bytes())), Err(SerialError::Invalid("negative n".into())));
        let mut w = Writer::new();
        Outer { inner: Some(Inner { a: 1, odd: false }), ..o }.write(&mut w);
        let mut b = w.into_bytes();
        let at = 8 + 4 + 16 + 4 + 1 + 1;
        b[at] = 9;
        assert_eq!(Outer::read(&mut Reader::new(&b)), Err(SerialError::Invalid("parity code 9".into())));
    }

    #[test]
    fn rejects_bad_boolean_and_length() {
        assert!(Reader::new(&[2]).bool().is_err());
        let mut w = Writer::new();
        w.f64s(&[1.0]);
        assert!(Reader::new(w.bytes()).f64s_exact(2).is_err());
    }
}
