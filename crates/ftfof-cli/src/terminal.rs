//! The terminal front end of the study's events: human-readable lines on stdout (unless
//! silenced), warnings on stderr (always), `--json` events as one JSON object per line on
//! stdout, and progress bars drawn on an attended terminal only (CI logs stay clean).

use ftfof_study::{Cancel, Event, Progress, StudyEvents};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// [`StudyEvents`] on a terminal.
pub struct Terminal {
    /// Print the stages' human-readable lines.
    messages: bool,
    /// Draw progress bars (still hidden when stderr is not a terminal).
    bars: bool,
    /// Print machine-readable events (`--json`).
    json: bool,
    /// The bars on screen (several at once when models train concurrently), suspended while a
    /// line is printed so that lines and bars do not interleave.
    bars_on_screen: MultiProgress,
}

impl Terminal {
    fn new(messages: bool, bars: bool, json: bool) -> Self {
        Terminal {
            messages,
            bars,
            json,
            bars_on_screen: if bars && std::io::stderr().is_terminal() {
                MultiProgress::with_draw_target(ProgressDrawTarget::stderr())
            } else {
                MultiProgress::with_draw_target(ProgressDrawTarget::hidden())
            },
        }
    }
}

/// A subcommand's terminal: every line, bars unless `quiet` (the subcommands' `--quiet` hides
/// the bar only), and the process's interrupt token.
pub fn with_bars(quiet: bool) -> (Terminal, Cancel) {
    (
        Terminal::new(true, !quiet, false),
        crate::interrupt::token(),
    )
}

/// A subcommand without bars.
pub fn plain() -> (Terminal, Cancel) {
    with_bars(true)
}

/// `ftfof run` / `ftfof refine`: `--quiet` silences the lines and the bars; `--json` prints
/// events instead of lines (and implies quiet).
pub fn run_events(quiet: bool, json: bool) -> (Terminal, Cancel) {
    let quiet = quiet || json;
    (
        Terminal::new(!quiet, !quiet, json),
        crate::interrupt::token(),
    )
}

impl StudyEvents for Terminal {
    fn message(&self, text: &str) {
        if !self.messages {
            return;
        }
        self.bars_on_screen.suspend(|| println!("{text}"));
    }

    fn warning(&self, text: &str) {
        eprintln!("{text}");
    }

    fn event(&self, event: &Event) {
        if self.json {
            println!("{}", event.to_json());
        }
    }

    fn wants_estimate(&self) -> bool {
        self.messages || self.json
    }

    fn progress(&self, task: &str, len: u64) -> Box<dyn Progress + '_> {
        Box::new(Bar(self.bars_on_screen.add(bar(len, task, !self.bars))))
    }
}

/// An indicatif bar as a study [`Progress`].
struct Bar(ProgressBar);

impl Progress for Bar {
    fn set_length(&self, len: u64) {
        self.0.set_length(len);
    }
    fn set_position(&self, pos: u64) {
        self.0.set_position(pos);
    }
    fn inc(&self, n: u64) {
        self.0.inc(n);
    }
    fn set_prefix(&self, prefix: String) {
        self.0.set_prefix(prefix);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// A bar over `len` steps with a message; hidden when stderr is not a terminal or `hidden`.
fn bar(len: u64, message: &str, hidden: bool) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if hidden || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    let style = ProgressStyle::with_template(
        "{msg:>12} [{bar:40}] {pos}/{len} {elapsed_precise} ETA {eta} {prefix}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    pb.set_style(style);
    pb.set_message(message.to_string());
    pb
}
