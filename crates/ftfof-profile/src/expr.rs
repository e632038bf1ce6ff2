//! Bound expressions of the foot structure constraint policy.
//!
//! A small arithmetic language, compiled once when a profile is loaded and evaluated on every
//! decode: numbers, named symbols (profile constants and earlier decision variables), `+ - * /`,
//! `^` (power, right-associative), unary minus, parentheses and the functions `min(a, b, …)`,
//! `max(a, b, …)`, `sqrt`, `abs`, `sin`, `cos`, `tan`, `atan2(y, x)`, `exp`, `ln`, and the
//! constant `pi`. All arithmetic is f64.
//!
//! Why not a crate: `evalexpr` 13 is AGPL-3.0 and mixes integer and float arithmetic (`2/3` is 0);
//! `exmex` 0.21 (MIT) fails to parse nested calls such as
//! `max(h_s, sqrt(max(0, l_f^2 - (P10x - l_f)^2)))` — the paper's own P10z rule — and brings
//! `regex`; `meval` and `fasteval` are unmaintained since 2017 and 2020. This parser is ~300 lines,
//! reports byte offsets that the CLI turns into file/line/column, and resolves symbols to slots at
//! compile time so evaluation is a tree walk with no lookups.

use std::fmt;

/// A parse error with the byte range (within the expression text) it refers to.
#[derive(Debug, Clone, PartialEq)]
pub struct ExprError {
    /// What is wrong.
    pub message: String,
    /// Byte range within the expression source.
    pub span: std::ops::Range<usize>,
}

impl fmt::Display for ExprError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at byte {})", self.message, self.span.start)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Func {
    Min,
    Max,
    Sqrt,
    Abs,
    Sin,
    Cos,
    Tan,
    Atan2,
    Exp,
    Ln,
}

