//! Safe output: no input is ever overwritten, no output is ever left half-written, stdout ends quietly on a broken
//! pipe, and error messages are one bounded line.
//!
//! - [`Inputs::check_output`] refuses an output that is the same file as an input, compared by device and inode, so
//!   that no alias (another name, `..`, a symbolic or a hard link) gets through.
//! - [`write_file`] writes to a temporary file in the output's folder and renames it into place only when it is
//!   complete: a killed run or a full disk leaves the old file intact. [`write_folder`] does the same for a folder.
//! - [`print_stdout`] and [`Stdout`] turn a broken pipe into a quiet exit with status 141 (128 + SIGPIPE, what a
//!   shell reports for a process killed by the signal).
//! - [`one_line`] bounds a message: one line, each quoted part shortened, at most [`MAX_MESSAGE`] characters.

use std::io::Write;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Exit status of a command whose stdout was closed early (`sfr sample -n 100000000 | head`).
pub const BROKEN_PIPE_STATUS: i32 = 141;

/// The longest error line printed, in characters.
pub const MAX_MESSAGE: usize = 400;

/// The longest quoted part of an error message kept whole, in characters.
const MAX_QUOTED: usize = 60;

/// The files a command reads, by identity.
pub struct Inputs {
    files: Vec<(PathBuf, (u64, u64))>,
}

impl Inputs {
    /// The identities (device, inode) of those of `paths` that exist.
    pub fn new<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Inputs {
        let files = paths
            .into_iter()
            .filter_map(|p| {
                let m = std::fs::metadata(p).ok()?;
                Some((p.to_path_buf(), (m.dev(), m.ino())))
            })
            .collect();
        Inputs { files }
    }

    /// Refuses `out` (given as `flag`) if it is one of the inputs through any alias, or an existing read-only
    /// file (which an atomic rename would otherwise replace).
    pub fn check_output(&self, out: &Path, flag: &str) -> Result<(), String> {
        let Ok(meta) = std::fs::metadata(out) else {
            return Ok(());
        };
        let id = (meta.dev(), meta.ino());
        if let Some((input, _)) = self.files.iter().find(|(_, i)| *i == id) {
            return Err(format!(
                "{flag} {} is the same file as the input {}: refusing to overwrite it",
                out.display(),
                input.display()
            ));
        }
        if meta.is_dir() {
            return Err(format!("{flag} {} is a folder", out.display()));
        }
        if meta.permissions().readonly() {
            return Err(format!("{flag} {} is read-only", out.display()));
        }
        Ok(())
    }

    /// Refuses a folder `dir` that will be replaced whole if any input lies inside it.
    pub fn check_folder(&self, dir: &Path, flag: &str) -> Result<(), String> {
        let Ok(dir) = dir.canonicalize() else {
            return Ok(());
        };
        for (input, _) in &self.files {
            if input.canonicalize().is_ok_and(|p| p.starts_with(&dir)) {
                return Err(format!(
                    "{flag} {} holds the input {}: refusing to replace it",
                    dir.display(),
                    input.display()
                ));
            }
        }
        Ok(())
    }
}

/// A fresh name beside `path` for its temporary version, with the same extension (writers choose the format by
/// it): `.NAME.sfr-PID-N.tmp.EXT`.
fn temporary_beside(path: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let tmp = format!(".{name}.sfr-{}-{n}.tmp{ext}", std::process::id());
    match path.parent() {
        Some(parent) => parent.join(tmp),
        None => PathBuf::from(tmp),
    }
}

/// Flushes a file's data to the disk (a rename after a crash must not expose an empty file).
fn sync(path: &Path) -> std::io::Result<()> {
    std::fs::File::open(path)?.sync_all()
}

