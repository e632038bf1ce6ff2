//! Reading the run folder's files: capped, with messages that name files relative to the folder.

use super::*;

pub(super) fn rel(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir)
        .unwrap_or(p)
        .display()
        .to_string()
        .replace('\\', "/")
}

/// Why a file of the run folder cannot be used. The message is the section's "not available"
/// note, so it names the file relative to the run folder.
#[derive(Debug, thiserror::Error)]
pub(super) enum RunFileError {
    /// The file does not exist.
    #[error("{rel} is missing")]
    Missing {
        /// The file, relative to the run folder.
        rel: String,
    },
    /// The file is over the run-folder size limit.
    #[error("{rel}: {}", source.reason())]
    TooLarge {
        /// The file, relative to the run folder.
        rel: String,
        /// The reader's refusal.
        source: ftfof_core::fileio::ReadError,
    },
    /// The file exists but cannot be read (permissions, not UTF-8).
    #[error("cannot read {rel}: {source}")]
    Unreadable {
        /// The file, relative to the run folder.
        rel: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not JSON.
    #[error("{rel} is not valid JSON: {source}")]
    NotJson {
        /// The file, relative to the run folder.
        rel: String,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// The CSV header cannot be read.
    #[error("{rel}: {source}")]
    CsvHeader {
        /// The file, relative to the run folder.
        rel: String,
        /// The CSV reader's error.
        source: csv::Error,
    },
    /// A CSV row cannot be read.
    #[error("{rel}: line {line}: {source}")]
    CsvRow {
        /// The file, relative to the run folder.
        rel: String,
        /// The row's line, 1-based (the header is line 1).
        line: usize,
        /// The CSV reader's error.
        source: csv::Error,
    },
}

pub(super) fn read_text(dir: &Path, rel_path: &str) -> Result<String, RunFileError> {
    use ftfof_core::fileio::{MAX_SERIES_BYTES, ReadError, read_capped_to_string};
    let p = dir.join(rel_path);
    let rel = || rel_path.to_string();
    // The run's largest files are the derived series of the data set: the series limit.
    match read_capped_to_string(&p, MAX_SERIES_BYTES, "a run-folder file") {
        Ok(t) => Ok(t),
        Err(ReadError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            Err(RunFileError::Missing { rel: rel() })
        }
        Err(source @ ReadError::TooLarge { .. }) => {
            Err(RunFileError::TooLarge { rel: rel(), source })
        }
        Err(ReadError::Io { source, .. }) => Err(RunFileError::Unreadable { rel: rel(), source }),
    }
}

pub(super) fn read_json(dir: &Path, rel_path: &str) -> Result<Value, RunFileError> {
    let text = read_text(dir, rel_path)?;
    serde_json::from_str(&text).map_err(|source| RunFileError::NotJson {
        rel: rel_path.to_string(),
        source,
    })
}

/// A CSV file as its header and rows of cells.
pub(super) fn read_csv(
    dir: &Path,
    rel_path: &str,
) -> Result<(Vec<String>, Vec<Vec<String>>), RunFileError> {
    let text = read_text(dir, rel_path)?;
    let mut rd = csv::ReaderBuilder::new()
        .flexible(false)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rd
        .headers()
        .map_err(|source| RunFileError::CsvHeader {
            rel: rel_path.to_string(),
            source,
        })?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for (i, r) in rd.records().enumerate() {
        let r = r.map_err(|source| RunFileError::CsvRow {
            rel: rel_path.to_string(),
            line: i + 2,
            source,
        })?;
        rows.push(r.iter().map(String::from).collect());
    }
    Ok((header, rows))
}

/// A numeric column of a CSV (NaN for empty or unparsable cells).
pub(super) fn column(header: &[String], rows: &[Vec<String>], name: &str) -> Option<Vec<f64>> {
    let c = header.iter().position(|h| h == name)?;
    Some(
        rows.iter()
            .map(|r| {
                r.get(c)
                    .and_then(|v| v.trim().parse::<f64>().ok())
                    .unwrap_or(f64::NAN)
            })
            .collect(),
    )
}

pub(super) fn num(v: &Value) -> Option<f64> {
    v.as_f64()
}

pub(super) fn scalar_text(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        Value::Null => Some("null".into()),
        _ => None,
    }
}

/// A message with the run folder's path removed, so notes name files relative to it (and the
/// page does not depend on where the folder is).
pub(super) fn relative_msg(dir: &Path, msg: &str) -> String {
    let d = dir.display().to_string();
    if d.is_empty() {
        return msg.to_string();
    }
    msg.replace(&format!("{d}/"), "").replace(&d, ".")
}
