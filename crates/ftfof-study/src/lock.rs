//! One run folder, one process: a study run (`ftfof run`) and a refinement (`ftfof refine`) hold `RUN/run.lock` while they
//! work on a run folder.
//!
//! The lock file is JSON (`{"pid", "host", "started_unix_s", "command"}`), written completely to
//! a temporary file and then hard-linked to `run.lock`, which fails atomically when the lock
//! exists (so no process ever sees a half-written lock). A second process gets an error naming
//! the holder. A lock whose holder is no longer running on this host (killed with SIGKILL, or a
//! second Ctrl-C) is stale: it is taken over with a message. The guard removes the lock when it
//! is dropped, which covers normal exit, every error path and a first Ctrl-C (which stops the
//! stages and returns an error).

use crate::events::Ctx;
use miette::{Result, miette};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The lock file's name inside the run folder.
pub const LOCK_FILE: &str = "run.lock";

/// What a lock file says about its holder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LockInfo {
    /// Process id of the holder.
    pub pid: u32,
    /// Host name of the holder.
    pub host: String,
    /// When the holder took the lock, seconds since the Unix epoch.
    pub started_unix_s: u64,
    /// The holder's subcommand (`run`, `refine`).
    pub command: String,
}

impl LockInfo {
    fn describe(&self) -> String {
        format!(
            "`ftfof {}` (PID {} on host {}, since {})",
            self.command,
            self.pid,
            self.host,
            crate::output::utc_date(self.started_unix_s)
        )
    }
}

/// Holds `RUN/run.lock` until dropped.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Remove only our own lock (a lock taken over by another process after ours was judged
        // stale is theirs).
        if read_lock(&self.path).is_some_and(|l| l.pid == std::process::id() && l.host == host()) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// This machine's host name (`/proc/sys/kernel/hostname`, else `$HOSTNAME`, else "unknown").
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "unknown".into())
}

/// Whether a process with this id is running on this machine and may be an `ftfof` (a PID
/// reused by an unrelated program after the holder died does not keep the lock; when the
/// command line cannot be read, the process is assumed to be the holder).
fn alive(pid: u32) -> bool {
    let dir = format!("/proc/{pid}");
    if !Path::new(&dir).exists() {
        return false;
    }
    match std::fs::read(format!("{dir}/cmdline")) {
        Ok(cmd) => cmd.is_empty() || String::from_utf8_lossy(&cmd).contains("ftfof"),
        Err(_) => true,
    }
}

