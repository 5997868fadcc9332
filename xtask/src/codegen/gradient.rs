//! Gradients of the neutral straight-line programs by forward-mode differentiation, statement by statement.
//!
//! Every local `v = e` of a program gains the locals `v_gx`, `v_gy`, `v_gz` (`∂v/∂x`, `∂v/∂y`, `∂v/∂z`, those
//! that are not identically zero) from the derivatives of `e` by the rules of sums, products, quotients, `sqrt`,
//! `max` (the derivative of the larger argument) and `ifpos` (of the branch taken). The result is the gradient of
//! the program's own extension of the basis function off the sphere; the program then projects it onto the
//! tangent plane, `g - (g · d) d` at the unit direction `d = (x, y, z)`, which is the surface gradient whatever the
//! extension (`docs/SHADERS.md`, "Gradients"). Outputs `4k .. 4k + 3` of the gradient program are value `k` and
//! its surface gradient's `x`, `y`, `z`.

use super::shader::Stmt;
use std::collections::BTreeMap;

/// A parsed neutral expression.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum E {
    Num(String),
    Var(String),
    Neg(Box<E>),
    Bin(char, Box<E>, Box<E>),
    Call(String, Vec<E>),
}

struct Parser<'a> {
    s: &'a [u8],
    at: usize,
}

impl Parser<'_> {
    fn skip(&mut self) {
        while self.at < self.s.len() && self.s[self.at] == b' ' {
            self.at += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.skip();
        self.s.get(self.at).copied()
    }
    fn expect(&mut self, c: u8) {
        assert_eq!(
            self.peek(),
            Some(c),
            "expected '{}' at {}",
            c as char,
            self.at
        );
        self.at += 1;
    }
    fn sum(&mut self) -> E {
        let mut e = self.product();
        while let Some(c @ (b'+' | b'-')) = self.peek() {
            self.at += 1;
            e = E::Bin(c as char, Box::new(e), Box::new(self.product()));
        }
        e
    }
    fn product(&mut self) -> E {
        let mut e = self.unary();
        while let Some(c @ (b'*' | b'/')) = self.peek() {
            self.at += 1;
            e = E::Bin(c as char, Box::new(e), Box::new(self.unary()));
        }
        e
    }
    fn unary(&mut self) -> E {
        if self.peek() == Some(b'-') {
            self.at += 1;
            return E::Neg(Box::new(self.unary()));
        }
        self.atom()
    }
    fn atom(&mut self) -> E {
        match self.peek() {
            Some(b'(') => {
                self.at += 1;
                let e = self.sum();
                self.expect(b')');
                e
            }
            Some(c) if c.is_ascii_digit() => {
                let start = self.at;
                while self.at < self.s.len()
                    && (self.s[self.at].is_ascii_alphanumeric()
                        || self.s[self.at] == b'.'
                        || (matches!(self.s[self.at], b'+' | b'-')
                            && matches!(self.s[self.at - 1], b'e' | b'E')))
                {
                    self.at += 1;
                }
                E::Num(String::from_utf8_lossy(&self.s[start..self.at]).into_owned())
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let start = self.at;
                while self.at < self.s.len()
                    && (self.s[self.at].is_ascii_alphanumeric() || self.s[self.at] == b'_')
                {
                    self.at += 1;
                }
                let name = String::from_utf8_lossy(&self.s[start..self.at]).into_owned();
                if self.peek() == Some(b'(') {
                    self.at += 1;
                    let mut args = vec![self.sum()];
                    while self.peek() == Some(b',') {
                        self.at += 1;
                        args.push(self.sum());
                    }
                    self.expect(b')');
                    E::Call(name, args)
                } else {
                    E::Var(name)
                }
            }
            other => panic!("unexpected {other:?} at {}", self.at),
        }
    }
}

pub(crate) fn parse(text: &str) -> E {
    let mut p = Parser {
        s: text.as_bytes(),
        at: 0,
    };
    let e = p.sum();
    assert_eq!(p.peek(), None, "trailing text in '{text}'");
    e
}

pub(crate) fn precedence(e: &E) -> u8 {
    match e {
        E::Bin('+' | '-', ..) => 1,
        E::Bin(..) => 2,
        E::Neg(_) => 3,
        _ => 4,
    }
}

