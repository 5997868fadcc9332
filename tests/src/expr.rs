//! A small infix expression language for transcribed formulas, with an `f64` evaluator.
//!
//! Grammar (recursive descent, one function per level):
//!
//! ```text
//! sum     := product (('+' | '-') product)*
//! product := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := primary ('^' unary)?          right-associative: 2^3^2 = 2^(3^2)
//! primary := number | variable | 'pi' | function '(' sum ')' | '(' sum ')'
//! ```
//!
//! Numbers are decimal (`12`, `0.5`); variables are `x y z theta phi`; the constant is `pi`; the functions are
//! `sqrt sin cos`. `^` binds tighter than unary minus, so `-x^2` is `-(x^2)`, as in mathematics. Multiplication
//! is always explicit: `2x` is an error ("missing operator"), so a transcription cannot silently mean something
//! else. Evaluation is plain `f64` arithmetic: the square root of a negative number is NaN, and so is a
//! non-integer power of a negative number; integer exponents use [`f64::powi`], so `(-2)^3 = -8`.
//!
//! ```
//! use sfr_tests::expr::{Expr, Vars};
//! let e: Expr = "-sqrt(3)*y/(2*sqrt(pi))".parse().unwrap();
//! let v = Vars::from_polar(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2); // y = 1
//! assert!((e.eval(&v) + 3f64.sqrt() / (2.0 * std::f64::consts::PI.sqrt())).abs() < 1e-15);
//! ```

use std::collections::BTreeSet;
use std::fmt;
use std::str::FromStr;

/// A variable of the expression language.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Var {
    /// Cartesian `x = sin θ cos φ`.
    X,
    /// Cartesian `y = sin θ sin φ`.
    Y,
    /// Cartesian `z = cos θ`.
    Z,
    /// Polar angle `θ` from the `+z` axis.
    Theta,
    /// Azimuth `φ` from the `+x` axis.
    Phi,
}

impl Var {
    /// Every variable, in declaration order.
    pub const ALL: [Var; 5] = [Var::X, Var::Y, Var::Z, Var::Theta, Var::Phi];

    /// The name used in expression text.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Var::X => "x",
            Var::Y => "y",
            Var::Z => "z",
            Var::Theta => "theta",
            Var::Phi => "phi",
        }
    }

    /// Whether this is one of the Cartesian variables `x y z`.
    #[must_use]
    pub fn is_cartesian(self) -> bool {
        matches!(self, Var::X | Var::Y | Var::Z)
    }
}

/// A function of the expression language.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Func {
    /// Square root (NaN for negative arguments).
    Sqrt,
    /// Sine.
    Sin,
    /// Cosine.
    Cos,
}

impl Func {
    /// The name used in expression text.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Func::Sqrt => "sqrt",
            Func::Sin => "sin",
            Func::Cos => "cos",
        }
    }

    fn apply(self, v: f64) -> f64 {
        match self {
            Func::Sqrt => v.sqrt(),
            Func::Sin => v.sin(),
            Func::Cos => v.cos(),
        }
    }
}

/// A binary operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^` (power)
    Pow,
}

impl BinOp {
    fn symbol(self) -> char {
        match self {
            BinOp::Add => '+',
            BinOp::Sub => '-',
            BinOp::Mul => '*',
            BinOp::Div => '/',
            BinOp::Pow => '^',
        }
    }

    /// Binding strength for printing: sums 1, products 2, powers 4 (unary minus is 3).
    fn precedence(self) -> u8 {
        match self {
            BinOp::Add | BinOp::Sub => 1,
            BinOp::Mul | BinOp::Div => 2,
            BinOp::Pow => 4,
        }
    }
}

/// A parsed expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A decimal literal.
    Num(f64),
    /// The constant π.
    Pi,
    /// A variable.
    Var(Var),
    /// Unary minus.
    Neg(Box<Expr>),
    /// A binary operation.
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// A function call.
    Call(Func, Box<Expr>),
}

/// Values of the five variables for [`Expr::eval`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vars {
    /// `x`
    pub x: f64,
    /// `y`
    pub y: f64,
    /// `z`
    pub z: f64,
    /// `theta`
    pub theta: f64,
    /// `phi`
    pub phi: f64,
}

impl Vars {
    /// The consistent set of variables for the direction with polar angle `theta` and azimuth `phi`:
    /// `(x, y, z) = (sin θ cos φ, sin θ sin φ, cos θ)`.
    #[must_use]
    pub fn from_polar(theta: f64, phi: f64) -> Self {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        Vars {
            x: st * cp,
            y: st * sp,
            z: ct,
            theta,
            phi,
        }
    }