impl Func {
    fn lookup(name: &str) -> Option<(Func, usize, Option<usize>)> {
        // (function, min args, max args)
        Some(match name {
            "min" => (Func::Min, 2, None),
            "max" => (Func::Max, 2, None),
            "sqrt" => (Func::Sqrt, 1, Some(1)),
            "abs" => (Func::Abs, 1, Some(1)),
            "sin" => (Func::Sin, 1, Some(1)),
            "cos" => (Func::Cos, 1, Some(1)),
            "tan" => (Func::Tan, 1, Some(1)),
            "atan2" => (Func::Atan2, 2, Some(2)),
            "exp" => (Func::Exp, 1, Some(1)),
            "ln" => (Func::Ln, 1, Some(1)),
            _ => return None,
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Node {
    Num(f64),
    Slot(usize),
    Neg(Box<Node>),
    Bin(char, Box<Node>, Box<Node>),
    Call(Func, Vec<Node>),
}

/// A compiled expression: symbols are resolved to slot indices of an environment slice.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    root: Node,
    source: String,
    slots: Vec<usize>,
}

impl Expr {
    /// Compiles `src`, resolving each symbol through `resolve` (name → slot index, or an error
    /// message explaining why the name is not available here).
    pub fn compile(
        src: &str,
        resolve: &mut dyn FnMut(&str) -> Result<usize, String>,
    ) -> Result<Expr, ExprError> {
        let tokens = lex(src)?;
        let mut p = Parser {
            tokens: &tokens,
            pos: 0,
            src_len: src.len(),
            resolve,
            slots: Vec::new(),
        };
        let root = p.expr()?;
        if let Some(t) = p.tokens.get(p.pos) {
            return Err(ExprError {
                message: format!("unexpected {}", t.kind.describe()),
                span: t.span.clone(),
            });
        }
        let mut slots = p.slots;
        slots.sort_unstable();
        slots.dedup();
        Ok(Expr {
            root: fold(root),
            source: src.to_string(),
            slots,
        })
    }

    /// Evaluates the expression on an environment (slot values).
    #[inline]
    pub fn eval(&self, env: &[f64]) -> f64 {
        eval(&self.root, env)
    }

    /// The source text.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The slots this expression reads, sorted.
    pub fn slots(&self) -> &[usize] {
        &self.slots
    }

    /// The value when the expression reads no slot.
    pub fn constant_value(&self) -> Option<f64> {
        match self.root {
            Node::Num(v) => Some(v),
            _ => None,
        }
    }

    /// If the expression is a bare symbol, its slot.
    pub fn as_slot(&self) -> Option<usize> {
        match self.root {
            Node::Slot(s) => Some(s),
            _ => None,
        }
    }
}

fn eval(n: &Node, env: &[f64]) -> f64 {
    match n {
        Node::Num(v) => *v,
        Node::Slot(s) => env[*s],
        Node::Neg(a) => -eval(a, env),
        Node::Bin(op, a, b) => {
            let (x, y) = (eval(a, env), eval(b, env));
            match op {
                '+' => x + y,
                '-' => x - y,
                '*' => x * y,
                '/' => x / y,
                _ => x.powf(y),
            }
        }
        Node::Call(f, args) => match f {
            Func::Min => args
                .iter()
                .map(|a| eval(a, env))
                .fold(f64::INFINITY, nan_min),
            Func::Max => args
                .iter()
                .map(|a| eval(a, env))
                .fold(f64::NEG_INFINITY, nan_max),
            Func::Sqrt => eval(&args[0], env).sqrt(),
            Func::Abs => eval(&args[0], env).abs(),
            Func::Sin => eval(&args[0], env).sin(),
            Func::Cos => eval(&args[0], env).cos(),
            Func::Tan => eval(&args[0], env).tan(),
            Func::Atan2 => eval(&args[0], env).atan2(eval(&args[1], env)),
            Func::Exp => eval(&args[0], env).exp(),
            Func::Ln => eval(&args[0], env).ln(),
        },
    }
}

// NaN-propagating min/max: f64::max would hide a NaN (e.g. sqrt of a negative number) behind the
// other argument, which is exactly the silent clamp the policy must not do.
fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Constant folding: sub-trees that read no slot become numbers.
fn fold(n: Node) -> Node {
    let n = match n {
        Node::Neg(a) => Node::Neg(Box::new(fold(*a))),
        Node::Bin(op, a, b) => Node::Bin(op, Box::new(fold(*a)), Box::new(fold(*b))),
        Node::Call(f, args) => Node::Call(f, args.into_iter().map(fold).collect()),
        other => other,
    };
    let is_const = match &n {
        Node::Neg(a) => matches!(**a, Node::Num(_)),
        Node::Bin(_, a, b) => matches!(**a, Node::Num(_)) && matches!(**b, Node::Num(_)),
        Node::Call(_, args) => args.iter().all(|a| matches!(a, Node::Num(_))),
        _ => false,
    };
    if is_const {
        Node::Num(eval(&n, &[]))
    } else {
        n
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Op(char),
    LParen,
    RParen,
    Comma,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Num(v) => format!("number {v}"),
            Tok::Ident(s) => format!("name `{s}`"),
            Tok::Op(c) => format!("operator `{c}`"),
            Tok::LParen => "`(`".into(),
            Tok::RParen => "`)`".into(),
            Tok::Comma => "`,`".into(),
        }
    }
}

struct Token {
    kind: Tok,
    span: std::ops::Range<usize>,
}

fn lex(src: &str) -> Result<Vec<Token>, ExprError> {
    let b = src.as_bytes();
    let mut i = 0;
    let mut out = Vec::new();
    while i < b.len() {
        let c = b[i] as char;
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        let kind = if c.is_ascii_digit() || c == '.' {
            while i < b.len() && ((b[i] as char).is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                let save = i;
                i += 1;
                if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
                    i += 1;
                }
                if i < b.len() && (b[i] as char).is_ascii_digit() {
                    while i < b.len() && (b[i] as char).is_ascii_digit() {
                        i += 1;
                    }
                } else {
                    i = save;
                }
            }
            let text = &src[start..i];
            match text.parse::<f64>() {
                Ok(v) => Tok::Num(v),
                Err(_) => {
                    return Err(ExprError {
                        message: format!("`{text}` is not a number"),
                        span: start..i,
                    });
                }
            }
        } else if c.is_ascii_alphabetic() || c == '_' {
            while i < b.len() && ((b[i] as char).is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            Tok::Ident(src[start..i].to_string())
        } else {
            i += 1;
            match c {
                '+' | '-' | '*' | '/' | '^' => Tok::Op(c),
                '(' => Tok::LParen,
                ')' => Tok::RParen,
                ',' => Tok::Comma,
                _ => {
                    // Report the whole UTF-8 character.
                    let ch = src[start..].chars().next().unwrap_or('?');
                    return Err(ExprError {
                        message: format!("unexpected character `{ch}`"),
                        span: start..start + ch.len_utf8(),
                    });
                }
            }
        };
        out.push(Token {
            kind,
            span: start..i,
        });
    }
    Ok(out)
}

struct Parser<'a> {
    tokens: &'a [Token],
    pos: usize,
    src_len: usize,
    resolve: &'a mut dyn FnMut(&str) -> Result<usize, String>,
    slots: Vec<usize>,
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.tokens.get(self.pos).map(|t| &t.kind)
    }

