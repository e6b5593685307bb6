//! Tokenizer and Pratt parser of BT.CPP's script language.
//!
//! Statements separated by `;`. Literals: integers (decimal or `0x` hex),
//! reals (`1.5`, `2e3`), `'strings'`, `true`/`false`. Names are blackboard
//! keys (`@key` for the root). Binding, loosest first: assignment
//! (`:= = += -= *= /=`, right-associative), ternary `? :`, `||`, `&&`,
//! comparisons (chainable: `a < b < c`), `| ^`, `&`, `+ - ..`, `* /`, prefix
//! `- ! ~`, parentheses.

use super::{Expr, ScriptError};

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Int(i64),
    Real(f64),
    Str(String),
    Bool(bool),
    Name(String),
    Op(&'static str),
    End,
}

const TWO_CHAR: [&str; 12] = ["..", "&&", "||", "==", "!=", "<=", ">=", ":=", "+=", "-=", "*=", "/="];
const ONE_CHAR: &str = "+-*/&|^~!<>=?:();";

fn tokenize(src: &str) -> Result<Vec<(Tok, usize)>, ScriptError> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let err = |pos: usize, msg: String| ScriptError { pos, message: msg };
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        if c == b'\'' {
            let Some(len) = src[i + 1..].find('\'') else {
                return Err(err(start, "unterminated string: expected a closing '".into()));
            };
            out.push((Tok::Str(src[i + 1..i + 1 + len].to_string()), start));
            i += len + 2;
            continue;
        }
        if c.is_ascii_digit() {
            if c == b'0' && matches!(b.get(i + 1), Some(b'x' | b'X')) {
                i += 2;
                while i < b.len() && b[i].is_ascii_hexdigit() {
                    i += 1;
                }
                let digits = &src[start + 2..i];
                let v = i64::from_str_radix(digits, 16)
                    .map_err(|_| err(start, format!("invalid hex number {:?}", &src[start..i])))?;
                if i < b.len() && (b[i] == b'.' || b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    return Err(err(start, format!("invalid number starting {:?}", &src[start..=i])));
                }
                out.push((Tok::Int(v), start));
                continue;
            }
            let mut real = false;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            if i < b.len() && b[i] == b'.' && b.get(i + 1) != Some(&b'.') {
                if !b.get(i + 1).is_some_and(u8::is_ascii_digit) {
                    return Err(err(start, format!("incomplete number {:?}", &src[start..=i])));
                }
                real = true;
                i += 1;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                real = true;
                i += 1;
                if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
                    i += 1;
                }
                if !b.get(i).is_some_and(u8::is_ascii_digit) {
                    return Err(err(start, format!("incomplete exponent in {:?}", &src[start..i])));
                }
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
            if i < b.len() && (b[i].is_ascii_alphabetic() || b[i] == b'_' || b[i] == b'@') {
                return Err(err(start, format!("invalid number starting {:?}", &src[start..=i])));
            }
            let text = &src[start..i];
            let tok = if real {
                Tok::Real(text.parse().map_err(|_| err(start, format!("invalid number {text:?}")))?)
            } else {
                Tok::Int(text.parse().map_err(|_| err(start, format!("integer {text:?} out of range")))?)
            };
            out.push((tok, start));
            continue;
        }
        if c.is_ascii_alphabetic() || c == b'_' || c == b'@' {
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            let text = &src[start..i];
            out.push((
                match text {
                    "true" => Tok::Bool(true),
                    "false" => Tok::Bool(false),
                    _ => Tok::Name(text.to_string()),
                },
                start,
            ));
            continue;
        }
        if let Some(op) = TWO_CHAR.iter().find(|op| src[i..].starts_with(**op)) {
            out.push((Tok::Op(op), start));
            i += 2;
            continue;
        }
        if let Some(k) = ONE_CHAR.find(c as char) {
            out.push((Tok::Op(&ONE_CHAR[k..k + 1]), start));
            i += 1;
            continue;
        }
        let ch = src[i..].chars().next().unwrap_or('?');
        return Err(err(start, format!("unexpected character {ch:?}")));
    }
    out.push((Tok::End, src.len()));
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, usize)>,
    at: usize,
    depth: usize,
}

/// Deepest expression accepted (nesting and operator chains together), so
/// that neither parsing nor evaluation can exhaust the stack.
pub(super) const MAX_DEPTH: usize = 256;

const ASSIGN_BP: u8 = 2;
const TERNARY_BP: u8 = 4;
const COMPARISON_BP: u8 = 10;
const PREFIX_BP: u8 = 20;

fn left_bp(t: &Tok) -> Option<u8> {
    let Tok::Op(op) = t else { return None };
    Some(match *op {
        ":=" | "=" | "+=" | "-=" | "*=" | "/=" => ASSIGN_BP,
        "?" => TERNARY_BP,
        "||" => 6,
        "&&" => 8,
        "==" | "!=" | "<" | ">" | "<=" | ">=" => COMPARISON_BP,
        "|" | "^" => 12,
        "&" => 14,
        "+" | "-" | ".." => 16,
        "*" | "/" => 18,
        _ => return None,
    })
}

