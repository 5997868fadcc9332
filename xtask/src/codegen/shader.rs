//! The language-neutral straight-line programs behind `sfr-shader` (`crates/shader/src/generated/`): the
//! statements of each family's scalar `f64` evaluator ([`emit::scalar_statements`]), translated token by token
//! into a tiny C-like syntax (`docs/SHADERS.md`) and written as `&'static [Stmt]` tables. Nothing is
//! re-derived: the chains, the folded constants and the order of operations are those of the Rust code.
//!
//! Constants are the `f64` evaluator's literals (shortest round-trip text of the correctly rounded `f64`). The
//! shader printers round them once more to `f32`; [`files`] checks, constant by constant, that this equals the
//! `f32` evaluator's correctly rounded literal at the same place, so the shaders' `f32` constants are the Rust
//! `f32` code's.

use super::bases::FamilySpec;
use super::emit::{self, Prec};
use proc_macro2::{Delimiter, Literal, TokenStream, TokenTree};
use quote::quote;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Where the tables go, relative to the workspace root.
pub const DIR: &str = "crates/shader/src/generated";

/// `h6`'s functions, as positions in `hbasis` degree 2 (the order of `Family::H6`).
pub(crate) const H6_FROM_HBASIS: [usize; 6] = [0, 1, 2, 3, 4, 8];

/// One neutral statement: a local (`name = expr`) or an output (`out[index] = expr`).
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    Let(String, String),
    Out(usize, String),
}

/// The statement expected for the pole rule of `Azimuth::Unit` (emit.rs), and its neutral form: the same
/// operations (`1 / sqrt(rho2)`, then `x * inv`, `y * inv`) with φ = 0 where `rho2` is not positive.
const POLE_RUST: &str = "let (xs , ys) = if rho2 > 0.0 { let inv = 1.0 / rho2 . sqrt () ; (x * inv , y * inv) } else { (1.0 , 0.0) }";

fn pole_neutral() -> Vec<Stmt> {
    vec![
        Stmt::Let("inv".into(), "1.0 / sqrt(ifpos(rho2, rho2, 1.0))".into()),
        Stmt::Let("xs".into(), "ifpos(rho2, x * inv, 1.0)".into()),
        Stmt::Let("ys".into(), "ifpos(rho2, y * inv, 0.0)".into()),
    ]
}

/// An expression's tokens as neutral text, collecting the literals it meets. `x.sqrt()` becomes `sqrt(x)`.
fn expr_text(tokens: TokenStream, literals: &mut Vec<String>) -> String {
    let mut items: Vec<String> = Vec::new();
    let mut iter = tokens.into_iter().peekable();
    while let Some(tt) = iter.next() {
        match tt {
            TokenTree::Ident(i) => items.push(i.to_string()),
            TokenTree::Literal(l) => {
                let text = l.to_string();
                assert!(
                    text.parse::<f64>().is_ok() && text.contains('.'),
                    "unexpected literal {text}"
                );
                literals.push(text.clone());
                items.push(text);
            }
            TokenTree::Group(g) if g.delimiter() == Delimiter::Parenthesis => {
                let inner = expr_text(g.stream(), literals);
                items.push(format!("({inner})"));
            }
            TokenTree::Punct(p) if p.as_char() == '.' => {
                let method = iter.next().map(|t| t.to_string());
                let args = iter.next().map(|t| t.to_string());
                assert_eq!(
                    (method.as_deref(), args.as_deref()),
                    (Some("sqrt"), Some("()")),
                    "the only method call the scalar code has is .sqrt()"
                );
                let base = items.pop().expect("a receiver before .sqrt()");
                let base = base
                    .strip_prefix('(')
                    .and_then(|b| b.strip_suffix(')'))
                    .map_or(base.clone(), str::to_owned);
                items.push(format!("sqrt({base})"));
            }
            TokenTree::Punct(p) if "+-*/".contains(p.as_char()) => {
                items.push(p.as_char().to_string())
            }
            other => panic!("unexpected token {other} in an expression"),
        }
    }
    // join with spaces, a unary minus (first, or after an operator) written against its operand
    let mut out = String::new();
    let mut prev_op = true;
    let mut glue = false;
    for item in items {
        let is_op = ["+", "-", "*", "/"].contains(&item.as_str());
        if !out.is_empty() && !glue {
            out.push(' ');
        }
        glue = is_op && item == "-" && prev_op;
        out.push_str(&item);
        prev_op = is_op;
    }
    out
}

/// Splits a statement list into statements at top-level `;` and translates each.
fn translate(stmts: &[TokenStream], literals: &mut Vec<String>) -> Vec<Stmt> {
    let mut out = Vec::new();
    for stmt in stmts {
        let mut current: Vec<TokenTree> = Vec::new();
        for tt in stmt.clone() {
            if matches!(&tt, TokenTree::Punct(p) if p.as_char() == ';') {
                out.extend(one(std::mem::take(&mut current), literals));
            } else {
                current.push(tt);
            }
        }
        assert!(current.is_empty(), "statement without ';'");
    }
    out
}