fn read_lock(path: &Path) -> Option<LockInfo> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// Takes the lock of run folder `dir` (which must exist) for subcommand `command`.
///
/// Errors when another live process holds it, naming that process, or when the lock file cannot
/// be written, naming its path. A stale lock (its process is gone, on this host) is taken over
/// with a message on stderr.
pub fn acquire(ctx: &Ctx<'_>, dir: &Path, command: &str) -> Result<RunLock> {
    let path = dir.join(LOCK_FILE);
    let me = LockInfo {
        pid: std::process::id(),
        host: host(),
        started_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
        command: command.into(),
    };
    // Named as every atomic writer of the toolkit names its temporary file, so that a killed
    // run's debris is recognised ([`ftfof_core::fileio::temp_file_pid`]).
    let tmp = ftfof_core::fileio::temp_path(&dir.join(LOCK_FILE)).expect("a file name");
    let mut text = serde_json::to_string(&me).expect("plain data serialises");
    text.push('\n');
    std::fs::write(&tmp, text.as_bytes()).map_err(|e| {
        miette!(
            "cannot create the lock file {} of run folder {}: {e}",
            path.display(),
            dir.display()
        )
    })?;
    let result = (|| {
        // Two attempts: the second after removing a stale lock.
        for _ in 0..2 {
            match std::fs::hard_link(&tmp, &path) {
                Ok(()) => return Ok(RunLock { path: path.clone() }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => {
                    return Err(miette!(
                        "cannot create the lock file {}: {e}",
                        path.display()
                    ));
                }
            }
            let raw = std::fs::read_to_string(&path).unwrap_or_default();
            match serde_json::from_str::<LockInfo>(&raw) {
                Ok(other) if other.host != me.host || alive(other.pid) => {
                    return Err(miette!(
                        help = format!(
                            "wait for it to finish or stop it; if that process no longer exists (e.g. its machine went down), delete {}",
                            path.display()
                        ),
                        "run folder {} is in use by {}",
                        dir.display(),
                        other.describe()
                    ));
                }
                Ok(other) => ctx.events.warning(&format!(
                    "note: taking over the stale lock {} of {}, which is no longer running",
                    path.display(),
                    other.describe()
                )),
                Err(_) => ctx.events.warning(&format!(
                    "note: taking over the unreadable lock file {}",
                    path.display()
                )),
            }
            // Remove the stale lock only if it is still the one judged stale.
            if std::fs::read_to_string(&path).unwrap_or_default() == raw {
                let _ = std::fs::remove_file(&path);
            }
        }
        let holder = read_lock(&path)
            .map(|l| l.describe())
            .unwrap_or_else(|| "another process".into());
        Err(miette!(
            "run folder {} is in use by {holder}",
            dir.display()
        ))
    })();
    let _ = std::fs::remove_file(&tmp);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_lock_is_refused_a_dead_one_taken_over_and_dropping_releases() {
        let d = tempfile::tempdir().unwrap();
        let lock = acquire(&Ctx::silent(), d.path(), "run").unwrap();
        let info = read_lock(&d.path().join(LOCK_FILE)).unwrap();
        assert_eq!(info.pid, std::process::id());
        // Our own live process holds it: a second acquisition is refused, naming the holder.
        let e = format!(
            "{:?}",
            acquire(&Ctx::silent(), d.path(), "refine").unwrap_err()
        );
        assert!(
            e.contains(&format!("PID {}", std::process::id())) && e.contains("ftfof run"),
            "{e}"
        );
        drop(lock);
        assert!(!d.path().join(LOCK_FILE).exists());
        // A holder that no longer exists (PIDs above the kernel's maximum never do).
        let dead = LockInfo {
            pid: 999_999_999,
            host: host(),
            started_unix_s: 0,
            command: "run".into(),
        };
        std::fs::write(
            d.path().join(LOCK_FILE),
            serde_json::to_string(&dead).unwrap(),
        )
        .unwrap();
        let lock = acquire(&Ctx::silent(), d.path(), "run").unwrap();
        assert_eq!(
            read_lock(&d.path().join(LOCK_FILE)).unwrap().pid,
            std::process::id()
        );
        drop(lock);
        // A PID reused by an unrelated live program after the holder died.
        let mut other = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        // Until it has exec'd, the child is a fork of this test binary (whose name contains
        // "ftfof"): wait for its command line to be `sleep`'s.
        let cmdline = format!("/proc/{}/cmdline", other.id());
        for _ in 0..500 {
            if std::fs::read(&cmdline).is_ok_and(|c| c.starts_with(b"sleep")) {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let reused = LockInfo {
            pid: other.id(),
            ..dead.clone()
        };
        std::fs::write(
            d.path().join(LOCK_FILE),
            serde_json::to_string(&reused).unwrap(),
        )
        .unwrap();
        let taken = acquire(&Ctx::silent(), d.path(), "run");
        let _ = other.kill();
        let _ = other.wait();
        drop(taken.unwrap());
        // A holder on another host cannot be checked, so it is respected.
        let remote = LockInfo {
            host: format!("{}-elsewhere", host()),
            ..dead
        };
        std::fs::write(
            d.path().join(LOCK_FILE),
            serde_json::to_string(&remote).unwrap(),
        )
        .unwrap();
        assert!(acquire(&Ctx::silent(), d.path(), "run").is_err());
    }
}
