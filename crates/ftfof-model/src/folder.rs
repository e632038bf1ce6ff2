//! The models folder: the files `ftfof train` writes next to each other and the optimiser, the
//! closed loop and the report read back.
//!
//! A models folder holds, per target stem ([`DETACHMENT_STEM`] `fd`, [`PREPRESSURE_STEM`] `fp`,
//! [`BODY_STEM`] `fb`) and ensemble member `k` (member stem [`member_stem`]: `fd`, `fd.m1`, …):
//!
//! * `MEMBER.safetensors` + `MEMBER.json` — the model and its sidecar ([`crate::io`]);
//! * `MEMBER.checkpoint.safetensors` — the training checkpoint ([`crate::train::Checkpoint`]);
//! * `MEMBER.loss.csv` — the per-epoch log ([`crate::train::write_loss_csv`]);
//! * `MEMBER.train.json` — the training summary ([`TrainSummary`]);
//! * `STEM.ensemble.json` — the member files of one target, in order ([`EnsembleFile`]);
//!
//! and once per folder [`TRAINING_CURVES_FILE`], [`FAILURE_CURVES_FILE`] (both
//! [`crate::coverage::TrainingCurves`]), [`DETACH_CLASSIFIER_FILE`] and
//! [`EXCLUDED_TRIALS_FILE`]. [`dataset_hash`] is the hash of a training set that every sidecar
//! records, so that a reader can tell whether a data set is the one the models learnt from.

use ftfof_core::fileio::{MAX_TEXT_BYTES, ReadError, WriteError, read_capped_to_string};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The stem of the detachment-force model F_d (`fd.safetensors`).
pub const DETACHMENT_STEM: &str = "fd";

/// The stem of the pre-pressure model F_p (`fp.safetensors`).
pub const PREPRESSURE_STEM: &str = "fp";

/// The stem of the body-acceleration model (`fb.safetensors`).
pub const BODY_STEM: &str = "fb";

/// File name of the training curves in a models folder.
pub const TRAINING_CURVES_FILE: &str = "training-curves.safetensors";

/// File name of the failed trajectories' curves in a models folder.
pub const FAILURE_CURVES_FILE: &str = "failure-curves.safetensors";

/// The learned detachability classifier next to the models (written when the data hold
/// failures; `ftfof_optimize::DetachClassifier` as JSON).
pub const DETACH_CLASSIFIER_FILE: &str = "detachability.json";

/// The file, in a models folder, that lists the trials the flag policy excluded
/// (`trial,flags`, flags joined by `;`).
pub const EXCLUDED_TRIALS_FILE: &str = "excluded_trials.csv";

/// Format tag of an ensemble list ([`EnsembleFile`]).
pub const ENSEMBLE_FORMAT: &str = "ftfof-ensemble/1";

/// The file stem of ensemble member `k` of `stem` (`fd`, `fd.m1`, `fd.m2`, …): member 0 keeps
/// the plain name, so a one-member folder looks like one without ensembles.
pub fn member_stem(stem: &str, k: usize) -> String {
    if k == 0 {
        stem.to_string()
    } else {
        format!("{stem}.m{k}")
    }
}

/// `MEMBER.safetensors`, the weights file of a member stem.
pub fn model_file_name(member_stem: &str) -> String {
    format!("{member_stem}.safetensors")
}

/// `MEMBER.checkpoint.safetensors`, the training checkpoint of a member stem.
pub fn checkpoint_file_name(member_stem: &str) -> String {
    format!("{member_stem}.checkpoint.safetensors")
}

/// `MEMBER.loss.csv`, the per-epoch training log of a member stem.
pub fn loss_csv_file_name(member_stem: &str) -> String {
    format!("{member_stem}.loss.csv")
}

/// `MEMBER.train.json`, the training summary ([`TrainSummary`]) of a member stem.
pub fn train_summary_file_name(member_stem: &str) -> String {
    format!("{member_stem}.train.json")
}

