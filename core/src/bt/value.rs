//! Blackboard values and their conversions, after BT.CPP's `Any`: numbers
//! are 64-bit integers or doubles, scripts compute in doubles (their `true`
//! is `1.0`), and strings convert to the type a port asks for.

use std::fmt;

/// A value on the blackboard or in a script.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A boolean, as Rust nodes write it (scripts write 1.0 / 0.0).
    Bool(bool),
    /// A 64-bit integer.
    Int(i64),
    /// A double.
    Double(f64),
    /// A string.
    Str(String),
}

/// What a port or entry holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueType {
    /// Anything; a literal stays a string.
    Any,
    /// `true`/`false` (also `1`/`0`).
    Bool,
    /// An integer.
    Int,
    /// A double.
    Double,
    /// A string.
    Str,
}

impl ValueType {
    /// The name used in messages and in the TreeNodesModel.
    pub fn name(self) -> &'static str {
        match self {
            ValueType::Any => "AnyTypeAllowed",
            ValueType::Bool => "bool",
            ValueType::Int => "int",
            ValueType::Double => "double",
            ValueType::Str => "std::string",
        }
    }
}

fn parse_bool(s: &str) -> Option<bool> {
    match s.trim() {
        "true" | "True" | "TRUE" | "1" => Some(true),
        "false" | "False" | "FALSE" | "0" => Some(false),
        _ => None,
    }
}

impl Value {
    /// Whether the value is a number (scripts compare and add numbers).
    pub fn is_number(&self) -> bool {
        matches!(self, Value::Int(_) | Value::Double(_) | Value::Bool(_))
    }

    /// The value as a double: numbers as they are, booleans as 1 / 0,
    /// numeric strings parsed.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Double(d) => Some(*d),
            Value::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
            Value::Str(s) => s.trim().parse().ok(),
        }
    }

    /// The value as an integer: doubles only when integral and in range.
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            Value::Double(d) if d.fract() == 0.0 && d.abs() < 9.2e18 => Some(*d as i64),
            Value::Double(_) => None,
            Value::Bool(b) => Some(*b as i64),
            Value::Str(s) => {
                let t = s.trim();
                t.parse().ok().or_else(|| t.parse::<f64>().ok().filter(|d| d.fract() == 0.0).map(|d| d as i64))
            }
        }
    }

    /// The value as a boolean: non-zero numbers are true, strings
    /// `true`/`false`/`1`/`0`.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Value::Bool(b) => Some(*b),
            Value::Int(i) => Some(*i != 0),
            Value::Double(d) => Some(*d != 0.0),
            Value::Str(s) => parse_bool(s),
        }
    }

    /// Converts to `ty`, or `None` when the value does not convert.
    pub fn convert(&self, ty: ValueType) -> Option<Value> {
        Some(match ty {
            ValueType::Any => self.clone(),
            ValueType::Bool => Value::Bool(self.as_bool()?),
            ValueType::Int => Value::Int(self.as_i64()?),
            ValueType::Double => Value::Double(self.as_f64()?),
            ValueType::Str => Value::Str(self.to_string()),
        })
    }

    /// The type of the value.
    pub fn value_type(&self) -> ValueType {
        match self {
            Value::Bool(_) => ValueType::Bool,
            Value::Int(_) => ValueType::Int,
            Value::Double(_) => ValueType::Double,
            Value::Str(_) => ValueType::Str,
        }
    }

    /// The value as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Value::Bool(b) => serde_json::Value::Bool(*b),
            Value::Int(i) => serde_json::Value::from(*i),
            Value::Double(d) => {
                serde_json::Number::from_f64(*d).map_or(serde_json::Value::Null, serde_json::Value::Number)
            }
            Value::Str(s) => serde_json::Value::String(s.clone()),
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Double(d) => write!(f, "{d}"),
            Value::Str(s) => f.write_str(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_follow_btcpp() {
        assert_eq!(Value::Str("3".into()).convert(ValueType::Int), Some(Value::Int(3)));
        assert_eq!(Value::Str("x".into()).convert(ValueType::Int), None);
        assert_eq!(Value::Double(2.0).as_i64(), Some(2));
        assert_eq!(Value::Double(2.5).as_i64(), None);
        assert_eq!(Value::Double(1.0).as_bool(), Some(true));
        assert_eq!(Value::Str("true".into()).as_bool(), Some(true));
        assert_eq!(Value::Int(7).convert(ValueType::Str), Some(Value::Str("7".into())));
    }
}
