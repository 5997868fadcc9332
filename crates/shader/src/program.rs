//! The language-neutral straight-line programs the generator writes (`generated/`), their expression syntax,
//! and a parser for it.
//!
//! A program is a list of statements `name = expr` (a local) or `out[i] = expr` (basis value `i`). An
//! expression is built from decimal constants (the shortest text that round-trips the correctly rounded `f64`),
//! names (`x`, `y`, `z` and earlier locals), `+ - * /`, unary `-`, parentheses and the functions
//! `sqrt(a)`, `max(a, b)` and `ifpos(c, a, b)` (`a` where `c > 0`, else `b`; both sides are evaluated, and
//! neither divides by zero or takes the root of a negative number in the programs). The lobe snippets of
//! [`crate::mixture`] also use `exp`, `log`, `cos`, `sin` and `clamp(a, lo, hi)`.

use core::fmt;

/// One statement of a program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stmt {
    /// `name = expr`: a new local.
    Let(&'static str, &'static str),
    /// `out[index] = expr`: the basis function at `index` (the family's index order).
    Out(u16, &'static str),
}

/// The straight-line program of one family at one degree: direction `(x, y, z)` (unit, in the family's
/// domain) to the `len` basis values.
#[derive(Clone, Copy, Debug)]
pub struct Program {
    /// The family's name (`sfr_core::Family::name`).
    pub family: &'static str,
    /// The degree.
    pub degree: u32,
    /// How many values it computes.
    pub len: usize,
    /// The statements, in order; every output is assigned exactly once.
    pub stmts: &'static [Stmt],
}

/// A binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
}

impl BinOp {
    /// The operator's character.
    pub fn symbol(self) -> char {
        match self {
            BinOp::Add => '+',
            BinOp::Sub => '-',
            BinOp::Mul => '*',
            BinOp::Div => '/',
        }
    }
    fn precedence(self) -> u8 {
        match self {
            BinOp::Add | BinOp::Sub => 1,
            BinOp::Mul | BinOp::Div => 2,
        }
    }
}

/// A built-in function of the expression syntax.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Func {
    /// `sqrt(a)`
    Sqrt,
    /// `max(a, b)`
    Max,
    /// `ifpos(c, a, b)`: `a` if `c > 0`, else `b`.
    IfPos,
    /// `exp(a)` (lobe snippets only).
    Exp,
    /// `log(a)`, the natural logarithm (lobe snippets only).
    Log,
    /// `cos(a)` (lobe snippets only).
    Cos,
    /// `sin(a)` (lobe snippets only).
    Sin,
    /// `clamp(a, lo, hi)` (lobe snippets only).
    Clamp,
}

impl Func {
    fn arity(self) -> usize {
        match self {
            Func::Sqrt | Func::Exp | Func::Log | Func::Cos | Func::Sin => 1,
            Func::Max => 2,
            Func::IfPos | Func::Clamp => 3,
        }
    }
}

/// A parsed expression.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A constant: its decimal text and value.
    Num(&'static str, f64),
    /// A name.
    Var(&'static str),
    /// `-a`
    Neg(Box<Expr>),
    /// `a op b`
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// `f(args)`
    Call(Func, Vec<Expr>),
}

/// Why a program's text could not be parsed (a generator bug, never user input).
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct ParseError {
    /// The expression.
    pub text: &'static str,
    /// Byte offset of the problem.
    pub at: usize,
    /// What was expected.
    pub expected: &'static str,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "expected {} at byte {} of '{}'",
            self.expected, self.at, self.text
        )
    }
}

impl std::error::Error for ParseError {}

struct Parser {
    text: &'static str,
    pos: usize,
}

