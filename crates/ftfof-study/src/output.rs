//! Atomic file output of the run folder's files: write to a temporary file in the same directory, then rename, so a
//! crash never leaves a half-written file under the final name.

use miette::{Context, IntoDiagnostic, Result};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically, creating parent directories.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot create directory {}", dir.display()))?;
    }
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{file_name}.tmp-{}", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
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
