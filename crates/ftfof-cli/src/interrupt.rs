//! Ctrl-C (SIGINT) and SIGTERM: the first one cancels the process's study token (the long loops
//! — NSGA-II generations, training epochs, the stages of a run — write a checkpoint and stop);
//! a second one ends the process at once.

use ftfof_study::Cancel;
use std::sync::OnceLock;

static TOKEN: OnceLock<Cancel> = OnceLock::new();

/// The process's cancellation token (the one the signal handlers set).
pub fn token() -> Cancel {
    TOKEN.get_or_init(Cancel::new).clone()
}

/// Installs the handlers (idempotent). Without them, signals keep their default behaviour.
pub fn install() {
    let flag = token().flag();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second signal while the flag is already set terminates with the conventional code.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, flag.clone());
        let _ = signal_hook::flag::register(sig, flag.clone());
    }
}
