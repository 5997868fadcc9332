//! The gradient programs (`gradient.rs`) as Rust for sfr-core: `crates/core/src/generated/{family}_gradient.rs`,
//! behind sfr-core's cargo feature `gradient`.
//!
//! Each file holds, per degree, one evaluator generic over the precision and the lane type (`impl<T: Elem>
//! Body<T> for {Family}Gradient{degree}`, `4 n` functions: value `k` at `4k`, its surface gradient at
//! `4k + 1 ..= 4k + 3`), from the same neutral statements as the shader gradients, so the two agree by
//! construction. Its constants are the `f64` ones, rounded once more by `T::from_f64` in `f32`: the `f32`
//! constants, as `shader::program` asserts for every one. sfr-core runs it on vectors (the batched kernels)
//! and on its one-lane type (the scalar calls). Products that feed a sum are contracted to fused
//! multiply-adds, as in the evaluators (`emit.rs`).

use super::bases::FamilySpec;
use super::gradient::{E, parse, precedence};
use super::shader::{H6_FROM_HBASIS, Stmt, program, select};
use super::{HEADER, MAX_DEGREE};
use std::fmt::Write as _;

/// A constant of the neutral text as an `f64` literal (shortest text that round-trips).
fn literal(text: &str) -> String {
    let v: f64 = text.parse().expect("a numeric literal");
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// `e` as a Rust expression over lane vectors (`V: Lanes<Elem = T>`, constants broadcast with `tok`).
/// Operands are parenthesized where precedence needs it.
fn rust(e: &E) -> String {
    let wrap = |a: &E, min: u8| {
        let s = rust(a);
        if precedence(a) < min {
            format!("({s})")
        } else {
            s
        }
    };
    // a method's receiver: a name, a broadcast constant and a call stand alone
    let recv = |a: &E| {
        let s = rust(a);
        if matches!(a, E::Var(_) | E::Num(_) | E::Call(..)) {
            s
        } else {
            format!("({s})")
        }
    };
    match e {
        E::Num(n) => format!("V::splat(tok, T::from_f64({}))", literal(n)),
        E::Var(v) => v.clone(),
        E::Neg(a) => format!("-{}", wrap(a, 4)),
        E::Bin(op, a, b) => {
            if matches!(op, '+' | '-') {
                // contract a product into the sum
                if let E::Bin('*', p, q) = &**a {
                    let c = if *op == '+' {
                        rust(b)
                    } else {
                        format!("-{}", wrap(b, 4))
                    };
                    return format!("{}.mul_add({}, {c})", recv(p), rust(q));
                }
                if let E::Bin('*', p, q) = &**b {
                    let f = if *op == '+' { "mul_add" } else { "neg_mul_add" };
                    return format!("{}.{f}({}, {})", recv(p), rust(q), rust(a));
                }
            }
            let p = precedence(e);
            let tight = matches!(op, '-' | '/');
            let right = if precedence(b) < p || (tight && precedence(b) == p) {
                format!("({})", rust(b))
            } else {
                rust(b)
            };
            format!("{} {op} {right}", wrap(a, p))
        }
        E::Call(f, args) => match (f.as_str(), args.as_slice()) {
            ("sqrt", [a]) => format!("{}.sqrt()", recv(a)),
            ("max", [a, b]) => format!(
                "V::select({}.gt({}), {}, {})",
                recv(a),
                rust(b),
                rust(a),
                rust(b)
            ),
            ("ifpos", [c, a, b]) => format!(
                "V::select({}.gt(V::splat(tok, T::from_f64(0.0))), {}, {})",
                recv(c),
                rust(a),
                rust(b)
            ),
            (other, _) => panic!("no Rust form for {other}"),
        },
    }
}

/// The gradient program of `spec` at `degree` (`4 n` outputs), without locals that nothing reads.
fn gradient_program(stmts: Vec<Stmt>, len: usize) -> Vec<Stmt> {
    let g = super::gradient::gradient(&stmts, len);
    select(g, &(0..4 * len).collect::<Vec<_>>())
}

/// Whether the statements read the name `v`.
fn reads(stmts: &[Stmt], v: &str) -> bool {
    stmts.iter().any(|s| {
        let (Stmt::Let(_, e) | Stmt::Out(_, e)) = s;
        e.split(|c: char| !c.is_alphanumeric() && c != '_')
            .any(|w| w == v)
    })
}

fn params(stmts: &[Stmt]) -> [String; 3] {
    ["x", "y", "z"].map(|v| {
        if reads(stmts, v) {
            v.to_owned()
        } else {
            format!("_{v}")
        }
    })
}

/// `impl<T: Elem> Body<T> for {ty}`: `4 len` functions, handed to the sink in index order.
fn batch_impl(out: &mut String, ty_name: &str, stmts: &[Stmt], len: usize) {
    let [px, py, pz] = params(stmts);
    let mut body = String::new();
    for s in stmts {
        match s {
            Stmt::Let(n, e) => writeln!(body, "let {n} = {};", rust(&parse(e))).unwrap(),
            Stmt::Out(i, e) => writeln!(body, "out.put({i}, {});", rust(&parse(e))).unwrap(),
        }
    }
    let tok = if body.contains("tok") { "tok" } else { "_tok" };
    writeln!(out, "impl<T: Elem> Body<T> for {ty_name} {{").unwrap();
    writeln!(out, "const N: usize = {};", 4 * len).unwrap();
    writeln!(out, "#[inline(always)]").unwrap();
    writeln!(
        out,
        "fn eval<V: Lanes<Elem = T>, S: Sink<V>>({tok}: V::Token, {px}: V, {py}: V, {pz}: V, out: &mut S) {{"
    )
    .unwrap();
    out.push_str(&body);
    writeln!(out, "}}\n}}").unwrap();
}

/// `sh` -> `Sh`, `makhotkin_modified` -> `MakhotkinModified`.
fn camel(ident: &str) -> String {
    ident
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

/// The batched gradient evaluator's type: `ShGradient8`.
pub fn batch_type(ident: &str, degree: u32) -> String {
    format!("{}Gradient{degree}", camel(ident))
}

/// The text of `{family}_gradient.rs` (for `hbasis` also `h6`'s evaluators).
pub fn family_file(spec: &FamilySpec) -> String {
    let mut out = String::new();
    writeln!(
        out,
        "//! {}: values and surface gradients, straight-line code for degrees 0..={MAX_DEGREE} (the evaluators' programs differentiated by xtask/src/codegen/gradient.rs).",
        spec.title
    )
    .unwrap();
    out.push_str(
        "#![allow(clippy::approx_constant, reason = \"exact expansions; some constants happen to be close to std's\")]\n\
         #![allow(clippy::neg_multiply, reason = \"signs are folded into the emitted constants\")]\n",
    );
    let mut programs: Vec<(String, u32, usize, Vec<Stmt>)> = (0..=MAX_DEGREE)
        .map(|d| {
            let len = (spec.count)(d);
            (
                format!("{}{d}", spec.ident),
                d,
                len,
                gradient_program(program(spec, d), len),
            )
        })
        .collect();
    if spec.ident == "hbasis" {
        programs.push((
            "h6".into(),
            2,
            6,
            gradient_program(select(program(spec, 2), &H6_FROM_HBASIS), 6),
        ));
    }
    out.push_str(
        "/// Batched gradient evaluators: `4 n` functions per direction (value `k` at `4k`, its surface gradient's\n\
         /// `x`, `y`, `z` at `4k + 1 ..= 4k + 3`), handed to a `crate::batch::Sink` in index order.\n\
         pub(crate) mod batch {\n\
         #![allow(unused_parens, reason = \"a parenthesized operand may end up a function argument\")]\n\
         use crate::batch::{Body, Elem, Lanes, Sink, Visit};\n",
    );
    let mut types = Vec::new();
    for (name, degree, len, stmts) in &programs {
        let ty_name = if name == "h6" {
            "H6Gradient".to_owned()
        } else {
            batch_type(spec.ident, *degree)
        };
        writeln!(
            out,
            "/// `{name}`'s values and gradients.\npub(crate) struct {ty_name};"
        )
        .unwrap();
        batch_impl(&mut out, &ty_name, stmts, *len);
        if name != "h6" {
            types.push(ty_name);
        }
    }
    writeln!(
        out,
        "/// Runs `op` with the batched gradient evaluator of `degree` (at most `MAX_DEGREE`).\n\
         pub(crate) fn visit<T, O: Visit<T>>(degree: u32, op: O) -> O::Output where {} {{\nmatch degree {{",
        types
            .iter()
            .map(|t| format!("{t}: Body<T>,"))
            .collect::<String>()
    )
    .unwrap();
    for (d, t) in types.iter().enumerate() {
        writeln!(out, "{d} => op.visit::<{t}>(),").unwrap();
    }
    out.push_str(
        "_ => unreachable!(\"degree {degree} has no generated gradient evaluator\"),\n}\n}\n}\n",
    );
    let file: syn::File = syn::parse_str(&out).unwrap_or_else(|e| {
        panic!(
            "the gradient generator produced invalid Rust for {}: {e}",
            spec.name
        )
    });
    format!("{HEADER}\n{}", prettyplease::unparse(&file))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions_become_lane_code() {
        let r = |t: &str| rust(&parse(t));
        let c = |v: &str| format!("V::splat(tok, T::from_f64({v}))");
        assert_eq!(r("-0.5 * y"), format!("-{} * y", c("0.5")));
        assert_eq!(r("a - (b - c)"), "a - (b - c)");
        assert_eq!(
            r("sqrt(z / (1.0 + z))"),
            format!("(z / ({} + z)).sqrt()", c("1.0"))
        );
        assert_eq!(r("0.1 * z + p"), format!("{}.mul_add(z, p)", c("0.1")));
        assert_eq!(r("p - a * b"), "a.neg_mul_add(b, p)");
        assert_eq!(r("a * b - p"), "a.mul_add(b, -p)");
        assert_eq!(
            r("ifpos(rho2, x * inv, 1.0)"),
            format!("V::select(rho2.gt({}), x * inv, {})", c("0.0"), c("1.0"))
        );
        assert_eq!(literal("0.4886025119029199"), "0.4886025119029199");
        assert_eq!(literal("2"), "2.0");
    }
}
