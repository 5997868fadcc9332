//! Loaders for the seed's transcribed basis tables (`tests/data/seed_tables.txt`) and for the list of known
//! disagreements in `ERRATA.md`.
//!
//! The data file is the seed's §2 tables transcribed verbatim, typos included (its header gives provenance and
//! syntax). `ERRATA.md`'s section `## Seed table entries` lists, one markdown-table row per entry, exactly the
//! entries that disagree with the definitions of `docs/BASES.md`; a test can check an implementation against
//! every entry and assert that the set of disagreements is [`load_errata`]'s list.
//!
//! ```
//! use sfr_tests::seed_tables::{load_errata, load_tables, Column};
//! let entries = load_tables(sfr_tests::seed_tables::tables_path()).unwrap();
//! let sh = entries.iter().filter(|e| e.family == "sh" && e.column == Column::Cartesian).count();
//! assert_eq!(sh, 16);
//! let errata = load_errata(sfr_tests::seed_tables::errata_path()).unwrap();
//! assert!(errata.iter().any(|k| k.family == "zernike" && k.l == 1 && k.m == -1));
//! ```

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::expr::{Expr, Vars};

/// The family names used in the data file, in the seed's order (§2.1 to §2.5).
pub const FAMILIES: [&str; 5] = ["sh", "hsh", "hbasis", "zernike", "makhotkin"];

/// The exact header of the errata table (after trimming).
pub const ERRATA_HEADER: &str =
    "| family | l | m | column | table says | definition gives | evidence |";

/// `tests/data/seed_tables.txt` in this package.
#[must_use]
pub fn tables_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join("seed_tables.txt")
}

/// `ERRATA.md` at the workspace root.
#[must_use]
pub fn errata_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("ERRATA.md")
}

/// Which of a table's two expression columns an entry is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Column {
    /// The "Cartesian" column: an expression in `x y z`.
    Cartesian,
    /// The "Polar" column: an expression in `theta phi`.
    Polar,
}

impl Column {
    /// The name used in the data file and in `ERRATA.md`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Column::Cartesian => "cartesian",
            Column::Polar => "polar",
        }
    }
}

impl fmt::Display for Column {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Column {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "cartesian" => Ok(Column::Cartesian),
            "polar" => Ok(Column::Polar),
            _ => Err(format!(
                "unknown column `{s}` (expected `cartesian` or `polar`)"
            )),
        }
    }
}

/// One expression of one row of one of the seed's tables.
#[derive(Debug, Clone, PartialEq)]
pub struct TableEntry {
    /// One of [`FAMILIES`].
    pub family: String,
    /// Degree (band).
    pub l: u32,
    /// Order, `-l..=l` (Zernike: `l - |m|` even).
    pub m: i32,
    /// Which column of the row.
    pub column: Column,
    /// The expression as transcribed (Cartesian: only `x y z`; polar: only `theta phi`).
    pub expr: Expr,
    /// 1-based line number in the data file.
    pub line: usize,
}

impl TableEntry {
    /// The key under which `ERRATA.md` lists this entry.
    #[must_use]
    pub fn key(&self) -> ErrataKey {
        ErrataKey {
            family: self.family.clone(),
            l: self.l,
            m: self.m,
            column: self.column,
        }
    }

    /// The entry's value at the direction with polar angle `theta` and azimuth `phi` (the variables of both
    /// columns are set consistently).
    #[must_use]
    pub fn eval_polar(&self, theta: f64, phi: f64) -> f64 {
        self.expr.eval(&Vars::from_polar(theta, phi))
    }
}

/// Identifies a table entry: family, degree, order and column.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ErrataKey {
    /// One of [`FAMILIES`].
    pub family: String,
    /// Degree.
    pub l: u32,
    /// Order.
    pub m: i32,
    /// Column.
    pub column: Column,
}

impl fmt::Display for ErrataKey {
    /// `family l m column`, e.g. `sh 2 -1 polar`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {} {} {}", self.family, self.l, self.m, self.column)
    }
}

/// One row of the errata table, with its text cells (backticks removed from the expression cells).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ErrataRow {
    /// The entry the row is about.
    pub key: ErrataKey,
    /// What the seed's table says, in the data file's syntax.
    pub table_says: String,
    /// What the definition gives, in the same syntax and column style.
    pub definition_gives: String,
    /// Why the entry is wrong.
    pub evidence: String,
    /// 1-based line number in the errata file.
    pub line: usize,
}

/// A problem in a data or errata file, with its location.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoadError {
    /// The file (or `<text>` when parsing a string).
    pub path: String,
    /// 1-based line number (0 when the problem is not on one line).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.path, self.line, self.message)
    }
}