/// `STEM.ensemble.json`, the ensemble list ([`EnsembleFile`]) of a target stem.
pub fn ensemble_file_name(stem: &str) -> String {
    format!("{stem}.ensemble.json")
}

/// SHA-256 (lowercase hex, no prefix) of a training set: the little-endian bytes of every input
/// value, then of every target value, in their row-major order. Recorded in each sidecar's
/// `dataset_hash`.
pub fn dataset_hash(inputs: &[f32], targets: &[f32]) -> String {
    let mut h = Sha256::new();
    for v in inputs.iter().chain(targets) {
        h.update(v.to_le_bytes());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Why a models-folder file could not be read or written.
#[derive(Debug, Error)]
pub enum FolderError {
    /// The file could not be read, or is larger than [`MAX_TEXT_BYTES`].
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The ensemble list is not JSON of the expected shape.
    #[error("{}:{line}:{column}: not an ensemble list of this tool: {source}", path.display())]
    NotAnEnsembleList {
        /// The list.
        path: PathBuf,
        /// Line of the error, 1-based.
        line: usize,
        /// Column of the error, 1-based.
        column: usize,
        /// The JSON error.
        #[source]
        source: serde_json::Error,
    },
    /// The ensemble list has another format tag or no member.
    #[error(
        "{}: expected format {ENSEMBLE_FORMAT} with at least one member (got {format:?}, {members} members)",
        path.display()
    )]
    WrongEnsembleFormat {
        /// The list.
        path: PathBuf,
        /// The format tag found.
        format: String,
        /// The number of members found.
        members: usize,
    },
    /// A member of the ensemble list is not a plain file name inside the folder.
    #[error("{}: member {member:?} is not a file name in the models folder", path.display())]
    MemberNotAFileName {
        /// The list.
        path: PathBuf,
        /// The offending entry.
        member: String,
    },
    /// A summary could not be serialised.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file that was to be written.
        path: PathBuf,
        /// The serde_json error.
        #[source]
        source: serde_json::Error,
    },
}

/// Pretty JSON with a trailing newline, written atomically: the form of every JSON file of a
/// models folder.
fn write_pretty_json<T: Serialize>(path: &Path, value: &T) -> Result<(), FolderError> {
    let mut s = serde_json::to_string_pretty(value).map_err(|source| FolderError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    s.push('\n');
    Ok(ftfof_core::fileio::write_atomic(path, s.as_bytes())?)
}

/// `STEM.ensemble.json`: the member model files of one target, in order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EnsembleFile {
    /// Always [`ENSEMBLE_FORMAT`].
    pub format: String,
    /// What the members predict (`"detachment"`, `"prepressure"`, `"body"`).
    pub target: String,
    /// The members' weights files, names inside the folder (`fd.safetensors`,
    /// `fd.m1.safetensors`, …).
    pub members: Vec<String>,
}

impl EnsembleFile {
    /// A list of `members` (file names) for `target`, with the current format tag.
    pub fn new(target: impl Into<String>, members: Vec<String>) -> Self {
        EnsembleFile {
            format: ENSEMBLE_FORMAT.into(),
            target: target.into(),
            members,
        }
    }

    /// Writes the list to `dir/STEM.ensemble.json` atomically (pretty JSON, trailing newline)
    /// and returns that path.
    pub fn write(&self, dir: &Path, stem: &str) -> Result<PathBuf, FolderError> {
        let path = dir.join(ensemble_file_name(stem));
        write_pretty_json(&path, self)?;
        Ok(path)
    }