/// Writes `out` atomically: `write` fills a temporary file beside it (same folder, same extension), which replaces
/// `out` by a rename once it is complete and on disk. On any error the temporary file is removed and `out` is
/// untouched.
pub fn write_file(
    out: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), String> {
    let tmp = temporary_beside(out);
    let result = write(&tmp)
        .and_then(|()| sync(&tmp).map_err(|e| format!("cannot write {}: {e}", out.display())))
        .and_then(|()| {
            std::fs::rename(&tmp, out).map_err(|e| format!("cannot write {}: {e}", out.display()))
        });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `text` to `out` atomically ([`write_file`]).
pub fn write_text(out: &Path, text: &str) -> Result<(), String> {
    write_file(out, |tmp| {
        std::fs::write(tmp, text).map_err(|e| format!("cannot write {}: {e}", out.display()))
    })
}

/// Creates the folder `dir` whole or not at all: `fill` writes into a fresh temporary folder beside it, which then
/// takes `dir`'s place (an old `dir` is moved aside first and removed after). On any error the temporary folder is
/// removed and an old `dir` is untouched.
pub fn write_folder<T>(
    dir: &Path,
    fill: impl FnOnce(&Path) -> Result<T, String>,
) -> Result<T, String> {
    let tmp = temporary_beside(dir);
    let cleanup = |p: &Path| {
        let _ = std::fs::remove_dir_all(p);
    };
    std::fs::create_dir_all(&tmp).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let value = match fill(&tmp) {
        Ok(v) => v,
        Err(e) => {
            cleanup(&tmp);
            return Err(e);
        }
    };
    let old = temporary_beside(dir);
    let had_old = dir.exists();
    if had_old && let Err(e) = std::fs::rename(dir, &old) {
        cleanup(&tmp);
        return Err(format!("cannot replace {}: {e}", dir.display()));
    }
    if let Err(e) = std::fs::rename(&tmp, dir) {
        if had_old {
            let _ = std::fs::rename(&old, dir);
        }
        cleanup(&tmp);
        return Err(format!("cannot write {}: {e}", dir.display()));
    }
    if had_old {
        cleanup(&old);
    }
    Ok(value)
}

/// Exits quietly with [`BROKEN_PIPE_STATUS`] on a broken pipe; other write errors are returned.
fn pipe_checked(result: std::io::Result<()>) -> Result<(), String> {
    match result {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            std::process::exit(BROKEN_PIPE_STATUS)
        }
        Err(e) => Err(format!("cannot write to stdout: {e}")),
        Ok(()) => Ok(()),
    }
}

/// Buffered stdout for streamed output ([`Stdout::write`]); a broken pipe exits quietly.
pub struct Stdout {
    out: std::io::BufWriter<std::io::StdoutLock<'static>>,
}

impl Stdout {
    /// Locks stdout for streaming.
    pub fn new() -> Stdout {
        Stdout {
            out: std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock()),
        }
    }

    /// Writes formatted text.
    pub fn write(&mut self, args: std::fmt::Arguments<'_>) -> Result<(), String> {
        pipe_checked(self.out.write_fmt(args))
    }

    /// Flushes what is buffered.
    pub fn flush(&mut self) -> Result<(), String> {
        pipe_checked(self.out.flush())
    }
}

/// Prints `text` (and a newline unless it is empty) on stdout.
pub fn print_stdout(text: &str) -> Result<(), String> {
    let mut out = Stdout::new();
    if !text.is_empty() {
        out.write(format_args!("{text}\n"))?;
    }
    out.flush()
}

/// `text` cut to at most `max` characters, keeping its start and end: `abc…(12345 characters)…xyz`.
pub fn shorten(text: &str, max: usize) -> String {
    let n = text.chars().count();
    if n <= max {
        return text.to_string();
    }
    let keep = max.saturating_sub(24) / 2;
    let head: String = text.chars().take(keep).collect();
    let tail: String = text.chars().skip(n - keep).collect();
    format!("{head}…({n} characters)…{tail}")
}

