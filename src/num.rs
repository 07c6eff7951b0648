//! Values in messages: [`Shown`] prints a number as `{}` does, except that extreme magnitudes
//! come out in scientific notation, so that an error about `fx = 1e-300` reads `1e-300`, not a
//! 300-digit decimal; [`json_kind`] names the kind of a JSON value ("a number", "an object");
//! [`exact_array`] reads a fixed-length array of numbers from a config and refuses any other
//! length.

use std::fmt;

use serde_json::Value;

/// What kind of JSON value `v` is, for error messages ("a number", "an object", ...).
pub fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Displays an `f64` for a message: plain for magnitudes in `[1e-4, 1e9)` (and for 0, NaN and
/// the infinities), scientific (`1e305`, `-2.5e-12`) otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shown(pub f64);

impl fmt::Display for Shown {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&a) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// Deserializes a `[f64; N]` from a sequence of exactly `N` numbers (`#[serde(deserialize_with
/// = "crate::num::exact_array")]`). Serde's own arrays read the first `N` elements and leave
/// the rest to the format, and the `toml` crate does not check them: `length_m = [0.8, 1.2,
/// 1.25, 9]` would load as its first three, the fourth dropped without a word.
pub fn exact_array<'de, D, const N: usize>(d: D) -> Result<[f64; N], D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::de::{Error, IgnoredAny, SeqAccess, Visitor};
    struct Exact<const N: usize>;
    impl<'de, const N: usize> Visitor<'de> for Exact<N> {
        type Value = [f64; N];
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "an array of {N} numbers")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; N], A::Error> {
            let mut out = [0.0; N];
            for (i, slot) in out.iter_mut().enumerate() {
                *slot = seq
                    .next_element()?
                    .ok_or_else(|| Error::invalid_length(i, &self))?;
            }
            if seq.next_element::<IgnoredAny>()?.is_some() {
                return Err(Error::custom(format!(
                    "more than {N} numbers, expected an array of {N} numbers"
                )));
            }
            Ok(out)
        }
    }
    d.deserialize_seq(Exact::<N>)
}

#[cfg(test)]
mod tests {
    use super::Shown;

    #[test]
    fn extreme_values_are_short() {
        assert_eq!(Shown(1e-300).to_string(), "1e-300");
        assert_eq!(Shown(-1e300).to_string(), "-1e300");
        assert_eq!(Shown(1e305).to_string(), "1e305");
        assert_eq!(Shown(-1e6).to_string(), "-1000000");
        assert_eq!(Shown(525.5).to_string(), "525.5");
        assert_eq!(Shown(0.0).to_string(), "0");
        assert_eq!(Shown(f64::NAN).to_string(), "NaN");
        for v in [1e-300, 5e-5, 1e200, f64::MAX, f64::MIN_POSITIVE] {
            assert!(Shown(v).to_string().len() < 30, "{v:e}");
        }
    }
}