    /// The consistent set of variables for a unit direction `(x, y, z)`; `phi = atan2(y, x)` (0 at the poles).
    #[must_use]
    pub fn from_direction(x: f64, y: f64, z: f64) -> Self {
        Vars {
            x,
            y,
            z,
            theta: z.clamp(-1.0, 1.0).acos(),
            phi: y.atan2(x),
        }
    }

    /// The value of one variable.
    #[must_use]
    pub fn get(&self, v: Var) -> f64 {
        match v {
            Var::X => self.x,
            Var::Y => self.y,
            Var::Z => self.z,
            Var::Theta => self.theta,
            Var::Phi => self.phi,
        }
    }
}

impl Expr {
    /// Parses expression text; see the [module docs](self) for the grammar.
    ///
    /// # Errors
    /// A [`ParseError`] naming the problem, its column and the offending text.
    pub fn parse(text: &str) -> Result<Expr, ParseError> {
        let mut p = Parser { src: text, pos: 0 };
        let e = p.sum()?;
        p.skip_ws();
        if p.pos < text.len() {
            return Err(p.error_here(if p.peek() == Some(')') {
                "unmatched ')'".to_string()
            } else {
                "unexpected trailing text".to_string()
            }));
        }
        Ok(e)
    }

    /// Evaluates in `f64` arithmetic (NaN for the square root of a negative number).
    #[must_use]
    pub fn eval(&self, v: &Vars) -> f64 {
        match self {
            Expr::Num(n) => *n,
            Expr::Pi => std::f64::consts::PI,
            Expr::Var(var) => v.get(*var),
            Expr::Neg(e) => -e.eval(v),
            Expr::Call(f, e) => f.apply(e.eval(v)),
            Expr::Bin(op, a, b) => {
                let (a, b) = (a.eval(v), b.eval(v));
                match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                    BinOp::Pow => pow(a, b),
                }
            }
        }
    }

    /// The variables the expression mentions.
    #[must_use]
    pub fn variables(&self) -> BTreeSet<Var> {
        let mut out = BTreeSet::new();
        self.collect_vars(&mut out);
        out
    }

    fn collect_vars(&self, out: &mut BTreeSet<Var>) {
        match self {
            Expr::Num(_) | Expr::Pi => {}
            Expr::Var(v) => {
                out.insert(*v);
            }
            Expr::Neg(e) | Expr::Call(_, e) => e.collect_vars(out),
            Expr::Bin(_, a, b) => {
                a.collect_vars(out);
                b.collect_vars(out);
            }
        }
    }

    fn precedence(&self) -> u8 {
        match self {
            Expr::Bin(op, _, _) => op.precedence(),
            Expr::Neg(_) => 3,
            _ => 5,
        }
    }

    fn fmt_prec(&self, f: &mut fmt::Formatter<'_>, min: u8) -> fmt::Result {
        let paren = self.precedence() < min;
        if paren {
            f.write_str("(")?;
        }
        match self {
            Expr::Num(n) => write!(f, "{n}")?,
            Expr::Pi => f.write_str("pi")?,
            Expr::Var(v) => f.write_str(v.name())?,
            Expr::Neg(e) => {
                f.write_str("-")?;
                e.fmt_prec(f, 3)?;
            }
            Expr::Call(func, e) => {
                write!(f, "{}(", func.name())?;
                e.fmt_prec(f, 0)?;
                f.write_str(")")?;
            }
            Expr::Bin(op, a, b) => {
                let p = op.precedence();
                // Left-associative + - * /: the right operand needs parentheses at equal precedence.
                // Right-associative ^: the left operand does, and a negated base does too.
                let (lmin, rmin) = if *op == BinOp::Pow {
                    (p + 1, 3)
                } else {
                    (p, p + 1)
                };
                a.fmt_prec(f, lmin)?;
                write!(f, "{}", op.symbol())?;
                b.fmt_prec(f, rmin)?;
            }
        }
        if paren {
            f.write_str(")")?;
        }
        Ok(())
    }
}

/// `a^b`, with [`f64::powi`] for integer exponents so that negative bases work.
fn pow(a: f64, b: f64) -> f64 {
    if b.fract() == 0.0 && b.abs() <= f64::from(i32::MAX) {
        #[allow(
            clippy::cast_possible_truncation,
            reason = "b is an integer within i32 range"
        )]
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}

impl fmt::Display for Expr {
    /// Prints the expression in the input syntax with the fewest parentheses; the output parses back to an
    /// equal tree.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_prec(f, 0)
    }
}

impl FromStr for Expr {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Expr::parse(s)
    }
}

