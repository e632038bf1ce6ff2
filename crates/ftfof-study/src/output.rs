//! The run folder's file output: atomic writes (a temporary file in the same directory, then a
//! rename, so a crash never leaves a half-written file under the final name), JSON and CSV.

use miette::{Context, IntoDiagnostic, Result};
use std::path::Path;

/// Writes `bytes` to `path` atomically, creating parent directories
/// ([`ftfof_core::fileio::write_atomic`], the toolkit's one atomic writer), with the file named
/// in the error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    ftfof_core::fileio::write_atomic(path, bytes)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot write {}", path.display()))
}

/// Serialises `value` as pretty JSON (with a trailing newline) and writes it atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut s = serde_json::to_string_pretty(value).into_diagnostic()?;
    s.push('\n');
    write_atomic(path, s.as_bytes())
}

/// Builds a CSV document in memory from a header and rows, then writes it atomically.
pub fn write_csv(path: &Path, header: &[String], rows: &[Vec<String>]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).into_diagnostic()?;
    for r in rows {
        w.write_record(r).into_diagnostic()?;
    }
    let bytes = w.into_inner().into_diagnostic()?;
    write_atomic(path, &bytes)
}

/// Shortest round-trip formatting of a float (deterministic across runs and platforms).
pub fn num(v: f64) -> String {
    format!("{v}")
}

/// A Unix time as a UTC date (`2026-12-17 15:52:24 UTC`).
pub fn utc_date(secs: u64) -> String {
    ftfof_report::utc_date(secs)
}