fn is_comparison(op: &str) -> bool {
    matches!(op, "==" | "!=" | "<" | ">" | "<=" | ">=")
}

impl Parser {
    fn peek(&self) -> &Tok {
        &self.toks[self.at].0
    }

    fn pos(&self) -> usize {
        self.toks[self.at].1
    }

    fn next(&mut self) -> Tok {
        let t = self.toks[self.at].0.clone();
        if self.at + 1 < self.toks.len() {
            self.at += 1;
        }
        t
    }

    fn error(&self, message: String) -> ScriptError {
        ScriptError { pos: self.pos(), message }
    }

    fn expect(&mut self, op: &str) -> Result<(), ScriptError> {
        if matches!(self.peek(), Tok::Op(o) if *o == op) {
            self.next();
            Ok(())
        } else {
            Err(self.error(format!("expected '{op}', found {}", describe(self.peek()))))
        }
    }

    fn deeper(&mut self) -> Result<(), ScriptError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.error(format!("the expression is nested deeper than {MAX_DEPTH} levels")));
        }
        Ok(())
    }

    fn prefix(&mut self) -> Result<Expr, ScriptError> {
        self.deeper()?;
        let e = self.prefix_inner();
        self.depth -= 1;
        e
    }

    fn prefix_inner(&mut self) -> Result<Expr, ScriptError> {
        let pos = self.pos();
        match self.next() {
            Tok::Int(i) => Ok(Expr::Int(i)),
            Tok::Real(r) => Ok(Expr::Real(r)),
            Tok::Bool(b) => Ok(Expr::Real(if b { 1.0 } else { 0.0 })),
            Tok::Str(s) => Ok(Expr::Str(s)),
            Tok::Name(n) => Ok(Expr::Name(n)),
            Tok::Op("(") => {
                let e = self.expr(0)?;
                self.expect(")")?;
                Ok(e)
            }
            Tok::Op(op @ ("-" | "!" | "~")) => Ok(Expr::Unary(op, Box::new(self.expr(PREFIX_BP)?))),
            t => Err(ScriptError { pos, message: format!("expected a value, found {}", describe(&t)) }),
        }
    }

    fn expr(&mut self, min_bp: u8) -> Result<Expr, ScriptError> {
        let start_depth = self.depth;
        let e = self.expr_inner(min_bp);
        self.depth = start_depth;
        e
    }

    fn expr_inner(&mut self, min_bp: u8) -> Result<Expr, ScriptError> {
        let mut left = self.prefix()?;
        while let Some(bp) = left_bp(self.peek()) {
            // every operator applied to `left` makes the tree one level deeper
            self.deeper()?;
            if bp < min_bp {
                break;
            }
            let Tok::Op(op) = self.next() else { unreachable!("left_bp only matches operators") };
            if bp == ASSIGN_BP {
                let Expr::Name(key) = left else {
                    return Err(self.error(format!("the left side of '{op}' must be a blackboard key")));
                };
                let right = self.expr(0)?;
                return Ok(Expr::Assign(op, key, Box::new(right)));
            }
            if op == "?" {
                let then = self.expr(0)?;
                self.expect(":")?;
                let otherwise = self.expr(TERNARY_BP)?;
                left = Expr::If(Box::new(left), Box::new(then), Box::new(otherwise));
                break;
            }
            if is_comparison(op) {
                let mut ops = vec![op];
                let mut operands = vec![left, self.expr(COMPARISON_BP + 1)?];
                while let Tok::Op(next) = self.peek() {
                    if !is_comparison(next) {
                        break;
                    }
                    let Tok::Op(next) = self.next() else { unreachable!("peeked an operator") };
                    ops.push(next);
                    operands.push(self.expr(COMPARISON_BP + 1)?);
                }
                left = Expr::Compare(ops, operands);
                continue;
            }
            let right = self.expr(bp + 1)?;
            left = Expr::Binary(op, Box::new(left), Box::new(right));
        }
        Ok(left)
    }
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::End => "the end of the script".into(),
        Tok::Op(op) => format!("'{op}'"),
        Tok::Name(n) => format!("'{n}'"),
        Tok::Str(s) => format!("'{s}'"),
        Tok::Int(i) => i.to_string(),
        Tok::Real(r) => r.to_string(),
        Tok::Bool(b) => b.to_string(),
    }
}

/// Parses a script into its statements.
pub(super) fn parse(src: &str) -> Result<Vec<Expr>, ScriptError> {
    let mut p = Parser { toks: tokenize(src)?, at: 0, depth: 0 };
    let mut statements = Vec::new();
    while *p.peek() != Tok::End {
        statements.push(p.expr(0)?);
        // as BT.CPP: `;` separates statements but is not required
        while *p.peek() == Tok::Op(";") {
            p.next();
        }
    }
    Ok(statements)
}
