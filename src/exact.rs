//! Exact serialisation of floating-point data with serde: every `f64` round-trips bit for
//! bit, NaN and infinities included (serde_json alone writes those as `null`). The case cache
//! ([`crate::study::cache`]) stores case results with it, so that a reused result is the
//! computed one to the last bit.
//!
//! A finite value is written as a number in shortest round-trip form (and read back exactly:
//! serde_json is built with `float_roundtrip`); a non-finite one as a string: `"inf"`,
//! `"-inf"`, or `"NaN:<the 16 hex digits of its bits>"`, so that the sign and payload of a
//! NaN survive too. A field opts in with `#[serde(with = "crate::exact")]`; its type
//! implements [`Exact`] (`f64`, `String`, and pairs and `Vec`s of those).
//!
//! Entry points: [`Exact`], [`F64`], [`serialize`], [`deserialize`].

use serde::de::{DeserializeOwned, Error, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// An `f64` that serialises exactly (see the module documentation).
#[derive(Clone, Copy, Debug)]
pub struct F64(pub f64);

impl Serialize for F64 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.0;
        if v.is_finite() {
            s.serialize_f64(v)
        } else if v == f64::INFINITY {
            s.serialize_str("inf")
        } else if v == f64::NEG_INFINITY {
            s.serialize_str("-inf")
        } else {
            s.serialize_str(&format!("NaN:{:016x}", v.to_bits()))
        }
    }
}

struct F64Visitor;

impl Visitor<'_> for F64Visitor {
    type Value = F64;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number, \"inf\", \"-inf\" or \"NaN:<16 hex digits>\"")
    }

    fn visit_f64<E: Error>(self, v: f64) -> Result<F64, E> {
        Ok(F64(v))
    }

    fn visit_i64<E: Error>(self, v: i64) -> Result<F64, E> {
        Ok(F64(v as f64))
    }

    fn visit_u64<E: Error>(self, v: u64) -> Result<F64, E> {
        Ok(F64(v as f64))
    }

    fn visit_str<E: Error>(self, v: &str) -> Result<F64, E> {
        match v {
            "inf" => Ok(F64(f64::INFINITY)),
            "-inf" => Ok(F64(f64::NEG_INFINITY)),
            _ => v
                .strip_prefix("NaN:")
                .filter(|hex| hex.len() == 16)
                .and_then(|hex| u64::from_str_radix(hex, 16).ok())
                .map(f64::from_bits)
                .filter(|x| x.is_nan())
                .map(F64)
                .ok_or_else(|| E::invalid_value(serde::de::Unexpected::Str(v), &self)),
        }
    }
}

impl<'de> Deserialize<'de> for F64 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(F64Visitor)
    }
}

/// A type whose values serialise exactly through a representation made of [`F64`]s.
pub trait Exact: Sized {
    /// The serialisable form.
    type Repr: Serialize + DeserializeOwned;
    /// The value in its serialisable form.
    fn to_repr(&self) -> Self::Repr;
    /// The value back from its serialisable form.
    fn from_repr(r: Self::Repr) -> Self;
}

impl Exact for f64 {
    type Repr = F64;
    fn to_repr(&self) -> F64 {
        F64(*self)
    }
    fn from_repr(r: F64) -> Self {
        r.0
    }
}

impl Exact for String {
    type Repr = String;
    fn to_repr(&self) -> String {
        self.clone()
    }
    fn from_repr(r: String) -> Self {
        r
    }
}

impl<A: Exact, B: Exact> Exact for (A, B) {
    type Repr = (A::Repr, B::Repr);
    fn to_repr(&self) -> Self::Repr {
        (self.0.to_repr(), self.1.to_repr())
    }
    fn from_repr(r: Self::Repr) -> Self {
        (A::from_repr(r.0), B::from_repr(r.1))
    }
}

impl<T: Exact> Exact for Vec<T> {
    type Repr = Vec<T::Repr>;
    fn to_repr(&self) -> Self::Repr {
        self.iter().map(Exact::to_repr).collect()
    }
    fn from_repr(r: Self::Repr) -> Self {
        r.into_iter().map(T::from_repr).collect()
    }
}

/// Serialises `v` exactly (for `#[serde(with = "crate::exact")]`).
pub fn serialize<T: Exact, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    v.to_repr().serialize(s)
}

/// Deserialises a value written by [`serialize`].
pub fn deserialize<'de, T: Exact, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
    T::Repr::deserialize(d).map(T::from_repr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, Deserialize)]
    struct Holder {
        #[serde(with = "crate::exact")]
        values: Vec<(String, Vec<f64>)>,
    }

    #[test]
    fn every_f64_round_trips_bit_for_bit() {
        let odd_nan = f64::from_bits(0xfff8_0000_0000_beef);
        let values = vec![
            0.0,
            -0.0,
            0.1 + 0.2,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            5e-324,
            f64::MAX,
            f64::MIN,
            1e300,
            123456789.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            odd_nan,
        ];
        let h = Holder {
            values: vec![("x".into(), values.clone()), ("y".into(), vec![])],
        };
        let text = serde_json::to_string(&h).unwrap();
        assert!(!text.contains("null"), "{text}");
        let back: Holder = serde_json::from_str(&text).unwrap();
        assert_eq!(back.values.len(), 2);
        assert_eq!(back.values[0].0, "x");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.values[0].1), bits(&values), "{text}");
        assert!(back.values[1].1.is_empty());
    }

    #[test]
    fn bad_text_is_refused() {
        for bad in [
            r#"{"values":[["x",["nan"]]]}"#,
            r#"{"values":[["x",["NaN:0000000000000001"]]]}"#,
            r#"{"values":[["x",[null]]]}"#,
        ] {
            assert!(serde_json::from_str::<Holder>(bad).is_err(), "{bad}");
        }
    }
}