/// Why expression text did not parse.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// What went wrong, e.g. "unknown name `tan`".
    pub message: String,
    /// Byte offset of the problem in `input`.
    pub offset: usize,
    /// The whole input text.
    pub input: String,
}

impl fmt::Display for ParseError {
    /// The message with the 1-based column, then the input and a caret under the offending text:
    ///
    /// ```text
    /// unknown name `tan` (variables: ...) at column 5
    ///     1 + tan(x)
    ///         ^
    /// ```
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let col = self.input[..self.offset].chars().count();
        writeln!(f, "{} at column {}", self.message, col + 1)?;
        writeln!(f, "    {}", self.input)?;
        write!(f, "    {:col$}^", "")
    }
}

impl std::error::Error for ParseError {}

struct Parser<'a> {
    src: &'a str,
    pos: usize,
}

impl Parser<'_> {
    fn rest(&self) -> &str {
        &self.src[self.pos..]
    }

    fn peek(&self) -> Option<char> {
        self.rest().chars().next()
    }

    fn skip_ws(&mut self) {
        let trimmed = self.rest().trim_start();
        self.pos = self.src.len() - trimmed.len();
    }

    /// The token starting at `pos`, for messages: a number or name as a whole, else one character.
    fn token_at(&self, pos: usize) -> String {
        let rest = &self.src[pos..];
        let Some(c) = rest.chars().next() else {
            return "end of input".into();
        };
        let word: String = if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
            rest.chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '.')
                .collect()
        } else {
            c.to_string()
        };
        format!("`{word}`")
    }

    fn error_at(&self, offset: usize, message: String) -> ParseError {
        ParseError {
            message,
            offset,
            input: self.src.to_string(),
        }
    }

    fn error_here(&self, message: String) -> ParseError {
        let tok = self.token_at(self.pos);
        self.error_at(self.pos, format!("{message}: found {tok}"))
    }

    fn eat(&mut self, c: char) -> bool {
        self.skip_ws();
        if self.peek() == Some(c) {
            self.pos += c.len_utf8();
            true
        } else {
            false
        }
    }

    fn sum(&mut self) -> Result<Expr, ParseError> {
        let mut lhs = self.product()?;
        loop {
            let op = if self.eat('+') {
                BinOp::Add
            } else if self.eat('-') {
                BinOp::Sub
            } else {
                return Ok(lhs);
            };
            let rhs = self.product()?;
            lhs = Expr::Bin(op, Box::new(lhs), Box::new(rhs));
        }
    }

    fn product(&mut self) -> Result<Expr, ParseError> {
        self.skip_ws();
        let mut operand_start = self.pos;
        let mut lhs = self.unary()?;
        loop {
            let op = if self.eat('*') {
                BinOp::Mul
            } else if self.eat('/') {
                BinOp::Div
            } else {
                self.reject_implicit_product(operand_start)?;
                return Ok(lhs);
            };
            self.skip_ws();
            operand_start = self.pos;
            let rhs = self.unary()?;
            lhs = Expr::Bin(op, Box::new(lhs), Box::new(rhs));
        }
    }

    /// After a complete operand (which began at `operand_start`), a number, name or '(' means a missing
    /// operator (e.g. `2x`, `sqrt(3)y`).
    fn reject_implicit_product(&mut self, operand_start: usize) -> Result<(), ParseError> {
        self.skip_ws();
        match self.peek() {
            Some(c) if c.is_ascii_alphanumeric() || c == '(' || c == '.' => {
                let prev = self.src[operand_start..self.pos].trim_end();
                Err(self.error_at(
                    self.pos,
                    format!(
                        "missing operator between `{prev}` and {} (multiplication must be written with '*')",
                        self.token_at(self.pos)
                    ),
                ))
            }
            _ => Ok(()),
        }
    }

    fn unary(&mut self) -> Result<Expr, ParseError> {
        if self.eat('-') {
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        if self.eat('+') {
            return self.unary();
        }
        self.power()
    }

    fn power(&mut self) -> Result<Expr, ParseError> {
        let base = self.primary()?;
        if self.eat('^') {
            let exp = self.unary()?;
            return Ok(Expr::Bin(BinOp::Pow, Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }

    fn primary(&mut self) -> Result<Expr, ParseError> {
        self.skip_ws();
        let start = self.pos;
        match self.peek() {
            None => Err(self.error_at(
                start,
                "unexpected end of input: expected a number, name or '('".into(),
            )),
            Some('(') => {
                self.pos += 1;
                let e = self.sum()?;
                if !self.eat(')') {
                    return Err(self.error_here(format!(
                        "expected ')' to close the '(' at column {}",
                        start + 1
                    )));
                }
                Ok(e)
            }
            Some(c) if c.is_ascii_digit() || c == '.' => self.number(),
            Some(c) if c.is_ascii_alphabetic() => self.name(),
            Some(_) => Err(self.error_here("expected a number, name or '('".into())),
        }
    }

    fn number(&mut self) -> Result<Expr, ParseError> {
        let start = self.pos;
        let len = self
            .rest()
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(self.rest().len());
        let text = &self.src[start..start + len];
        self.pos += len;
        text.parse::<f64>()
            .ok()
            .filter(|_| !text.starts_with('.') && !text.ends_with('.'))
            .map(Expr::Num)
            .ok_or_else(|| self.error_at(start, format!("malformed number `{text}`")))
    }

    fn name(&mut self) -> Result<Expr, ParseError> {
        let start = self.pos;
        let len = self
            .rest()
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(self.rest().len());
        let word = &self.src[start..start + len];
        self.pos += len;
        let var = match word {
            "x" => Some(Var::X),
            "y" => Some(Var::Y),
            "z" => Some(Var::Z),
            "theta" => Some(Var::Theta),
            "phi" => Some(Var::Phi),
            _ => None,
        };
        if let Some(v) = var {
            return Ok(Expr::Var(v));
        }
        if word == "pi" {
            return Ok(Expr::Pi);
        }
        let func = match word {
            "sqrt" => Func::Sqrt,
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            _ => {
                return Err(self.error_at(
                    start,
                    format!(
                        "unknown name `{word}` (variables: x y z theta phi; constant: pi; functions: sqrt sin cos)"
                    ),
                ));
            }
        };
        if !self.eat('(') {
            return Err(self.error_here(format!("expected '(' after the function name `{word}`")));
        }
        let open = self.pos - 1;
        let arg = self.sum()?;
        if !self.eat(')') {
            return Err(self.error_here(format!(
                "expected ')' to close `{word}(` at column {}",
                open + 1
            )));
        }
        Ok(Expr::Call(func, Box::new(arg)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn ev(text: &str, v: &Vars) -> f64 {
        Expr::parse(text).unwrap_or_else(|e| panic!("{e}")).eval(v)
    }

    fn err(text: &str) -> ParseError {
        Expr::parse(text).expect_err(text)
    }

    const V: Vars = Vars {
        x: 0.3,
        y: -0.4,
        z: 0.5,
        theta: 1.1,
        phi: 2.2,
    };

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(ev("1+2*3", &V), 7.0);
        assert_eq!(ev("(1+2)*3", &V), 9.0);
        assert_eq!(ev("8/4/2", &V), 1.0);
        assert_eq!(ev("8-4-2", &V), 2.0);
        assert_eq!(ev("2^3^2", &V), 512.0);
        assert_eq!(ev("-2^2", &V), -4.0);
        assert_eq!(ev("(-2)^2", &V), 4.0);
        assert_eq!(ev("(-2)^3", &V), -8.0);
        assert_eq!(ev("2^-1", &V), 0.5);
        assert_eq!(ev("2*-3", &V), -6.0);
        assert_eq!(ev("--3", &V), 3.0);
        assert_eq!(ev("+3 - -3", &V), 6.0);
        assert_eq!(ev("4^(1/2)", &V), 2.0);
        assert_eq!(ev("4^(3/2)", &V), 8.0);
        assert_eq!(ev(" 1 +\t2 ", &V), 3.0);
        assert_eq!(ev("0.25*4", &V), 1.0);
    }

    #[test]
    fn variables_functions_constants() {
        assert_eq!(ev("x", &V), 0.3);
        assert_eq!(ev("y", &V), -0.4);
        assert_eq!(ev("z", &V), 0.5);
        assert_eq!(ev("theta", &V), 1.1);
        assert_eq!(ev("phi", &V), 2.2);
        assert_eq!(ev("pi", &V), PI);
        assert_eq!(ev("sqrt(2*pi)", &V), (2.0 * PI).sqrt());
        assert_eq!(ev("sin(theta/2)^2", &V), (0.55f64).sin().powi(2));
        assert_eq!(ev("cos(2*phi)", &V), (4.4f64).cos());
        assert!(ev("sqrt(8*y)", &V).is_nan());
        assert!(ev("(-8)^(1/2)", &V).is_nan());
        let e = Expr::parse("sqrt(x^2+y^2)*cos(theta)-phi").unwrap();
        assert_eq!(
            e.variables().into_iter().collect::<Vec<_>>(),
            vec![Var::X, Var::Y, Var::Theta, Var::Phi]
        );
        assert!(Expr::parse("1/sqrt(2*pi)").unwrap().variables().is_empty());
    }

    #[test]
    fn seed_style_expressions() {
        // sh (1,-1), both columns, at a direction: they agree.
        let v = Vars::from_polar(0.7, 1.9);
        let c = ev("-sqrt(3)*y/(2*sqrt(pi))", &v);
        let p = ev("-sqrt(3)*sin(phi)*sin(theta)/(2*sqrt(pi))", &v);
        assert!((c - p).abs() < 1e-15, "{c} {p}");
        // hsh (3,3) with half-integer powers written as sqrt of cubes and as ^(3/2).
        let a = ev("sqrt(z^3)/sqrt((z+1)^3)", &v);
        let b = ev("z^(3/2)/(z+1)^(3/2)", &v);
        assert!((a - b).abs() < 1e-15, "{a} {b}");
    }

    #[test]
    fn vars_from_direction_round_trip() {
        let v = Vars::from_polar(0.9, -2.0);
        let w = Vars::from_direction(v.x, v.y, v.z);
        assert!((w.theta - 0.9).abs() < 1e-12 && (w.phi + 2.0).abs() < 1e-12);
    }

    #[test]
    fn display_round_trips() {
        for text in [
            "-sqrt(15)*y*(z+sqrt(2)*z-1)*sqrt(2*sqrt(2)*z+3*z+1)/(2*sqrt(2*pi)*sqrt(1+z))",
            "2^3^2",
            "(2^3)^2",
            "-x^2",
            "(-x)^2",
            "x^-2",
            "1-(2-3)",
            "1/(2/3)",
            "1/(2*3)",
            "-(1+x)",
            "--x",
            "x-(-1)",
            "sin(theta/2)^4",
            "(z+1)^(3/2)",
        ] {
            let e = Expr::parse(text).unwrap();
            let printed = e.to_string();
            let back =
                Expr::parse(&printed).unwrap_or_else(|err| panic!("{text} -> {printed}: {err}"));
            assert_eq!(back, e, "{text} -> {printed}");
        }
        assert_eq!(Expr::parse("((x))*((2))").unwrap().to_string(), "x*2");
        assert_eq!(Expr::parse("(2^3)^2").unwrap().to_string(), "(2^3)^2");
        assert_eq!(Expr::parse("1-(2-3)").unwrap().to_string(), "1-(2-3)");
        assert_eq!(Expr::parse("(1-2)-3").unwrap().to_string(), "1-2-3");
    }

    #[test]
    fn errors_name_the_offending_text() {
        let e = err("2x");
        assert!(
            e.message.contains("missing operator between `2` and `x`"),
            "{e}"
        );
        assert_eq!(e.offset, 1);
        let e = err("sqrt(3)y");
        assert!(
            e.message
                .contains("missing operator between `sqrt(3)` and `y`"),
            "{e}"
        );
        let e = err("sqrt(3) (x)");
        assert!(e.message.contains("missing operator"), "{e}");
        let e = err("tan(x)");
        assert!(e.message.contains("unknown name `tan`"), "{e}");
        assert_eq!(e.offset, 0);
        let e = err("varphi");
        assert!(e.message.contains("unknown name `varphi`"), "{e}");
        let e = err("sqrt 2");
        assert!(
            e.message
                .contains("expected '(' after the function name `sqrt`"),
            "{e}"
        );
        let e = err("(1+2");
        assert!(
            e.message.contains("expected ')'") && e.message.contains("end of input"),
            "{e}"
        );
        let e = err("sqrt(1+2");
        assert!(e.message.contains("to close `sqrt(`"), "{e}");
        let e = err("1+2)");
        assert!(e.message.contains("unmatched ')'"), "{e}");
        assert_eq!(e.offset, 3);
        let e = err("1+");
        assert!(e.message.contains("unexpected end of input"), "{e}");
        let e = err("1 $ 2");
        assert!(
            e.message.contains("unexpected trailing text: found `$`"),
            "{e}"
        );
        let e = err("2*#");
        assert!(e.message.contains("found `#`"), "{e}");
        let e = err("1.2.3");
        assert!(e.message.contains("malformed number `1.2.3`"), "{e}");
        let e = err("");
        assert!(e.message.contains("unexpected end of input"), "{e}");
        // The rendered message quotes the input and puts a caret under the problem.
        let shown = err("1 + tan(x)").to_string();
        let lines: Vec<&str> = shown.lines().collect();
        assert!(lines[0].ends_with("at column 5"), "{shown}");
        assert_eq!(lines[1], "    1 + tan(x)");
        assert_eq!(lines[2], "        ^");
    }
}
