//! BT.CPP's script language, for `Script`, `ScriptCondition` and the
//! `_skipIf`, `_successIf`, `_failureIf`, `_while`, `_onSuccess`,
//! `_onFailure`, `_post` and `_onHalted` attributes.
//!
//! Semantics follow BT.CPP 4.x (`scripting/operators.hpp`): arithmetic is
//! done in doubles (`true` is 1.0), `:=` creates an entry and `=` requires
//! one, an assignment converts to the entry's existing type (an integer
//! entry stays an integer while the value is integral), `==` on doubles
//! allows a float epsilon, `&&` and `||` evaluate both sides, and a string
//! compared with a number is parsed as a number. The value of a script is
//! the value of its last statement.

mod parse;

use std::fmt;

use super::value::Value;

/// A script error: where in the script (byte offset) and what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScriptError {
    /// Byte offset in the script text.
    pub pos: usize,
    /// What went wrong.
    pub message: String,
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at offset {}: {}", self.pos, self.message)
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Expr {
    Int(i64),
    Real(f64),
    Str(String),
    Name(String),
    Unary(&'static str, Box<Expr>),
    Binary(&'static str, Box<Expr>, Box<Expr>),
    Compare(Vec<&'static str>, Vec<Expr>),
    If(Box<Expr>, Box<Expr>, Box<Expr>),
    Assign(&'static str, String, Box<Expr>),
}

/// Where a script reads and writes blackboard entries.
pub trait Vars {
    /// The value of `key`, if the entry exists.
    fn get(&self, key: &str) -> Option<Value>;
    /// Writes `key`, creating the entry if needed.
    fn set(&mut self, key: &str, value: Value);
}

/// A parsed script.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    source: String,
    statements: Vec<Expr>,
}

/// `float::epsilon`, BT.CPP's tolerance for `==` on numbers.
const EQ_EPSILON: f64 = f32::EPSILON as f64;

impl Script {
    /// Parses `source`; an empty script is valid and evaluates to nothing.
    pub fn parse(source: &str) -> Result<Script, ScriptError> {
        Ok(Script { source: source.to_string(), statements: parse::parse(source)? })
    }

    /// Whether the script has no statement.
    pub fn is_empty(&self) -> bool {
        self.statements.is_empty()
    }

    /// The script's text.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Runs every statement; the value of the last one (`None` for an empty
    /// script).
    pub fn eval(&self, vars: &mut dyn Vars) -> Result<Option<Value>, String> {
        let mut last = None;
        for s in &self.statements {
            last = Some(eval(s, vars)?);
        }
        Ok(last)
    }

    /// Runs the script as a condition: its value as a boolean, as BT.CPP's
    /// `cast<bool>` (non-zero numbers; the strings `true`/`false`/`1`/`0`).
    pub fn eval_bool(&self, vars: &mut dyn Vars) -> Result<bool, String> {
        match self.eval(vars)? {
            None => Err("the script is empty, expected a condition".into()),
            Some(v) => condition(&v),
        }
    }
}

/// A script's value as a condition, as BT.CPP's `Any::cast<bool>`: doubles
/// are true when non-zero, integers must be 0 or 1, booleans are themselves,
/// and strings are refused (even `'true'`).
pub fn condition(v: &Value) -> Result<bool, String> {
    match v {
        Value::Bool(b) => Ok(*b),
        Value::Double(d) => Ok(*d != 0.0),
        Value::Int(0) => Ok(false),
        Value::Int(1) => Ok(true),
        Value::Int(i) => Err(format!("implicit casting of the integer {i} to bool is not allowed")),
        Value::Str(s) => Err(format!("the string {s:?} is not a condition")),
    }
}

/// A value as a number for comparisons and ternaries, as BT.CPP: numbers as
/// they are, the strings `true`/`false` as 1/0, other strings parsed.
fn string_number(v: &Value) -> Result<f64, String> {
    if let Some(x) = as_number(v) {
        return Ok(x);
    }
    match v {
        Value::Str(s) if s == "true" => Ok(1.0),
        Value::Str(s) if s == "false" => Ok(0.0),
        _ => v.as_f64().ok_or_else(|| format!("{v:?} is not a number")),
    }
}

/// BT.CPP's `std::to_string` of a value: doubles with six decimals.
fn to_string(v: &Value) -> String {
    match v {
        Value::Double(d) => format!("{d:.6}"),
        other => other.to_string(),
    }
}

fn num(v: f64) -> Value {
    Value::Double(v)
}

fn as_number(v: &Value) -> Option<f64> {
    if v.is_number() {
        v.as_f64()
    } else {
        None
    }
}

fn eval(e: &Expr, vars: &mut dyn Vars) -> Result<Value, String> {
    match e {
        Expr::Int(i) => Ok(Value::Int(*i)),
        Expr::Real(r) => Ok(num(*r)),
        Expr::Str(s) => Ok(Value::Str(s.clone())),
        Expr::Name(n) => vars.get(n).ok_or_else(|| format!("variable not found: {n}")),
        Expr::Unary(op, x) => {
            let v = eval(x, vars)?;
            let Some(x) = as_number(&v) else {
                return Err(format!("operator '{op}' needs a number, got {v:?}"));
            };
            Ok(match *op {
                "-" => num(-x),
                "!" => num(if x != 0.0 { 0.0 } else { 1.0 }),
                _ => {
                    if x.fract() != 0.0 || x.abs() > 9.2e18 {
                        return Err(format!("operator '~' needs an integer, got {x}"));
                    }
                    num(!(x as i64) as f64)
                }
            })
        }
        Expr::Binary(op, l, r) => {
            let (lv, rv) = (eval(l, vars)?, eval(r, vars)?);
            binary(op, &lv, &rv)
        }
        Expr::Compare(ops, operands) => {
            let mut lhs = eval(&operands[0], vars)?;
            for (op, operand) in ops.iter().zip(&operands[1..]) {
                let rhs = eval(operand, vars)?;
                if !compare(op, &lhs, &rhs)? {
                    return Ok(num(0.0));
                }
                lhs = rhs;
            }
            Ok(num(1.0))
        }
        Expr::If(c, t, f) => {
            let v = eval(c, vars)?;
            let truthy = string_number(&v)? != 0.0;
            eval(if truthy { t } else { f }, vars)
        }
        Expr::Assign(op, key, rhs) => {
            let existing = vars.get(key);
            if existing.is_none() && *op != ":=" {
                return Err(if *op == "=" {
                    format!("the blackboard entry [{key}] doesn't exist yet; use ':=' to create it")
                } else {
                    format!("the left operand of '{op}' ([{key}]) is not initialized")
                });
            }
            let value = eval(rhs, vars)?;
            let new = match (*op, existing) {
                (":=" | "=", None) => value,
                (":=" | "=", Some(old)) => assign_into(key, &old, value)?,
                (op, Some(old)) => {
                    let combined = match (&old, &value) {
                        (Value::Str(a), Value::Str(b)) if op == "+=" => Value::Str(format!("{a}{b}")),
                        _ => {
                            let (Some(a), Some(b)) = (as_number(&old), as_number(&value)) else {
                                return Err(format!(
                                    "operator '{op}' on [{key}] needs numbers, got {old:?} and {value:?}"
                                ));
                            };
                            num(match op {
                                "+=" => a + b,
                                "-=" => a - b,
                                "*=" => a * b,
                                _ => a / b,
                            })
                        }
                    };
                    assign_into(key, &old, combined)?
                }
                (_, None) => unreachable!("checked above"),
            };
            vars.set(key, new.clone());
            Ok(new)
        }
    }
}

/// Converts a value being assigned into the type of the entry's current
/// value, as BT.CPP's `Any::copyInto`.
fn assign_into(key: &str, old: &Value, value: Value) -> Result<Value, String> {
    let converted = match (old, &value) {
        (Value::Str(_), Value::Str(_)) => Some(value.clone()),
        (Value::Str(_), _) => None,
        // a string into a numeric entry is parsed, and the entry holds a double
        (Value::Int(_) | Value::Double(_), Value::Str(_)) => value.as_f64().map(Value::Double),
        (Value::Int(_), v) => v.as_i64().map(Value::Int),
        (Value::Double(_), v) => v.as_f64().map(Value::Double),
        (Value::Bool(_), v) => v.as_bool().map(Value::Bool),
    };
    converted.ok_or_else(|| format!("cannot assign {value:?} to [{key}], which holds {old:?}"))
}

fn binary(op: &str, l: &Value, r: &Value) -> Result<Value, String> {
    if let (Some(a), Some(b)) = (as_number(l), as_number(r)) {
        return Ok(match op {
            "+" => num(a + b),
            "-" => num(a - b),
            "*" => num(a * b),
            "/" => num(a / b),
            "&&" => num((condition(l)? && condition(r)?) as i64 as f64),
            "||" => num((condition(l)? || condition(r)?) as i64 as f64),
            "&" | "|" | "^" => {
                let (Some(x), Some(y)) = (l.as_i64(), r.as_i64()) else {
                    return Err(format!("operator '{op}' needs integers, got {l:?} and {r:?}"));
                };
                num(match op {
                    "&" => x & y,
                    "|" => x | y,
                    _ => x ^ y,
                } as f64)
            }
            ".." => return Err(format!("operator '..' joins strings, got the numbers {l:?} and {r:?}")),
            _ => return Err(format!("unknown operator '{op}'")),
        });
    }
    match (op, l, r) {
        ("+", Value::Str(a), Value::Str(b)) => Ok(Value::Str(format!("{a}{b}"))),
        ("..", Value::Str(_), _) | ("..", _, Value::Str(_)) => {
            Ok(Value::Str(format!("{}{}", to_string(l), to_string(r))))
        }
        _ => Err(format!("operation '{op}' not permitted between {l:?} and {r:?}")),
    }
}

fn compare(op: &str, l: &Value, r: &Value) -> Result<bool, String> {
    fn ord<T: PartialOrd>(op: &str, a: T, b: T, eq: bool) -> bool {
        match op {
            "==" => eq,
            "!=" => !eq,
            "<" => a < b,
            ">" => a > b,
            "<=" => a <= b,
            _ => a >= b,
        }
    }
    let number = string_number;
    match (l, r) {
        (Value::Str(a), Value::Str(b)) => Ok(ord(op, a, b, a == b)),
        _ => {
            let (a, b) = (number(l)?, number(r)?);
            Ok(ord(op, a, b, (a - b).abs() <= EQ_EPSILON))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[derive(Default)]
    struct Map(HashMap<String, Value>);
    impl Vars for Map {
        fn get(&self, key: &str) -> Option<Value> {
            self.0.get(key).cloned()
        }
        fn set(&mut self, key: &str, value: Value) {
            self.0.insert(key.to_string(), value);
        }
    }

    fn run(src: &str, vars: &mut Map) -> Result<Option<Value>, String> {
        Script::parse(src).map_err(|e| e.to_string())?.eval(vars)
    }

    #[test]
    fn assignment_and_types() {
        let mut v = Map::default();
        run("a := 1; b := a + 2.5; c := 'hi'; d := true", &mut v).unwrap();
        assert_eq!(v.0["a"], Value::Int(1));
        assert_eq!(v.0["b"], Value::Double(3.5));
        assert_eq!(v.0["c"], Value::Str("hi".into()));
        assert_eq!(v.0["d"], Value::Double(1.0));
        run("a = a + 1; a += 2; a *= 3", &mut v).unwrap();
        assert_eq!(v.0["a"], Value::Int(12), "an integer entry stays an integer");
        assert!(run("a += 0.5", &mut v).is_err(), "12.5 does not fit an integer entry");
        assert!(run("zz = 1", &mut v).unwrap_err().contains("doesn't exist"));
        run("c += ' there'", &mut v).unwrap();
        assert_eq!(v.0["c"], Value::Str("hi there".into()));
    }

    #[test]
    fn operators_and_precedence() {
        let mut v = Map::default();
        assert_eq!(run("1 + 2 * 3", &mut v).unwrap(), Some(Value::Double(7.0)));
        assert_eq!(run("(1 + 2) * 3", &mut v).unwrap(), Some(Value::Double(9.0)));
        assert_eq!(run("1 < 2 < 3", &mut v).unwrap(), Some(Value::Double(1.0)));
        assert_eq!(run("3 > 2 > 2", &mut v).unwrap(), Some(Value::Double(0.0)));
        assert_eq!(run("!(1 == 1) || 2 >= 2 && 0x10 == 16", &mut v).unwrap(), Some(Value::Double(1.0)));
        assert_eq!(run("x := 5; x > 3 ? 'big' : 'small'", &mut v).unwrap(), Some(Value::Str("big".into())));
        assert_eq!(run("-x + 1", &mut v).unwrap(), Some(Value::Double(-4.0)));
        assert_eq!(run("6 & 3 | 8", &mut v).unwrap(), Some(Value::Double(10.0)));
        assert_eq!(run("'n' .. 3", &mut v).unwrap(), Some(Value::Str("n3".into())));
        assert_eq!(run("1.5 .. 'q'", &mut v).unwrap(), Some(Value::Str("1.500000q".into())));
        assert!(run("1 .. 2", &mut v).is_err(), "BT.CPP gives no value");
        assert_eq!(run("'0' ? 1 : 2", &mut v).unwrap(), Some(Value::Int(2)));
        assert!(run("'abc' ? 1 : 2", &mut v).is_err());
        assert_eq!(run("t := 'true'; t == 1", &mut v).unwrap(), Some(Value::Double(1.0)));
        assert!(run("2 && 1", &mut v).is_err(), "an integer other than 0 or 1 is not a condition");
        assert_eq!(run("n := 1; n = '42'; n", &mut v).unwrap(), Some(Value::Double(42.0)));
        assert_eq!(run("s := '7'; s == 7", &mut v).unwrap(), Some(Value::Double(1.0)));
        assert_eq!(run("0.1 + 0.2 == 0.3", &mut v).unwrap(), Some(Value::Double(1.0)));
        assert_eq!(run("'abc' < 'abd'", &mut v).unwrap(), Some(Value::Double(1.0)));
    }

    #[test]
    fn errors_are_messages_not_panics() {
        let mut v = Map::default();
        for bad in ["1 +", "(1", "a := ", "3foo", "'open", "1 = 2", "#", "1.", "2e"] {
            assert!(Script::parse(bad).is_err(), "{bad:?} should not parse");
        }
        assert!(run("missing + 1", &mut v).unwrap_err().contains("variable not found"));
        assert!(run("'a' - 1", &mut v).is_err());
        assert!(run("'a' < 1", &mut v).is_err());
        assert_eq!(Script::parse("").unwrap().eval(&mut v).unwrap(), None);
        // deep nesting is an error, not a stack overflow
        for deep in [
            format!("x := {}1{}", "(".repeat(5000), ")".repeat(5000)),
            format!("x := {}1", "-".repeat(5000)),
            format!("x := 1{}", "+1".repeat(5000)),
        ] {
            assert!(Script::parse(&deep).unwrap_err().message.contains("nested deeper"));
        }
        assert!(Script::parse(&format!("x := 1{}", "+1".repeat(200))).is_ok());
    }
}
