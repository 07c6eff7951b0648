//! Values in messages: [`Shown`] prints a number as `{}` does, except that extreme magnitudes
//! come out in scientific notation, so that an error about `fx = 1e-300` reads `1e-300`, not a
//! 300-digit decimal; [`json_kind`] names the kind of a JSON value ("a number", "an object").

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