impl std::error::Error for LoadError {}

fn read(path: &Path) -> Result<String, LoadError> {
    std::fs::read_to_string(path).map_err(|e| LoadError {
        path: path.display().to_string(),
        line: 0,
        message: format!("cannot read: {e}"),
    })
}

fn with_path<T>(r: Result<T, LoadError>, path: &Path) -> Result<T, LoadError> {
    r.map_err(|e| LoadError {
        path: path.display().to_string(),
        ..e
    })
}

/// Loads and validates the data file (see [`parse_tables`]).
///
/// # Errors
/// The file cannot be read or a line is malformed.
pub fn load_tables(path: impl AsRef<Path>) -> Result<Vec<TableEntry>, LoadError> {
    let path = path.as_ref();
    with_path(parse_tables(&read(path)?), path)
}

/// Parses data-file text: `family | l | m | column | expression` per line, `#` comments and blank lines
/// ignored. Checks the family name, `|m| <= l` (and `l - |m|` even for Zernike), that a Cartesian expression
/// uses only `x y z` and a polar one only `theta phi`, and that no key occurs twice.
///
/// # Errors
/// The first malformed line, with its number and the offending text.
pub fn parse_tables(text: &str) -> Result<Vec<TableEntry>, LoadError> {
    let mut out = Vec::new();
    let mut seen: BTreeMap<ErrataKey, usize> = BTreeMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let err = |message: String| LoadError {
            path: "<text>".into(),
            line,
            message,
        };
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = trimmed.split('|').map(str::trim).collect();
        let [family, l, m, column, expr] = fields[..] else {
            return Err(err(format!(
                "expected 5 '|'-separated fields `family | l | m | column | expression`, found {}: `{trimmed}`",
                fields.len()
            )));
        };
        let entry = parse_entry(family, l, m, column, expr, line).map_err(err)?;
        if let Some(first) = seen.insert(entry.key(), line) {
            return Err(err(format!(
                "duplicate entry `{}` (first on line {first})",
                entry.key()
            )));
        }
        out.push(entry);
    }
    Ok(out)
}

fn parse_key(family: &str, l: &str, m: &str, column: &str) -> Result<ErrataKey, String> {
    if !FAMILIES.contains(&family) {
        return Err(format!(
            "unknown family `{family}` (expected one of {})",
            FAMILIES.join(", ")
        ));
    }
    let l: u32 = l
        .parse()
        .map_err(|_| format!("bad degree l `{l}` (expected a non-negative integer)"))?;
    let m: i32 = m
        .parse()
        .map_err(|_| format!("bad order m `{m}` (expected an integer)"))?;
    if m.unsigned_abs() > l {
        return Err(format!("|m| > l in ({l}, {m})"));
    }
    if family == "zernike" && !(l - m.unsigned_abs()).is_multiple_of(2) {
        return Err(format!("zernike needs l - |m| even, got ({l}, {m})"));
    }
    let column: Column = column.parse()?;
    Ok(ErrataKey {
        family: family.to_string(),
        l,
        m,
        column,
    })
}

fn parse_entry(
    family: &str,
    l: &str,
    m: &str,
    column: &str,
    expr: &str,
    line: usize,
) -> Result<TableEntry, String> {
    let key = parse_key(family, l, m, column)?;
    let parsed = Expr::parse(expr).map_err(|e| format!("in the expression of `{key}`: {e}"))?;
    let wrong: Vec<&str> = parsed
        .variables()
        .into_iter()
        .filter(|v| v.is_cartesian() != (key.column == Column::Cartesian))
        .map(|v| v.name())
        .collect();
    if !wrong.is_empty() {
        return Err(format!(
            "the {} expression of `{key}` uses {}: `{expr}`",
            key.column,
            wrong.join(", "),
        ));
    }
    let ErrataKey {
        family,
        l,
        m,
        column,
    } = key;
    Ok(TableEntry {
        family,
        l,
        m,
        column,
        expr: parsed,
        line,
    })
}

/// Loads the keys of the errata table of `ERRATA.md` (see [`parse_errata_rows`]).
///
/// # Errors
/// The file cannot be read or the table is malformed.
pub fn load_errata(path: impl AsRef<Path>) -> Result<Vec<ErrataKey>, LoadError> {
    Ok(load_errata_rows(path)?.into_iter().map(|r| r.key).collect())
}