    /// Reads and checks an ensemble list: the format tag, at least one member, every member a
    /// plain file name (never a path out of the folder).
    pub fn read(path: &Path) -> Result<Self, FolderError> {
        let text = read_capped_to_string(path, MAX_TEXT_BYTES, "an ensemble list")?;
        let file: EnsembleFile =
            serde_json::from_str(&text).map_err(|source| FolderError::NotAnEnsembleList {
                path: path.to_path_buf(),
                line: source.line(),
                column: source.column(),
                source,
            })?;
        if file.format != ENSEMBLE_FORMAT || file.members.is_empty() {
            return Err(FolderError::WrongEnsembleFormat {
                path: path.to_path_buf(),
                format: file.format,
                members: file.members.len(),
            });
        }
        if let Some(m) = file
            .members
            .iter()
            .find(|m| m.contains('/') || m.contains('\\') || *m == "..")
        {
            return Err(FolderError::MemberNotAFileName {
                path: path.to_path_buf(),
                member: m.clone(),
            });
        }
        Ok(file)
    }
}

/// The member model files of `stem` (`fd` or `fp`) in a models folder: the list in
/// `STEM.ensemble.json` if there is one, else the single `STEM.safetensors`.
pub fn ensemble_members(dir: &Path, stem: &str) -> Result<Vec<PathBuf>, FolderError> {
    let list = dir.join(ensemble_file_name(stem));
    if !list.exists() {
        return Ok(vec![dir.join(model_file_name(stem))]);
    }
    let file = EnsembleFile::read(&list)?;
    Ok(file.members.iter().map(|m| dir.join(m)).collect())
}

/// `MEMBER.train.json`: what one training run did, for people and scripts (the sidecar holds the
/// same metrics for the programs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    /// What the model predicts (`"detachment"`, `"prepressure"`, `"body"`).
    pub target: String,
    /// The weights file, a name inside the folder (the summary must not depend on where the
    /// folder lives).
    pub model: String,
    /// Trials in the data set.
    pub trials: usize,
    /// Trials in the training split.
    pub train: usize,
    /// Trials in the validation split.
    pub validation: usize,
    /// Epochs run.
    pub epochs: usize,
    /// Why training stopped ([`crate::train::StopReason`] in its `Debug` form).
    pub stop: String,
    /// The best validation loss.
    pub best_val_loss: f64,
    /// Validation metrics by name, as in the sidecar.
    pub metrics: BTreeMap<String, f64>,
    /// [`dataset_hash`] of the training set.
    pub dataset_hash: String,
}

