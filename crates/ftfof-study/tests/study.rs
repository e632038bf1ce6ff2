//! A study run in-process through the library, as a front end other than the CLI (the Python
//! package, a notebook, a service) drives it: events instead of a terminal, a cancellation token
//! instead of a signal, the same run folder and manifest.

use ftfof_study::manifest::StageStatus;
use ftfof_study::{
    Cancel, Ctx, Event, RunManifest, RunOptions, RunOutcome, Study, StudyEvents, StudyOverrides,
};
use std::path::Path;
use std::sync::Mutex;

/// Records every event and message; cancels the token when `cancel_at` starts.
#[derive(Default)]
struct Recorder {
    stages: Mutex<Vec<(String, &'static str)>>,
    messages: Mutex<Vec<String>>,
    done: Mutex<Option<serde_json::Value>>,
    cancel_at: Option<(&'static str, Cancel)>,
}

impl StudyEvents for Recorder {
    fn message(&self, text: &str) {
        self.messages.lock().unwrap().push(text.to_string());
    }
    fn event(&self, event: &Event) {
        match event {
            Event::Stage { stage, status, .. } => {
                self.stages.lock().unwrap().push((stage.clone(), *status));
                if let Some((at, cancel)) = &self.cancel_at
                    && stage == at
                    && *status == "started"
                {
                    cancel.cancel();
                }
            }
            Event::Done(v) => *self.done.lock().unwrap() = Some(v.clone()),
            _ => {}
        }
    }
}

fn tiny_study(dir: &Path) -> Study {
    let file = dir.join("tiny.toml");
    std::fs::write(
        &file,
        "[sample]\nn = 24\n[train]\nepochs = 2\nhidden = 8\nmse_comparison = false\n[optimize]\npopulation = 8\ngenerations = 6\n",
    )
    .unwrap();
    Study::resolve(
        Some(&file),
        &StudyOverrides {
            quick: true,
            out: Some(dir.join("run")),
            ..Default::default()
        },
    )
    .unwrap()
}

fn manifest(run: &Path) -> RunManifest {
    serde_json::from_str(&std::fs::read_to_string(run.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn a_study_runs_in_process_reports_through_events_and_stops_on_its_token() {
    let d = tempfile::tempdir().unwrap();
    let study = tiny_study(d.path());
    assert_eq!(study.config.sample_n, 24);
    assert_eq!(study.config.population, 8);
    assert_eq!(study.profile.name, "MST-M3F");

    // Cancelled when training starts: the run stops with an error, training stays "running".
    let cancel = Cancel::new();
    let rec = Recorder {
        cancel_at: Some(("train", cancel.clone())),
        ..Default::default()
    };
    let err = study
        .run(&Ctx::new(&rec, &cancel), &RunOptions::default())
        .unwrap_err();
    let msg = format!("{err:?}");
    assert!(msg.contains("interrupted"), "{msg}");
    let m = manifest(&study.out);
    let status =
        |m: &RunManifest, name: &str| m.stages.iter().find(|s| s.name == name).map(|s| s.status);
    assert_eq!(status(&m, "sample"), Some(StageStatus::Done));
    assert_eq!(status(&m, "acquire"), Some(StageStatus::Done));
    assert_eq!(status(&m, "train"), Some(StageStatus::Running));
    assert_eq!(status(&m, "optimize"), None);

    // A new token continues: the done stages are skipped, training is redone, the rest runs.
    let cancel = Cancel::new();
    let rec = Recorder::default();
    let outcome = study
        .run(&Ctx::new(&rec, &cancel), &RunOptions::default())
        .unwrap();
    assert!(
        matches!(outcome, RunOutcome::Done | RunOutcome::PickInvalid),
        "{outcome:?}"
    );
    let stages = rec.stages.lock().unwrap().clone();
    let names = [
        "sample", "acquire", "train", "optimize", "compare", "export", "report",
    ];
    for name in names {
        assert!(
            stages.iter().any(|(s, _)| s == name),
            "no event for stage {name}: {stages:?}"
        );
    }
    assert!(stages.contains(&("sample".into(), "skipped")), "{stages:?}");
    assert!(
        stages.contains(&("acquire".into(), "skipped")),
        "{stages:?}"
    );
    assert!(stages.contains(&("train".into(), "started")), "{stages:?}");
    assert!(stages.contains(&("train".into(), "done")), "{stages:?}");
    let m = manifest(&study.out);
    for name in names {
        assert_eq!(status(&m, name), Some(StageStatus::Done), "{name}");
    }
    let done = rec.done.lock().unwrap().clone().expect("a done event");
    assert!(done["failed_stage"].is_null(), "{done}");
    assert!(done["table"]["rows"].is_array(), "{done}");
    // The human-readable lines went to the events, not to stdout.
    let messages = rec.messages.lock().unwrap();
    assert!(
        messages.iter().any(|l| l.contains("run folder:")),
        "{messages:?}"
    );
    assert!(study.out.join("report.html").is_file());
}

#[test]
fn a_refused_setting_names_its_line_in_the_study_file() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("bad.toml");
    std::fs::write(&file, "[optimize]\npopulation = 2\n").unwrap();
    let err = Study::resolve(Some(&file), &StudyOverrides::default()).unwrap_err();
    // Display, not Debug: the Debug rendering wraps lines when miette's fancy handler is on.
    let msg = err.to_string();
    assert!(msg.contains("[optimize] population"), "{msg}");
    assert!(msg.contains("NSGA-II needs at least 4"), "{msg}");
    // The label points into the file (line 2).
    let labels: Vec<_> = err
        .labels()
        .map(|l| l.collect::<Vec<_>>())
        .unwrap_or_default();
    assert_eq!(labels.len(), 1, "{msg}");
    assert_eq!(labels[0].offset(), "[optimize]\n".len());
}