fn one(tokens: Vec<TokenTree>, literals: &mut Vec<String>) -> Vec<Stmt> {
    let head: Vec<String> = tokens.iter().take(4).map(ToString::to_string).collect();
    match head
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .as_slice()
    {
        ["let", "(xs , ys)", ..] => {
            let text: TokenStream = tokens.into_iter().collect();
            assert_eq!(
                text.to_string(),
                POLE_RUST,
                "the pole rule changed in emit.rs"
            );
            literals.extend(["1.0", "1.0", "0.0"].map(String::from));
            pole_neutral()
        }
        ["let", name, "=", ..] => {
            let name = (*name).to_owned();
            let rhs: TokenStream = tokens.into_iter().skip(3).collect();
            vec![Stmt::Let(name, expr_text(rhs, literals))]
        }
        ["out", index, "=", ..] => {
            let index: usize = index
                .trim_start_matches('[')
                .trim_end_matches(']')
                .trim()
                .parse()
                .expect("out[index]");
            let rhs: TokenStream = tokens.into_iter().skip(3).collect();
            vec![Stmt::Out(index, expr_text(rhs, literals))]
        }
        other => panic!("unexpected statement {other:?}"),
    }
}

/// The neutral program of `spec` at `degree`, after checking that every `f64` constant rounds to the `f32`
/// evaluator's constant at the same place.
pub(crate) fn program(spec: &FamilySpec, degree: u32) -> Vec<Stmt> {
    let mut lit64 = Vec::new();
    let mut lit32 = Vec::new();
    let stmts = translate(
        &emit::scalar_statements(spec, degree, Prec::F64),
        &mut lit64,
    );
    let stmts32 = translate(
        &emit::scalar_statements(spec, degree, Prec::F32),
        &mut lit32,
    );
    assert_eq!(
        stmts.len(),
        stmts32.len(),
        "{} {degree}: f32 and f64 programs differ in shape",
        spec.name
    );
    assert_eq!(lit64.len(), lit32.len());
    for (a, b) in lit64.iter().zip(&lit32) {
        let (a, b): (f64, f32) = (a.parse().expect("f64"), b.parse().expect("f32"));
        assert_eq!(
            a as f32, b,
            "{} {degree}: the f64 constant {a} does not round to the f32 constant {b}",
            spec.name
        );
    }
    stmts
}

/// Drops outputs not in `keep` (renumbered to their position in it) and the locals nothing uses any more.
pub(crate) fn select(stmts: Vec<Stmt>, keep: &[usize]) -> Vec<Stmt> {
    let stmts: Vec<Stmt> = stmts
        .into_iter()
        .filter_map(|s| match s {
            Stmt::Out(i, e) => keep
                .iter()
                .position(|&k| k == i)
                .map(|pos| Stmt::Out(pos, e)),
            s => Some(s),
        })
        .collect();
    let words = |e: &str| -> Vec<String> {
        e.split(|c: char| !c.is_alphanumeric() && c != '_')
            .filter(|w| !w.is_empty())
            .map(str::to_owned)
            .collect()
    };
    let mut live: BTreeSet<String> = BTreeSet::new();
    let mut kept = Vec::new();
    for s in stmts.into_iter().rev() {
        let keep = match &s {
            Stmt::Out(..) => true,
            Stmt::Let(name, _) => live.contains(name),
        };
        if keep {
            let (Stmt::Out(_, e) | Stmt::Let(_, e)) = &s;
            live.extend(words(e));
            kept.push(s);
        }
    }
    kept.reverse();
    kept
}