impl TrainSummary {
    /// Writes the summary to `path` atomically (pretty JSON, trailing newline).
    pub fn write(&self, path: &Path) -> Result<(), FolderError> {
        write_pretty_json(path, self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ftfof-folder-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Pinned with the shell, independently of this code:
    /// `printf '\x00\x00\x80\x3f\x00\x00\x20\xc0\x00\x00\x00\x3f' | sha256sum`
    /// (the f32 values 1.0, −2.5, 0.5 in little-endian order).
    #[test]
    fn the_dataset_hash_is_sha256_of_the_little_endian_values() {
        assert_eq!(
            dataset_hash(&[1.0, -2.5], &[0.5]),
            "407817b2fbf15a7894363e548875c53df3f04bad97795205011325b03662a155"
        );
        // Inputs then targets: the split between them does not enter the hash, the order does.
        assert_eq!(
            dataset_hash(&[1.0], &[-2.5, 0.5]),
            dataset_hash(&[1.0, -2.5], &[0.5])
        );
        assert_ne!(
            dataset_hash(&[-2.5, 1.0], &[0.5]),
            dataset_hash(&[1.0, -2.5], &[0.5])
        );
        // `printf '' | sha256sum`
        assert_eq!(
            dataset_hash(&[], &[]),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }

    #[test]
    fn member_and_file_names() {
        assert_eq!(member_stem("fd", 0), "fd");
        assert_eq!(member_stem("fd", 1), "fd.m1");
        assert_eq!(member_stem("fp", 12), "fp.m12");
        assert_eq!(model_file_name("fd.m1"), "fd.m1.safetensors");
        assert_eq!(
            checkpoint_file_name("fd.m1"),
            "fd.m1.checkpoint.safetensors"
        );
        assert_eq!(loss_csv_file_name("fp"), "fp.loss.csv");
        assert_eq!(train_summary_file_name("fb.m2"), "fb.m2.train.json");
        assert_eq!(ensemble_file_name("fd"), "fd.ensemble.json");
    }

    /// The bytes `ftfof train` writes today (serde_json pretty, two-space indent, newline).
    #[test]
    fn the_ensemble_list_is_written_byte_for_byte_and_reads_back() {
        let d = scratch("ensemble");
        let f = EnsembleFile::new(
            "detachment",
            vec!["fd.safetensors".into(), "fd.m1.safetensors".into()],
        );
        let p = f.write(&d, "fd").unwrap();
        assert_eq!(p, d.join("fd.ensemble.json"));
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "{\n  \"format\": \"ftfof-ensemble/1\",\n  \"target\": \"detachment\",\n  \"members\": [\n    \"fd.safetensors\",\n    \"fd.m1.safetensors\"\n  ]\n}\n"
        );
        assert_eq!(EnsembleFile::read(&p).unwrap(), f);
        assert_eq!(
            ensemble_members(&d, "fd").unwrap(),
            [d.join("fd.safetensors"), d.join("fd.m1.safetensors")]
        );
        // No list: the single plain model.
        assert_eq!(
            ensemble_members(&d, "fp").unwrap(),
            [d.join("fp.safetensors")]
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_bad_ensemble_list_is_refused_with_the_message_it_had() {
        let d = scratch("bad-ensemble");
        let p = d.join("fd.ensemble.json");
        let msg = |text: &str| {
            std::fs::write(&p, text).unwrap();
            ensemble_members(&d, "fd").unwrap_err().to_string()
        };
        let m = msg("{\"format\": 3}");
        assert!(
            m.starts_with(&format!(
                "{}:1:12: not an ensemble list of this tool: invalid type",
                p.display()
            )),
            "{m}"
        );
        assert_eq!(
            msg(r#"{"format": "ftfof-ensemble/2", "target": "x", "members": ["a"]}"#),
            format!(
                "{}: expected format ftfof-ensemble/1 with at least one member (got \"ftfof-ensemble/2\", 1 members)",
                p.display()
            )
        );
        assert_eq!(
            msg(r#"{"format": "ftfof-ensemble/1", "target": "x", "members": []}"#),
            format!(
                "{}: expected format ftfof-ensemble/1 with at least one member (got \"ftfof-ensemble/1\", 0 members)",
                p.display()
            )
        );
        for bad in ["../elsewhere.safetensors", "a\\\\b", ".."] {
            let m = msg(&format!(
                r#"{{"format": "ftfof-ensemble/1", "target": "x", "members": ["fd.safetensors", "{bad}"]}}"#
            ));
            assert!(
                m.ends_with("is not a file name in the models folder"),
                "{bad}: {m}"
            );
        }
        // A list too large to be one is refused before it is read.
        std::fs::write(&p, vec![b' '; (MAX_TEXT_BYTES + 1) as usize]).unwrap();
        assert!(matches!(
            ensemble_members(&d, "fd"),
            Err(FolderError::Read(e)) if e.is_too_large()
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_train_summary_keeps_its_field_order() {
        let d = scratch("summary");
        let p = d.join(train_summary_file_name("fd"));
        let s = TrainSummary {
            target: "detachment".into(),
            model: "fd.safetensors".into(),
            trials: 10,
            train: 8,
            validation: 2,
            epochs: 3,
            stop: "MaxEpochs".into(),
            best_val_loss: 0.25,
            metrics: BTreeMap::from([("mse".to_string(), 1.5)]),
            dataset_hash: "ab".into(),
        };
        s.write(&p).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "{\n  \"target\": \"detachment\",\n  \"model\": \"fd.safetensors\",\n  \"trials\": 10,\n  \"train\": 8,\n  \"validation\": 2,\n  \"epochs\": 3,\n  \"stop\": \"MaxEpochs\",\n  \"best_val_loss\": 0.25,\n  \"metrics\": {\n    \"mse\": 1.5\n  },\n  \"dataset_hash\": \"ab\"\n}\n"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }
}