impl Parser {
    fn err(&self, expected: &'static str) -> ParseError {
        ParseError {
            text: self.text,
            at: self.pos,
            expected,
        }
    }
    fn skip_ws(&mut self) {
        while self.text[self.pos..].starts_with(' ') {
            self.pos += 1;
        }
    }
    fn peek(&mut self) -> Option<char> {
        self.skip_ws();
        self.text[self.pos..].chars().next()
    }
    fn eat(&mut self, c: char) -> bool {
        if self.peek() == Some(c) {
            self.pos += c.len_utf8();
            true
        } else {
            false
        }
    }
    fn sum(&mut self) -> Result<Expr, ParseError> {
        let mut acc = self.product()?;
        loop {
            let op = match self.peek() {
                Some('+') => BinOp::Add,
                Some('-') => BinOp::Sub,
                _ => return Ok(acc),
            };
            self.pos += 1;
            let rhs = self.product()?;
            acc = Expr::Bin(op, Box::new(acc), Box::new(rhs));
        }
    }
    fn product(&mut self) -> Result<Expr, ParseError> {
        let mut acc = self.unary()?;
        loop {
            let op = match self.peek() {
                Some('*') => BinOp::Mul,
                Some('/') => BinOp::Div,
                _ => return Ok(acc),
            };
            self.pos += 1;
            let rhs = self.unary()?;
            acc = Expr::Bin(op, Box::new(acc), Box::new(rhs));
        }
    }
    fn unary(&mut self) -> Result<Expr, ParseError> {
        if self.eat('-') {
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        self.primary()
    }
    fn primary(&mut self) -> Result<Expr, ParseError> {
        match self.peek() {
            Some('(') => {
                self.pos += 1;
                let e = self.sum()?;
                if !self.eat(')') {
                    return Err(self.err("')'"));
                }
                Ok(e)
            }
            Some(c) if c.is_ascii_digit() => {
                let start = self.pos;
                let rest = &self.text[start..];
                let len = rest
                    .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                    .unwrap_or(rest.len());
                // a '-' only belongs to the number right after an 'e'
                let len = rest[..len]
                    .char_indices()
                    .find(|&(i, c)| c == '-' && !rest[..i].ends_with('e'))
                    .map_or(len, |(i, _)| i);
                let text = &self.text[start..start + len];
                let value = text.parse::<f64>().map_err(|_| self.err("a number"))?;
                self.pos += len;
                Ok(Expr::Num(text, value))
            }
            Some(c) if c.is_ascii_alphabetic() || c == '_' => {
                let start = self.pos;
                let rest = &self.text[start..];
                let len = rest
                    .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                    .unwrap_or(rest.len());
                let name = &self.text[start..start + len];
                self.pos += len;
                if self.peek() != Some('(') {
                    return Ok(Expr::Var(name));
                }
                let func = match name {
                    "sqrt" => Func::Sqrt,
                    "max" => Func::Max,
                    "ifpos" => Func::IfPos,
                    "exp" => Func::Exp,
                    "log" => Func::Log,
                    "cos" => Func::Cos,
                    "sin" => Func::Sin,
                    "clamp" => Func::Clamp,
                    _ => return Err(self.err("a function name")),
                };
                self.pos += 1;
                let mut args = vec![self.sum()?];
                while self.eat(',') {
                    args.push(self.sum()?);
                }
                if !self.eat(')') {
                    return Err(self.err("')'"));
                }
                if args.len() != func.arity() {
                    return Err(self.err("the function's number of arguments"));
                }
                Ok(Expr::Call(func, args))
            }
            _ => Err(self.err("a number, a name, '-' or '('")),
        }
    }
}

/// Parses an expression of the neutral syntax.
///
/// ```
/// use sfr_shader::program::{parse, Expr};
/// let e = parse("-0.5 * (z - 1.0)")?;
/// assert!(matches!(e, Expr::Bin(..)));
/// # Ok::<(), sfr_shader::program::ParseError>(())
/// ```
pub fn parse(text: &'static str) -> Result<Expr, ParseError> {
    let mut p = Parser { text, pos: 0 };
    let e = p.sum()?;
    if p.peek().is_some() {
        return Err(p.err("the end"));
    }
    Ok(e)
}

/// How a printer writes the leaves of an expression (constants, names and function calls).
pub(crate) trait Leaves {
    fn num(&self, value: f64) -> String;
    fn var(&self, name: &str) -> String;
    fn call(&self, func: Func, args: &[String]) -> String;
}

/// Renders an expression with the parentheses its tree needs (left-associative; a right operand of equal
/// precedence keeps its parentheses, so the order of floating-point operations is the program's).
pub(crate) fn render(e: &Expr, leaves: &dyn Leaves) -> String {
    fn go(e: &Expr, leaves: &dyn Leaves, parent: u8, right: bool) -> String {
        match e {
            Expr::Num(_, v) => leaves.num(*v),
            Expr::Var(n) => leaves.var(n),
            Expr::Neg(inner) => {
                // `-a * b` is `(-a) * b` in every target language; only a right operand needs parentheses
                let s = format!("-{}", go(inner, leaves, 3, false));
                if right { format!("({s})") } else { s }
            }
            Expr::Bin(op, a, b) => {
                let p = op.precedence();
                let s = format!(
                    "{} {} {}",
                    go(a, leaves, p, false),
                    op.symbol(),
                    go(b, leaves, p, true)
                );
                if p < parent || (p == parent && right) {
                    format!("({s})")
                } else {
                    s
                }
            }
            Expr::Call(f, args) => {
                let args: Vec<String> = args.iter().map(|a| go(a, leaves, 0, false)).collect();
                leaves.call(*f, &args)
            }
        }
    }
    go(e, leaves, 0, false)
}
