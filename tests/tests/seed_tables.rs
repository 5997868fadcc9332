//! The seed's five tables (`tests/data/seed_tables.txt`, transcribed verbatim) against the generated code: every
//! entry, both columns, at many directions. The set of entries that disagree with the implementation must be
//! exactly the list in `ERRATA.md`, and each erratum's corrected form must agree with the implementation.

mod common;

use common::{directions, tol};
use sfr_core::{Basis, Family};
use sfr_tests::expr::{Expr, Vars};
use sfr_tests::seed_tables::{ErrataKey, errata_path, load_errata_rows, load_tables, tables_path};
use std::collections::BTreeSet;

/// Directions for a family's entries: its domain, away from the pole (some Cartesian entries divide by
/// √(x² + y²)) and away from the horizon by a hair (some divide by √z after the seed's simplifications).
fn test_directions(family: Family) -> Vec<[f64; 3]> {
    directions(family.domain(), 64, 0x5eed)
        .into_iter()
        .filter(|d| d[2].abs() < 0.999 && d[2].abs() > 1e-3)
        .collect()
}

/// Largest relative disagreement of `expr` with the implementation of (family, l, m); NaN counts as infinite.
fn disagreement(family: Family, l: u32, m: i32, expr: &Expr) -> f64 {
    let basis = Basis::new(family, l).unwrap();
    let i = basis
        .index_of(l, m)
        .unwrap_or_else(|| panic!("{family} has no ({l}, {m})"));
    let mut out = vec![0.0; basis.len()];
    let mut worst: f64 = 0.0;
    for d in test_directions(family) {
        basis.eval(d, &mut out).unwrap();
        let table = expr.eval(&Vars::from_direction(d[0], d[1], d[2]));
        let diff = (table - out[i]).abs() / out[i].abs().max(1.0);
        worst = if diff.is_nan() {
            f64::INFINITY
        } else {
            worst.max(diff)
        };
    }
    worst
}

fn family_of(name: &str) -> Family {
    name.parse().unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn disagreements_are_exactly_the_errata() {
    let entries = load_tables(tables_path()).unwrap();
    assert_eq!(entries.len(), 158, "five tables, 79 rows, two columns");
    let mut found = BTreeSet::new();
    for e in &entries {
        let worst = disagreement(family_of(&e.family), e.l, e.m, &e.expr);
        if worst > tol::SEED_TABLE_REL {
            found.insert(e.key());
        }
    }
    let listed: BTreeSet<ErrataKey> = load_errata_rows(errata_path())
        .unwrap()
        .into_iter()
        .map(|r| r.key)
        .collect();
    let missing: Vec<_> = found.difference(&listed).collect();
    let extra: Vec<_> = listed.difference(&found).collect();
    assert!(
        missing.is_empty(),
        "entries that disagree but are not in ERRATA.md: {missing:?}"
    );
    assert!(
        extra.is_empty(),
        "ERRATA.md lists entries that agree with the implementation: {extra:?}"
    );
    println!(
        "{} of {} entries disagree, all listed in ERRATA.md",
        found.len(),
        entries.len()
    );
}

#[test]
fn corrected_forms_in_the_errata_agree_with_the_implementation() {
    for row in load_errata_rows(errata_path()).unwrap() {
        let text = row.definition_gives.trim_matches('`');
        let expr = Expr::parse(text).unwrap_or_else(|e| panic!("ERRATA.md line {}: {e}", row.line));
        let worst = disagreement(family_of(&row.key.family), row.key.l, row.key.m, &expr);
        assert!(
            worst <= tol::SEED_TABLE_REL,
            "ERRATA.md line {}: correction off by {worst:e}",
            row.line
        );
    }
}