fn stmt_tokens(s: &Stmt) -> TokenStream {
    match s {
        Stmt::Let(name, e) => quote!(Stmt::Let(#name, #e)),
        Stmt::Out(i, e) => {
            let i = Literal::u16_unsuffixed(u16::try_from(*i).expect("index fits u16"));
            quote!(Stmt::Out(#i, #e))
        }
    }
}

/// One table file: `PROGRAMS`, the programs of `name` at `degrees` (in order), and `GRADIENTS`, their gradient
/// programs ([`super::gradient`]: value and surface gradient of every function).
fn table_file(name: &str, title: &str, programs: &[(u32, usize, Vec<Stmt>)]) -> String {
    let doc = format!(
        " {title}: language-neutral straight-line programs (`docs/SHADERS.md`), degrees {}.",
        programs
            .iter()
            .map(|p| p.0.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let item = |degree: u32, len: usize, stmts: &[Stmt], suffix: &str, what: &str| {
        let lets = stmts.iter().filter(|s| matches!(s, Stmt::Let(..))).count();
        let doc = format!(" {name} up to degree {degree}{what}: {len} values, {lets} locals.");
        let body = stmts.iter().map(stmt_tokens);
        let len = Literal::usize_unsuffixed(len);
        let ident = proc_macro2::Ident::new(
            &format!("{}{degree}{suffix}", name.replace('-', "_").to_uppercase()),
            proc_macro2::Span::call_site(),
        );
        let deg = Literal::u32_unsuffixed(degree);
        let tokens = quote! {
            #[doc = #doc]
            const #ident: Program = Program { family: #name, degree: #deg, len: #len, stmts: &[#(#body),*] };
        };
        (ident, tokens)
    };
    let (mut names, mut gradient_names, mut items) = (Vec::new(), Vec::new(), Vec::new());
    for (degree, len, stmts) in programs {
        let (ident, tokens) = item(*degree, *len, stmts, "", "");
        names.push(ident);
        items.push(tokens);
        let g = super::gradient::gradient(stmts, *len);
        let (ident, tokens) = item(
            *degree,
            4 * len,
            &g,
            "_GRADIENT",
            ", values and surface gradients",
        );
        gradient_names.push(ident);
        items.push(tokens);
    }
    let n = Literal::usize_unsuffixed(programs.len());
    super::format(quote! {
        #![doc = #doc]
        use super::{Program, Stmt};
        #(#items)*
        /// The programs, by increasing degree.
        pub(crate) static PROGRAMS: [Program; #n] = [#(#names),*];
        /// Their gradient programs: outputs `4k .. 4k + 3` are value `k` and its surface gradient.
        pub(crate) static GRADIENTS: [Program; #n] = [#(#gradient_names),*];
    })
}

fn mod_file(names: &[(String, String)]) -> String {
    let mods: Vec<proc_macro2::Ident> = names
        .iter()
        .map(|(_, m)| proc_macro2::Ident::new(m, proc_macro2::Span::call_site()))
        .collect();
    let family_names: Vec<&str> = names.iter().map(|(n, _)| n.as_str()).collect();
    super::format(quote! {
        //! The generator's straight-line programs of every family, as data for the shader printers.
        pub(crate) use crate::program::{Program, Stmt};
        #(mod #mods;)*
        /// The programs of the family named `name` (`Family::name`), by increasing degree.
        pub(crate) fn programs(name: &str) -> Option<&'static [Program]> {
            match name {
                #(#family_names => Some(&#mods::PROGRAMS),)*
                _ => None,
            }
        }
        /// The gradient programs of the family named `name`, by increasing degree.
        pub(crate) fn gradients(name: &str) -> Option<&'static [Program]> {
            match name {
                #(#family_names => Some(&#mods::GRADIENTS),)*
                _ => None,
            }
        }
    })
}

/// The table files by path relative to the workspace root.
pub fn files(specs: &[FamilySpec]) -> BTreeMap<PathBuf, String> {
    let dir = Path::new(DIR);
    let mut out = BTreeMap::new();
    let mut names = Vec::new();
    for spec in specs {
        let programs: Vec<(u32, usize, Vec<Stmt>)> = (0..=super::MAX_DEGREE)
            .map(|d| (d, (spec.count)(d), program(spec, d)))
            .collect();
        out.insert(
            dir.join(format!("{}.rs", spec.ident)),
            table_file(spec.name, spec.title, &programs),
        );
        names.push((spec.name.to_owned(), spec.ident.to_owned()));
        if spec.name == "hbasis" {
            let h4 = vec![(1, 4, program(spec, 1))];
            let h6 = vec![(2, 6, select(program(spec, 2), &H6_FROM_HBASIS))];
            out.insert(
                dir.join("h4.rs"),
                table_file(
                    "h4",
                    "The original H basis of Habel and Wimmer 2010, four functions (hbasis l <= 1)",
                    &h4,
                ),
            );
            out.insert(
                dir.join("h6.rs"),
                table_file(
                    "h6",
                    "The original H basis of Habel and Wimmer 2010, six functions (h4, then (2,-2), (2,2))",
                    &h6,
                ),
            );
            names.push(("h4".into(), "h4".into()));
            names.push(("h6".into(), "h6".into()));
        }
    }
    out.insert(dir.join("mod.rs"), mod_file(&names));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_become_neutral_text() {
        let mut lits = Vec::new();
        let t = expr_text(quote!((z / (1.0 + z)).sqrt()), &mut lits);
        assert_eq!(t, "sqrt(z / (1.0 + z))");
        let t = expr_text(quote!(-0.5 * y), &mut lits);
        assert_eq!(t, "-0.5 * y");
        let t = expr_text(quote!((2.0 * z - 1.5) * p1_0 - 0.25), &mut lits);
        assert_eq!(t, "(2.0 * z - 1.5) * p1_0 - 0.25");
        assert_eq!(lits, ["1.0", "0.5", "2.0", "1.5", "0.25"]);
    }

    #[test]
    fn h6_keeps_its_six_functions() {
        let spec = super::super::bases::hbasis(2);
        let stmts = select(program(&spec, 2), &H6_FROM_HBASIS);
        let outs: Vec<usize> = stmts
            .iter()
            .filter_map(|s| match s {
                Stmt::Out(i, _) => Some(*i),
                Stmt::Let(..) => None,
            })
            .collect();
        assert_eq!(outs, vec![0, 1, 2, 3, 4, 5]);
        assert!(
            !stmts
                .iter()
                .any(|s| matches!(s, Stmt::Let(n, _) if n == "q2_1"))
        );
    }
}