/// `message` as one bounded line: newlines become "; ", every `'quoted'` part longer than 60 characters is
/// shortened ([`shorten`]), and the whole is cut to [`MAX_MESSAGE`] characters.
pub fn one_line(message: &str) -> String {
    let flat = message.trim_end().replace("\r\n", "; ").replace('\n', "; ");
    let parts: Vec<&str> = flat.split('\'').collect();
    let line = if parts.len() >= 3 {
        // odd parts lie between quotes (a trailing unmatched quote leaves the last part unquoted)
        let last_quoted = if parts.len().is_multiple_of(2) {
            parts.len() - 2
        } else {
            parts.len() - 1
        };
        parts
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i % 2 == 1 && i < last_quoted {
                    shorten(p, MAX_QUOTED)
                } else {
                    (*p).to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("'")
    } else {
        flat
    };
    shorten(&line, MAX_MESSAGE)
}

/// The memory limit of fits in bytes: `SFR_MEMORY_LIMIT` (bytes, or with a K, M or G suffix: powers of 1024) or
/// [`sfr_fit::DEFAULT_MEMORY_LIMIT`] (4 GiB).
pub fn memory_limit() -> Result<u64, String> {
    match std::env::var("SFR_MEMORY_LIMIT") {
        Err(_) => Ok(sfr_fit::DEFAULT_MEMORY_LIMIT),
        Ok(text) => parse_bytes(&text).ok_or_else(|| {
            format!(
                "SFR_MEMORY_LIMIT must be a byte count such as 8G, 512M or 1000000, not '{}'",
                text
            )
        }),
    }
}

/// `123`, `64K`, `512M`, `8G` (powers of 1024) as bytes.
fn parse_bytes(text: &str) -> Option<u64> {
    let t = text.trim();
    let (digits, shift) = match t.char_indices().last()? {
        (i, 'K' | 'k') => (&t[..i], 10),
        (i, 'M' | 'm') => (&t[..i], 20),
        (i, 'G' | 'g') => (&t[..i], 30),
        (i, 'T' | 't') => (&t[..i], 40),
        _ => (t, 0),
    };
    digits.trim().parse::<u64>().ok()?.checked_mul(1 << shift)
}

/// The largest model file read, in bytes (a degree-100 SH fit of 3 channels is about 0.7 MB).
pub const MAX_MODEL_BYTES: u64 = 1 << 28;

/// Reads a model file of either kind once (at most [`MAX_MODEL_BYTES`]), with errors naming the file.
pub fn read_model(path: &Path) -> Result<sfr_io::model::Model, String> {
    let size = std::fs::metadata(path)
        .map_err(|e| format!("{}: cannot read the model: {e}", path.display()))?
        .len();
    if size > MAX_MODEL_BYTES {
        return Err(format!(
            "{}: {size} bytes is larger than any model file (limit {MAX_MODEL_BYTES})",
            path.display()
        ));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read the model: {e}", path.display()))?;
    sfr_io::model::Model::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    #[test]
    fn byte_counts_parse() {
        assert_eq!(parse_bytes("8G"), Some(8 << 30));
        assert_eq!(parse_bytes(" 512m "), Some(512 << 20));
        assert_eq!(parse_bytes("1000"), Some(1000));
        assert_eq!(parse_bytes("x"), None);
        assert_eq!(parse_bytes("99999999999T"), None);
    }

    use super::*;

    #[test]
    fn long_quoted_parts_are_shortened() {
        let digits = "1".repeat(100_000);
        let line = one_line(&format!(
            "direction component '{digits}' is not a number\nsecond"
        ));
        assert!(line.chars().count() < 120, "{line}");
        assert!(line.starts_with("direction component '1111"), "{line}");
        assert!(line.contains("(100000 characters)"), "{line}");
        assert!(line.ends_with("' is not a number; second"), "{line}");
        assert_eq!(one_line("plain 'short' text"), "plain 'short' text");
        let long = "x".repeat(5000);
        let n = one_line(&long).chars().count();
        assert!((MAX_MESSAGE - 24..=MAX_MESSAGE).contains(&n), "{n}");
    }

    #[test]
    fn writes_are_atomic_and_failures_leave_the_old_file() {
        let dir = std::env::temp_dir().join(format!("sfr-io-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("a.json");
        write_text(&out, "old").unwrap();
        let failed = write_file(&out, |tmp| {
            std::fs::write(tmp, "half").unwrap();
            Err("disk full".into())
        });
        assert_eq!(failed, Err("disk full".to_string()));
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
        // nothing but the output is left in the folder
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        write_text(&out, "new").unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "new");
        let sub = dir.join("survey");
        write_folder(&sub, |t| write_text(&t.join("x"), "1")).unwrap();
        let failed = write_folder(&sub, |t| {
            write_text(&t.join("y"), "2")?;
            Err::<(), _>("killed".to_string())
        });
        assert!(failed.is_err());
        let names: Vec<_> = std::fs::read_dir(&sub)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["x"]);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn aliases_of_an_input_are_refused() {
        let dir = std::env::temp_dir().join(format!("sfr-io-alias-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let input = dir.join("in.csv");
        std::fs::write(&input, "x").unwrap();
        std::fs::hard_link(&input, dir.join("hard.csv")).unwrap();
        std::os::unix::fs::symlink(&input, dir.join("soft.csv")).unwrap();
        let inputs = Inputs::new([input.as_path()]);
        for alias in ["in.csv", "hard.csv", "soft.csv", "sub/../in.csv"] {
            assert!(
                inputs.check_output(&dir.join(alias), "--out").is_err(),
                "{alias}"
            );
        }
        assert!(inputs.check_output(&dir.join("new.json"), "--out").is_ok());
        assert!(inputs.check_folder(&dir, "--out").is_err());
        assert!(inputs.check_folder(&dir.join("sub"), "--out").is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