    fn end_err(&self, what: &str) -> ExprError {
        ExprError {
            message: format!("expression ends early: expected {what}"),
            span: self.src_len..self.src_len,
        }
    }

    fn expr(&mut self) -> Result<Node, ExprError> {
        let mut lhs = self.term()?;
        while let Some(Tok::Op(c @ ('+' | '-'))) = self.peek().cloned() {
            self.pos += 1;
            let rhs = self.term()?;
            lhs = Node::Bin(c, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }

    fn term(&mut self) -> Result<Node, ExprError> {
        let mut lhs = self.unary()?;
        while let Some(Tok::Op(c @ ('*' | '/'))) = self.peek().cloned() {
            self.pos += 1;
            let rhs = self.unary()?;
            lhs = Node::Bin(c, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }

    fn unary(&mut self) -> Result<Node, ExprError> {
        match self.peek() {
            Some(Tok::Op('-')) => {
                self.pos += 1;
                Ok(Node::Neg(Box::new(self.unary()?)))
            }
            Some(Tok::Op('+')) => {
                self.pos += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Node, ExprError> {
        let base = self.atom()?;
        if let Some(Tok::Op('^')) = self.peek() {
            self.pos += 1;
            // Right-associative, and binds tighter than unary minus on its left: -x^2 = -(x^2).
            let exp = self.unary()?;
            return Ok(Node::Bin('^', Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Node, ExprError> {
        let Some(tok) = self.tokens.get(self.pos) else {
            return Err(self.end_err("a number, a name or `(`"));
        };
        let span = tok.span.clone();
        self.pos += 1;
        match &tok.kind {
            Tok::Num(v) => Ok(Node::Num(*v)),
            Tok::LParen => {
                let e = self.expr()?;
                self.expect_rparen(span.start)?;
                Ok(e)
            }
            Tok::Ident(name) => {
                if let Some(Tok::LParen) = self.peek() {
                    let Some((f, min, max)) = Func::lookup(name) else {
                        return Err(ExprError {
                            message: format!(
                                "unknown function `{name}` (known: min, max, sqrt, abs, sin, cos, tan, atan2, exp, ln)"
                            ),
                            span,
                        });
                    };
                    self.pos += 1;
                    let mut args = vec![self.expr()?];
                    while let Some(Tok::Comma) = self.peek() {
                        self.pos += 1;
                        args.push(self.expr()?);
                    }
                    self.expect_rparen(span.start)?;
                    if args.len() < min || max.is_some_and(|m| args.len() > m) {
                        let want = match max {
                            Some(m) if m == min => format!("{min}"),
                            Some(m) => format!("{min} to {m}"),
                            None => format!("at least {min}"),
                        };
                        return Err(ExprError {
                            message: format!(
                                "`{name}` takes {want} argument(s), got {}",
                                args.len()
                            ),
                            span,
                        });
                    }
                    return Ok(Node::Call(f, args));
                }
                if name == "pi" {
                    return Ok(Node::Num(std::f64::consts::PI));
                }
                match (self.resolve)(name) {
                    Ok(slot) => {
                        self.slots.push(slot);
                        Ok(Node::Slot(slot))
                    }
                    Err(message) => Err(ExprError { message, span }),
                }
            }
            other => Err(ExprError {
                message: format!("unexpected {}", other.describe()),
                span,
            }),
        }
    }

    fn expect_rparen(&mut self, open_at: usize) -> Result<(), ExprError> {
        match self.tokens.get(self.pos) {
            Some(Token {
                kind: Tok::RParen, ..
            }) => {
                self.pos += 1;
                Ok(())
            }
            Some(t) => Err(ExprError {
                message: format!("expected `)` or `,`, found {}", t.kind.describe()),
                span: t.span.clone(),
            }),
            None => Err(ExprError {
                message: "unclosed `(`".into(),
                span: open_at..open_at + 1,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn compile(src: &str, names: &[&str]) -> Result<Expr, ExprError> {
        Expr::compile(src, &mut |n: &str| {
            names
                .iter()
                .position(|m| *m == n)
                .ok_or_else(|| format!("unknown name `{n}`"))
        })
    }

    #[test]
    fn arithmetic_and_precedence() {
        let e = compile("1 + 2 * 3 - 4 / 2", &[]).unwrap();
        assert_eq!(e.eval(&[]), 5.0);
        assert_eq!(compile("2/3", &[]).unwrap().eval(&[]), 2.0 / 3.0);
        assert_eq!(compile("-2^2", &[]).unwrap().eval(&[]), -4.0);
        assert_eq!(compile("2^3^2", &[]).unwrap().eval(&[]), 512.0);
        assert_eq!(compile("(1 + 2) * 3", &[]).unwrap().eval(&[]), 9.0);
        assert_eq!(compile("1.5e-3 * 2", &[]).unwrap().eval(&[]), 3e-3);
        assert!((compile("2*pi", &[]).unwrap().eval(&[]) - std::f64::consts::TAU).abs() < 1e-15);
    }

    #[test]
    fn the_papers_p10z_rule_with_nested_calls() {
        let e = compile(
            "max(h_s, sqrt(max(0, l_f^2 - (P10x - l_f)^2)))",
            &["h_s", "l_f", "P10x"],
        )
        .unwrap();
        // Inside the circle: sqrt(0.05² − 0.03²) = 0.04 beats h_s = 0.01.
        assert!((e.eval(&[0.01, 0.05, 0.08]) - 0.04).abs() < 1e-15);
        // Outside the circle the radicand is negative → 0 → h_s.
        assert_eq!(e.eval(&[0.01, 0.05, 0.109]), 0.01);
        assert_eq!(e.slots(), &[0, 1, 2]);
    }

    #[test]
    fn functions_and_constant_folding() {
        let e = compile("max(1, 3, 2) + min(4, -1) + abs(-2) + atan2(0, 1)", &[]).unwrap();
        assert_eq!(e.constant_value(), Some(4.0));
        assert_eq!(compile("x", &["x"]).unwrap().as_slot(), Some(0));
        // A NaN is not hidden by max.
        assert!(compile("max(1, sqrt(-1))", &[]).unwrap().eval(&[]).is_nan());
    }

    #[test]
    fn errors_point_at_the_problem() {
        let e = compile("P5x + l_g", &["P5x"]).unwrap_err();
        assert_eq!(e.span, 6..9);
        assert!(e.message.contains("l_g"));
        let e = compile("maxx(1, 2)", &[]).unwrap_err();
        assert!(e.message.contains("unknown function"));
        let e = compile("max(1)", &[]).unwrap_err();
        assert!(e.message.contains("at least 2"));
        let e = compile("(1 + 2", &[]).unwrap_err();
        assert!(e.message.contains("unclosed"), "{e:?}");
        let e = compile("1 +", &[]).unwrap_err();
        assert!(e.message.contains("ends early"));
        let e = compile("1 2", &[]).unwrap_err();
        assert_eq!(e.span, 2..3);
        let e = compile("1 # 2", &[]).unwrap_err();
        assert_eq!(e.span, 2..3);
        assert!(compile("", &[]).is_err());
    }
}