/// Neutral text with the parentheses precedence needs (the right operand of `-` and `/` also at equal
/// precedence).
fn text(e: &E) -> String {
    match e {
        E::Num(n) => n.clone(),
        E::Var(v) => v.clone(),
        E::Neg(a) => {
            let inner = text(a);
            if precedence(a) < 3 || inner.starts_with('-') {
                format!("-({inner})")
            } else {
                format!("-{inner}")
            }
        }
        E::Bin(op, a, b) => {
            let p = precedence(e);
            let left = if precedence(a) < p {
                format!("({})", text(a))
            } else {
                text(a)
            };
            let tight = matches!(op, '-' | '/');
            let right = if precedence(b) < p || (tight && precedence(b) == p) {
                format!("({})", text(b))
            } else {
                text(b)
            };
            format!("{left} {op} {right}")
        }
        E::Call(f, args) => format!(
            "{f}({})",
            args.iter().map(text).collect::<Vec<_>>().join(", ")
        ),
    }
}

fn num(v: &str) -> E {
    E::Num(v.to_owned())
}

fn bin(op: char, a: E, b: E) -> E {
    E::Bin(op, Box::new(a), Box::new(b))
}

/// `a * b`, with a factor 1 dropped.
fn mul(a: E, b: E) -> E {
    match (&a, &b) {
        (E::Num(n), _) if n == "1.0" => b,
        (_, E::Num(n)) if n == "1.0" => a,
        _ => bin('*', a, b),
    }
}

/// `a + b` of optional terms (`None` is zero).
fn add(a: Option<E>, b: Option<E>) -> Option<E> {
    match (a, b) {
        (Some(a), Some(b)) => Some(bin('+', a, b)),
        (a, None) => a,
        (None, b) => b,
    }
}

/// `a - b` of optional terms.
fn sub(a: Option<E>, b: Option<E>) -> Option<E> {
    match (a, b) {
        (Some(a), Some(b)) => Some(bin('-', a, b)),
        (a, None) => a,
        (None, Some(b)) => Some(E::Neg(Box::new(b))),
    }
}

const AXES: [&str; 3] = ["gx", "gy", "gz"];

/// The derivative of `e` along axis `j`; `None` where it is identically zero. `known` holds the locals whose
/// derivative along `j` is not zero.
fn derive(e: &E, j: usize, known: &BTreeMap<String, [bool; 3]>) -> Option<E> {
    match e {
        E::Num(_) => None,
        E::Var(v) => match v.as_str() {
            "x" | "y" | "z" => (["x", "y", "z"][j] == v).then(|| num("1.0")),
            _ => known
                .get(v)
                .is_some_and(|d| d[j])
                .then(|| E::Var(format!("{v}_{}", AXES[j]))),
        },
        E::Neg(a) => derive(a, j, known).map(|d| E::Neg(Box::new(d))),
        E::Bin('+', a, b) => add(derive(a, j, known), derive(b, j, known)),
        E::Bin('-', a, b) => sub(derive(a, j, known), derive(b, j, known)),
        E::Bin('*', a, b) => add(
            derive(a, j, known).map(|da| mul(da, (**b).clone())),
            derive(b, j, known).map(|db| mul((**a).clone(), db)),
        ),
        E::Bin('/', a, b) => {
            // (a / b)' = (a' - (a / b) b') / b
            let (da, db) = (derive(a, j, known), derive(b, j, known));
            let quotient = bin('/', (**a).clone(), (**b).clone());
            sub(da, db.map(|db| mul(quotient, db))).map(|n| bin('/', n, (**b).clone()))
        }
        E::Call(f, args) => match (f.as_str(), args.as_slice()) {
            ("sqrt", [a]) => derive(a, j, known).map(|da| {
                bin(
                    '/',
                    mul(num("0.5"), da),
                    E::Call("sqrt".into(), vec![a.clone()]),
                )
            }),
            ("max", [a, b]) => {
                let (da, db) = (derive(a, j, known), derive(b, j, known));
                (da.is_some() || db.is_some()).then(|| {
                    E::Call(
                        "ifpos".into(),
                        vec![
                            bin('-', a.clone(), b.clone()),
                            da.unwrap_or_else(|| num("0.0")),
                            db.unwrap_or_else(|| num("0.0")),
                        ],
                    )
                })
            }
            ("ifpos", [c, a, b]) => {
                let (da, db) = (derive(a, j, known), derive(b, j, known));
                (da.is_some() || db.is_some()).then(|| {
                    E::Call(
                        "ifpos".into(),
                        vec![
                            c.clone(),
                            da.unwrap_or_else(|| num("0.0")),
                            db.unwrap_or_else(|| num("0.0")),
                        ],
                    )
                })
            }
            (other, _) => panic!("no derivative rule for {other}"),
        },
        E::Bin(op, ..) => panic!("unknown operator {op}"),
    }
}