/// Loads the full rows of the errata table of `ERRATA.md` (see [`parse_errata_rows`]).
///
/// # Errors
/// The file cannot be read or the table is malformed.
pub fn load_errata_rows(path: impl AsRef<Path>) -> Result<Vec<ErrataRow>, LoadError> {
    let path = path.as_ref();
    with_path(parse_errata_rows(&read(path)?), path)
}

/// Splits a markdown table row into trimmed cells; `\|` is a literal `|` inside a cell.
fn split_row(row: &str) -> Vec<String> {
    let inner = row.trim().trim_start_matches('|');
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    let mut cells = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                chars.next();
                cells.last_mut().expect("non-empty").push('|');
            }
            '|' => cells.push(String::new()),
            _ => cells.last_mut().expect("non-empty").push(c),
        }
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

fn unquote(cell: &str) -> &str {
    cell.strip_prefix('`')
        .and_then(|c| c.strip_suffix('`'))
        .unwrap_or(cell)
}

/// Parses the one markdown table of the section `## Seed table entries`: its header must be
/// [`ERRATA_HEADER`]; each row's family, l, m and column (optionally in backticks) must be a valid key;
/// no key may occur twice. The section ends at the next `## ` heading.
///
/// # Errors
/// A missing section, a wrong header, a malformed row or a duplicate key.
pub fn parse_errata_rows(text: &str) -> Result<Vec<ErrataRow>, LoadError> {
    let err = |line: usize, message: String| LoadError {
        path: "<text>".into(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    lines
        .by_ref()
        .find(|(_, l)| l.trim() == "## Seed table entries")
        .ok_or_else(|| err(0, "no `## Seed table entries` section".into()))?;
    let mut rows = Vec::new();
    let mut seen: BTreeMap<ErrataKey, usize> = BTreeMap::new();
    let mut header_seen = false;
    let mut separator_seen = false;
    for (line, raw) in lines {
        let trimmed = raw.trim();
        if trimmed.starts_with("## ") || trimmed == "##" {
            break;
        }
        if !trimmed.starts_with('|') {
            if header_seen && !trimmed.is_empty() && separator_seen && !rows.is_empty() {
                break; // text after the table
            }
            continue;
        }
        if !header_seen {
            let normalized = split_row(trimmed).join(" | ");
            if format!("| {normalized} |") != ERRATA_HEADER {
                return Err(err(
                    line,
                    format!("errata table header must be `{ERRATA_HEADER}`, found `{trimmed}`"),
                ));
            }
            header_seen = true;
            continue;
        }
        let cells = split_row(trimmed);
        if !separator_seen {
            if cells
                .iter()
                .all(|c| !c.is_empty() && c.chars().all(|ch| matches!(ch, '-' | ':')))
            {
                separator_seen = true;
                continue;
            }
            return Err(err(
                line,
                format!("expected the table's separator row `|---|...`, found `{trimmed}`"),
            ));
        }
        if cells.len() != 7 {
            return Err(err(
                line,
                format!("expected 7 cells, found {}: `{trimmed}`", cells.len()),
            ));
        }
        let key = parse_key(
            unquote(&cells[0]),
            unquote(&cells[1]),
            unquote(&cells[2]),
            unquote(&cells[3]),
        )
        .map_err(|m| err(line, m))?;
        if let Some(first) = seen.insert(key.clone(), line) {
            return Err(err(
                line,
                format!("duplicate errata row `{key}` (first on line {first})"),
            ));
        }
        rows.push(ErrataRow {
            key,
            table_says: unquote(&cells[4]).to_string(),
            definition_gives: unquote(&cells[5]).to_string(),
            evidence: cells[6].clone(),
            line,
        });
    }
    if !header_seen {
        return Err(err(
            0,
            "no table in the `## Seed table entries` section".into(),
        ));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_small_table() {
        let text = "# comment\n\nsh | 1 | -1 | cartesian | -sqrt(3)*y/(2*sqrt(pi))\n\
                    sh | 1 | -1 | polar | -sqrt(3)*sin(phi)*sin(theta)/(2*sqrt(pi))\n";
        let t = parse_tables(text).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(
            (t[0].family.as_str(), t[0].l, t[0].m, t[0].column, t[0].line),
            ("sh", 1, -1, Column::Cartesian, 3)
        );
        let (a, b) = (t[0].eval_polar(0.4, 1.3), t[1].eval_polar(0.4, 1.3));
        assert!((a - b).abs() < 1e-15);
    }

    #[test]
    fn rejects_malformed_lines() {
        let cases = [
            ("sh | 1 | 0 | cartesian", "expected 5"),
            ("xx | 1 | 0 | cartesian | z", "unknown family `xx`"),
            ("sh | 1 | 2 | cartesian | z", "|m| > l"),
            ("sh | -1 | 0 | cartesian | z", "bad degree"),
            ("zernike | 2 | 1 | polar | theta", "l - |m| even"),
            ("sh | 1 | 0 | polr | theta", "unknown column `polr`"),
            ("sh | 1 | 0 | cartesian | cos(theta)", "uses theta"),
            ("sh | 1 | 0 | polar | z*phi", "uses z"),
            ("sh | 1 | 0 | cartesian | 3z", "missing operator"),
            (
                "sh | 1 | 0 | cartesian | z\nsh | 1 | 0 | cartesian | z",
                "duplicate entry `sh 1 0 cartesian`",
            ),
        ];
        for (text, want) in cases {
            let e = parse_tables(text).expect_err(text);
            assert!(e.message.contains(want), "{text}: {e}");
        }
        assert_eq!(parse_tables("\n\nsh | 9 | 0 | x | z").unwrap_err().line, 3);
    }

    #[test]
    fn parses_errata_tables() {
        let text = "intro\n## Seed table entries\n\n\
            | family | l | m | column | table says | definition gives | evidence |\n\
            |---|---|---|---|---|---|---|\n\
            | sh | 2 | -1 | polar | `a` | `b` | sin^2 \\| sin |\n\
            | `zernike` | `1` | `-1` | `cartesian` | `-2*y` | `2*y` | sign |\n\
            \n## Seed formulas and text\n| hsh | 0 | 0 | polar | x | y | z |\n";
        let rows = parse_errata_rows(text).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].key.to_string(), "sh 2 -1 polar");
        assert_eq!(rows[0].evidence, "sin^2 | sin");
        assert_eq!(
            (
                rows[1].table_says.as_str(),
                rows[1].definition_gives.as_str()
            ),
            ("-2*y", "2*y")
        );
        assert_eq!(rows[1].line, 7);

        let bad_header = "## Seed table entries\n| family | l | m | column |\n|---|---|---|---|\n";
        assert!(
            parse_errata_rows(bad_header)
                .unwrap_err()
                .message
                .contains("header")
        );
        let dup = "## Seed table entries\n| family | l | m | column | table says | definition gives | evidence |\n\
                   |---|---|---|---|---|---|---|\n| sh | 1 | 0 | polar | a | b | c |\n| sh | 1 | 0 | polar | a | b | c |\n";
        assert!(
            parse_errata_rows(dup)
                .unwrap_err()
                .message
                .contains("duplicate")
        );
        assert!(
            parse_errata_rows("# nothing")
                .unwrap_err()
                .message
                .contains("no `## Seed table entries`")
        );
    }

    /// The committed files: 79 rows of five tables, two columns each; every errata row names an existing entry,
    /// quotes its expression exactly, and gives a parseable correction in the same column's variables.
    #[test]
    fn committed_files_are_consistent() {
        let entries = load_tables(tables_path()).unwrap_or_else(|e| panic!("{e}"));
        let count = |f: &str| entries.iter().filter(|e| e.family == f).count();
        assert_eq!(
            FAMILIES.map(count),
            [32, 32, 32, 30, 32],
            "entries per family (2 columns x rows: sh, hsh, hbasis, makhotkin 16 rows, zernike 15)"
        );
        let by_key: BTreeMap<ErrataKey, &TableEntry> =
            entries.iter().map(|e| (e.key(), e)).collect();
        let rows = load_errata_rows(errata_path()).unwrap_or_else(|e| panic!("{e}"));
        assert!(!rows.is_empty());
        for row in &rows {
            let entry = by_key
                .get(&row.key)
                .unwrap_or_else(|| panic!("ERRATA.md:{}: no entry {}", row.line, row.key));
            let said = Expr::parse(&row.table_says)
                .unwrap_or_else(|e| panic!("ERRATA.md:{}: {e}", row.line));
            assert_eq!(
                said, entry.expr,
                "ERRATA.md:{}: `table says` differs from the data file",
                row.line
            );
            let fixed = Expr::parse(&row.definition_gives)
                .unwrap_or_else(|e| panic!("ERRATA.md:{}: {e}", row.line));
            assert!(
                fixed
                    .variables()
                    .iter()
                    .all(|v| v.is_cartesian() == (row.key.column == Column::Cartesian)),
                "ERRATA.md:{}: the correction uses the other column's variables",
                row.line
            );
            assert!(
                !row.evidence.is_empty(),
                "ERRATA.md:{}: no evidence",
                row.line
            );
        }
    }
}
