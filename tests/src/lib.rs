//! Test support for sfr: golden tables and reference values as data files, and the helpers that read them.
//!
//! - [`expr`]: a small infix expression language (numbers, `x y z theta phi`, `pi`, `+ - * / ^`, `sqrt sin cos`)
//!   with a recursive-descent parser and an `f64` evaluator, used for formulas transcribed from the seed.
//! - [`seed_tables`]: loaders for `tests/data/seed_tables.txt` (the seed's §2 tables of basis polynomials,
//!   transcribed verbatim) and for the errata table of `ERRATA.md` (the entries that disagree with
//!   `docs/BASES.md`).

pub mod expr;
pub mod seed_tables;
