//! Reading the run folder's files: capped, with messages that name files relative to the folder.

use super::*;

pub(super) fn rel(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir)
        .unwrap_or(p)
        .display()
        .to_string()
        .replace('\\', "/")
}

pub(super) fn read_text(dir: &Path, rel_path: &str) -> Result<String, String> {
    use ftfof_core::fileio::{MAX_SERIES_BYTES, ReadError, read_capped_to_string};
    let p = dir.join(rel_path);
    // The run's largest files are the derived series of the data set: the series limit.
    match read_capped_to_string(&p, MAX_SERIES_BYTES, "a run-folder file") {
        Ok(t) => Ok(t),
        Err(ReadError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            Err(format!("{rel_path} is missing"))
        }
        Err(e @ ReadError::TooLarge { .. }) => Err(format!("{rel_path}: {}", e.reason())),
        Err(ReadError::Io { source, .. }) => Err(format!("cannot read {rel_path}: {source}")),
    }
}

pub(super) fn read_json(dir: &Path, rel_path: &str) -> Result<Value, String> {
    let text = read_text(dir, rel_path)?;
    serde_json::from_str(&text).map_err(|e| format!("{rel_path} is not valid JSON: {e}"))
}

/// A CSV file as its header and rows of cells.
pub(super) fn read_csv(
    dir: &Path,
    rel_path: &str,
) -> Result<(Vec<String>, Vec<Vec<String>>), String> {
    let text = read_text(dir, rel_path)?;
    let mut rd = csv::ReaderBuilder::new()
        .flexible(false)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| format!("{rel_path}: {e}"))?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for (i, r) in rd.records().enumerate() {
        let r = r.map_err(|e| format!("{rel_path}: line {}: {e}", i + 2))?;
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
