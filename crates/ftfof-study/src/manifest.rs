//! The run folder's `manifest.json`: what ran, with which configuration, and each stage's
//! status, input fingerprint and output hashes.

use crate::config::RunConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A stage's status in the manifest (written as `"done"`, `"running"`, `"failed"`,
/// `"not-applicable"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StageStatus {
    /// Finished; its outputs are hashed in the record.
    Done,
    /// Started and not finished: interrupted (or killed); the next run continues it.
    Running,
    /// Failed with the record's message; later stages were not run.
    Failed,
    /// Does not apply to this profile (export without a `[leg]`).
    NotApplicable,
}

impl StageStatus {
    /// The word the manifest uses.
    pub fn as_str(self) -> &'static str {
        match self {
            StageStatus::Done => "done",
            StageStatus::Running => "running",
            StageStatus::Failed => "failed",
            StageStatus::NotApplicable => "not-applicable",
        }
    }
}

impl std::fmt::Display for StageStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One stage's record in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// Done, running (interrupted), failed or not applicable.
    pub status: StageStatus,
    /// Fingerprint of the stage's inputs.
    pub fingerprint: String,
    /// Wall time of the last execution, s.
    pub wall_time_s: f64,
    /// Whether this invocation skipped it (inputs and outputs unchanged).
    pub skipped: bool,
    /// SHA-256 of every file the stage wrote, by path relative to the run folder.
    pub outputs: BTreeMap<String, String>,
    /// Why it failed or does not apply.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// `manifest.json` of a run folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunManifest {
    /// Always "ftfof".
    pub tool: String,
    /// Tool version.
    pub version: String,
    /// Git revision the tool was built from, if known.
    pub git_revision: Option<String>,
    /// Command line.
    pub argv: Vec<String>,
    /// Profile name.
    pub profile: String,
    /// SHA-256 of the profile text.
    pub profile_sha256: String,
    /// Resolved configuration.
    pub config: RunConfig,
    /// Stages, in pipeline order.
    pub stages: Vec<StageRecord>,
    /// What byte-identical outputs depend on besides the inputs, the seed and the configuration:
    /// the GRU's GEMM path on this CPU ("avx512", "avx2" or "matrixmultiply"; the first two
    /// give the same bits, `matrixmultiply` rounds differently)
    /// and the thread count of training and NSGA-II (2).
    #[serde(default)]
    pub determinism: BTreeMap<String, String>,
    /// Start of this invocation, seconds since the Unix epoch (only here, never in data files).
    pub started_unix_s: u64,
    /// Warnings about the result that are not a failed stage: today, a pick that gave no valid
    /// measurement on the platform (compare/table.json `pick_warning`), with its cause.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Total wall time of this invocation, s.
    pub wall_time_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_keep_the_manifest_words() {
        for (s, w) in [
            (StageStatus::Done, "\"done\""),
            (StageStatus::Running, "\"running\""),
            (StageStatus::Failed, "\"failed\""),
            (StageStatus::NotApplicable, "\"not-applicable\""),
        ] {
            assert_eq!(serde_json::to_string(&s).unwrap(), w);
            assert_eq!(serde_json::from_str::<StageStatus>(w).unwrap(), s);
            assert_eq!(format!("\"{s}\""), w);
        }
        assert!(serde_json::from_str::<StageStatus>("\"finished\"").is_err());
    }
}