/// The gradient program of a program with `len` outputs: `4 len` outputs, value and surface gradient of each.
pub fn gradient(stmts: &[Stmt], len: usize) -> Vec<Stmt> {
    let mut known: BTreeMap<String, [bool; 3]> = BTreeMap::new();
    let mut out = Vec::new();
    let mut outputs: Vec<Option<(String, [Option<String>; 3])>> = vec![None; len];
    for s in stmts {
        match s {
            Stmt::Let(name, e) => {
                assert!(
                    !AXES.iter().any(|a| name.ends_with(&format!("_{a}"))),
                    "the local {name} would collide with a derivative's name"
                );
                out.push(Stmt::Let(name.clone(), e.clone()));
                let parsed = parse(e);
                let mut nonzero = [false; 3];
                for (j, axis) in AXES.iter().enumerate() {
                    if let Some(d) = derive(&parsed, j, &known) {
                        out.push(Stmt::Let(format!("{name}_{axis}"), text(&d)));
                        nonzero[j] = true;
                    }
                }
                known.insert(name.clone(), nonzero);
            }
            Stmt::Out(k, e) => {
                let parsed = parse(e);
                let grads = [0, 1, 2].map(|j| derive(&parsed, j, &known).map(|d| text(&d)));
                outputs[*k] = Some((e.clone(), grads));
            }
        }
    }
    for (k, o) in outputs.into_iter().enumerate() {
        let (value, grads) = o.expect("every output is assigned");
        out.push(Stmt::Out(4 * k, value));
        if grads.iter().all(Option::is_none) {
            for j in 0..3 {
                out.push(Stmt::Out(4 * k + 1 + j, "0.0".into()));
            }
            continue;
        }
        // g - (g · d) d
        let g: Vec<String> = grads
            .iter()
            .enumerate()
            .map(|(j, g)| {
                let name = format!("o{k}_{}", AXES[j]);
                out.push(Stmt::Let(
                    name.clone(),
                    g.clone().unwrap_or_else(|| "0.0".into()),
                ));
                name
            })
            .collect();
        let dot = format!("o{k}_gd");
        out.push(Stmt::Let(
            dot.clone(),
            format!("{} * x + {} * y + {} * z", g[0], g[1], g[2]),
        ));
        for (j, axis) in ["x", "y", "z"].iter().enumerate() {
            out.push(Stmt::Out(
                4 * k + 1 + j,
                format!("{} - {dot} * {axis}", g[j]),
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_and_keeps_precedence() {
        for t in [
            "sqrt(z / (1.0 + z))",
            "-0.5 * y",
            "(2.0 * z - 1.5) * p1_0 - 0.25",
            "a - (b - c)",
            "a / (b * c)",
            "ifpos(rho2, x * inv, 1.0)",
            "1.5e-7 * z",
        ] {
            assert_eq!(text(&parse(t)), t);
        }
    }

    #[test]
    fn derivatives_follow_the_rules() {
        let known = BTreeMap::from([("p".to_owned(), [false, false, true])]);
        let d = |t: &str, j| derive(&parse(t), j, &known).map(|e| text(&e));
        assert_eq!(
            d("3.0 * z * p", 2).as_deref(),
            Some("3.0 * p + 3.0 * z * p_gz")
        );
        assert_eq!(d("3.0 * z * p", 0), None);
        assert_eq!(d("x * x - y * y", 0).as_deref(), Some("x + x"));
        assert_eq!(d("sqrt(z)", 2).as_deref(), Some("0.5 / sqrt(z)"));
        assert_eq!(d("1.0 / z", 2).as_deref(), Some("-(1.0 / z) / z"));
        assert_eq!(
            d("max(z, 0.0)", 2).as_deref(),
            Some("ifpos(z - 0.0, 1.0, 0.0)")
        );
    }

    #[test]
    fn the_gradient_program_projects_onto_the_tangent_plane() {
        let stmts = vec![
            Stmt::Let("p".into(), "2.0 * z".into()),
            Stmt::Out(0, "0.5".into()),
            Stmt::Out(1, "p".into()),
        ];
        let g = gradient(&stmts, 2);
        assert!(g.contains(&Stmt::Let("p_gz".into(), "2.0".into())));
        assert!(g.contains(&Stmt::Out(1, "0.0".into())));
        assert!(g.contains(&Stmt::Out(7, "o1_gz - o1_gd * z".into())));
    }
}
