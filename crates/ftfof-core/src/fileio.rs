//! File I/O shared by every crate: the bounded reader for files of outside input, with its size
//! limits, and the one atomic writer.
//!
//! **Reading.** Every whole-file reader of a profile, study file, recording, model or checkpoint
//! goes through [`read_capped`] / [`read_capped_to_string`]: a file above its limit is refused
//! with a [`ReadError::TooLarge`] naming the file, its size and the limit, before it is read
//! whole. The size is checked twice: from the metadata first (so a 10 GB file is refused without
//! reading a byte of it), then by reading through `take(limit + 1)`, because character devices
//! and pipes (`/dev/zero`, a FIFO) report a metadata size of 0 and would otherwise be read until
//! memory runs out.
//!
//! The limits are generous multiples of what the formats can legitimately need, so that no real
//! file comes near them; they exist to turn "the process was killed for exhausting memory" into
//! a clear error.
//!
//! **Writing.** Every output file of the toolkit is written by [`write_atomic`] /
//! [`write_atomic_with`]: the bytes go to a temporary file `.NAME.tmp-PID` in the target's own
//! directory (so the rename never crosses a file system), which is optionally synced to disk and
//! then renamed over the target. A reader therefore sees either the old file or the new one,
//! never a half-written one; on any error the temporary file is removed and the target is left
//! as it was. A process killed between create and rename leaves the temporary file behind;
//! [`temp_file_pid`] recognises such debris by its name.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Limit for TOML and JSON text: profiles, study files, `meta.json`, model sidecars, trajectory
/// files, data-set and run manifests. The largest legitimate one is a sidecar or manifest of a
/// few hundred kB; 16 MiB is the same cap the URDF reader uses.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// Limit for a recording's CSV series (`traj.csv`, `force.csv`, `imu.csv`) and for the
/// climbable-set `trajectories.csv`. The virtual platform simulates at most 600 000 samples a
/// trial (about 60 MB of `force.csv`, its widest file); 256 MiB is four times that, over an hour
/// of a real 1 kHz recording for what is a single step of a few seconds.
pub const MAX_SERIES_BYTES: u64 = 256 << 20;

/// Limit for binary model files and training/optimisation checkpoints (`.safetensors`,
/// `checkpoint.*`, NSGA-II `checkpoint.json`). The paper's GRU (H = 64) is about 60 kB and its
/// checkpoint (weights + Adam moments) about 200 kB; 1 GiB admits a GRU of hidden size ~4000
/// with its optimiser state, far beyond anything this toolkit trains in reasonable time.
pub const MAX_MODEL_BYTES: u64 = 1 << 30;

/// Why a bounded read failed.
#[derive(Debug, Error)]
#[error("{}: {}", self.path().display(), self.reason())]
pub enum ReadError {
    /// The file could not be opened or read (missing, permission, not UTF-8 text).
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than the limit for its kind.
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size in bytes: exact when `size_known`, otherwise the number of bytes read before
        /// giving up (the file is at least that large).
        size: u64,
        /// Whether `size` is the file's exact size (from its metadata) or a lower bound (a
        /// device or pipe whose metadata says nothing).
        size_known: bool,
        /// The limit that was exceeded, bytes.
        limit: u64,
        /// What kind of file this is, e.g. "a profile TOML file".
        what: &'static str,
    },
}

impl ReadError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            ReadError::Io { path, .. } | ReadError::TooLarge { path, .. } => path,
        }
    }

    /// The message without the file name, for reports that print the file separately.
    pub fn reason(&self) -> String {
        match self {
            ReadError::Io { source, .. } => source.to_string(),
            ReadError::TooLarge {
                size,
                size_known,
                limit,
                what,
                ..
            } => format!(
                "{} is over the {} limit for {what}; refusing to read it (is this the right file?)",
                size_text(*size, *size_known),
                bytes_text(*limit)
            ),
        }
    }

    /// Whether this is [`ReadError::TooLarge`].
    pub fn is_too_large(&self) -> bool {
        matches!(self, ReadError::TooLarge { .. })
    }
}

fn size_text(size: u64, known: bool) -> String {
    if known {
        format!("its size {}", bytes_text(size))
    } else {
        format!("its content (more than {})", bytes_text(size - 1))
    }
}

/// `17825792` → "17 MiB (17825792 bytes)"; small values in bytes only.
fn bytes_text(b: u64) -> String {
    if b >= 1 << 20 {
        let mib = b as f64 / (1u64 << 20) as f64;
        if b.is_multiple_of(1 << 20) {
            format!("{} MiB", b >> 20)
        } else {
            format!("{mib:.1} MiB ({b} bytes)")
        }
    } else {
        format!("{b} bytes")
    }
}

/// Reads the whole of `path`, refusing it with [`ReadError::TooLarge`] when it holds more than
/// `limit` bytes. `what` names the kind of file in the message ("a profile TOML file").
pub fn read_capped(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.len() > limit {
        return Err(ReadError::TooLarge {
            path: path.to_path_buf(),
            size: meta.len(),
            size_known: true,
            limit,
            what,
        });
    }
    // The metadata length is only a hint for pre-allocation (0 for devices and pipes), and the
    // file may grow while it is read: the `take` is what actually bounds memory.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            size_known: false,
            limit,
            what,
        });
    }
    Ok(bytes)
}

/// [`read_capped`] for text: the content must also be UTF-8 (an [`ReadError::Io`] of kind
/// `InvalidData` otherwise, as `std::fs::read_to_string` reports it).
pub fn read_capped_to_string(
    path: &Path,
    limit: u64,
    what: &'static str,
) -> Result<String, ReadError> {
    let bytes = read_capped(path, limit, what)?;
    String::from_utf8(bytes).map_err(|e| ReadError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        ),
    })
}

/// How [`write_atomic_with`] writes. [`WriteOptions::DURABLE`] (the [`Default`]) is what
/// [`write_atomic`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// Sync the temporary file to disk before the rename (and, best effort, the directory after
    /// it). Without it the rename is still atomic for readers; only durability across a power
    /// cut is left to the OS, which is what many small files written in a row want (a data
    /// set's trial files, whose manifest is written last with the sync).
    pub sync: bool,
    /// Create the target's missing parent directories first. Off, a missing directory is an
    /// error ([`WriteError::Io`] at [`WriteStep::CreateTemp`]), for writers whose caller must
    /// have made the folder (a model file lands in a folder the trainer created).
    pub create_dirs: bool,
}

impl WriteOptions {
    /// Synced to disk, parent directories created.
    pub const DURABLE: WriteOptions = WriteOptions {
        sync: true,
        create_dirs: true,
    };

    /// These options without the sync to disk.
    pub const fn without_sync(self) -> Self {
        WriteOptions {
            sync: false,
            ..self
        }
    }

    /// These options without creating parent directories.
    pub const fn without_create_dirs(self) -> Self {
        WriteOptions {
            create_dirs: false,
            ..self
        }
    }
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions::DURABLE
    }
}

/// The step of an atomic write that failed, so that a caller can tell "the folder is missing"
/// from "the disk is full" without parsing the message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteStep {
    /// Creating the temporary file.
    CreateTemp,
    /// Writing the bytes into it.
    Write,
    /// Syncing it to disk.
    Sync,
    /// Renaming it over the target.
    Rename,
}

/// Why an atomic write failed. The target is left as it was and the temporary file is removed.
#[derive(Debug, Error)]
pub enum WriteError {
    /// The path has no file name (`/`, `dir/..`), so there is nothing to rename onto.
    #[error("{}: not a file path (it has no file name)", path.display())]
    NoFileName {
        /// The path given.
        path: PathBuf,
    },
    /// A missing parent directory could not be created.
    #[error("{}: {source}", dir.display())]
    CreateDir {
        /// The file that was to be written.
        path: PathBuf,
        /// The directory that could not be created.
        dir: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Creating, writing, syncing or renaming the temporary file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file that was to be written.
        path: PathBuf,
        /// The temporary file (already removed again).
        temp: PathBuf,
        /// Which step failed.
        step: WriteStep,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

impl WriteError {
    /// The file that was to be written.
    pub fn path(&self) -> &Path {
        match self {
            WriteError::NoFileName { path }
            | WriteError::CreateDir { path, .. }
            | WriteError::Io { path, .. } => path,
        }
    }

    /// The underlying I/O error, if there is one.
    pub fn io_error(&self) -> Option<&std::io::Error> {
        match self {
            WriteError::NoFileName { .. } => None,
            WriteError::CreateDir { source, .. } | WriteError::Io { source, .. } => Some(source),
        }
    }
}

/// Prefix and separator of the temporary file name `.NAME.tmp-PID`.
const TEMP_MARK: &str = ".tmp-";

/// The temporary file [`write_atomic`] uses for `path` in this process: `.NAME.tmp-PID` in the
/// same directory, or `None` when `path` has no file name. The name is fixed (the run folder
/// recognises it as debris, see [`temp_file_pid`]), so two concurrent writes of the same path
/// from one process are not supported; the toolkit never does that.
pub fn temp_path(path: &Path) -> Option<PathBuf> {
    let name = path.file_name()?;
    Some(path.with_file_name(format!(
        ".{}{TEMP_MARK}{}",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// If `file_name` is the name of an atomic writer's temporary file (`.NAME.tmp-PID`), the PID of
/// the process that wrote it: a file whose process no longer runs is debris of a killed write.
pub fn temp_file_pid(file_name: &str) -> Option<u32> {
    file_name
        .strip_prefix('.')
        .and_then(|n| n.rsplit_once(TEMP_MARK))
        .and_then(|(_, pid)| pid.parse::<u32>().ok())
}

/// Writes `bytes` to `path` atomically with [`WriteOptions::DURABLE`]: parent directories
/// created, a temporary file in the same directory, synced to disk, renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(path, bytes, WriteOptions::DURABLE)
}

/// Writes `bytes` to `path` atomically (see the module doc) with the given options.
pub fn write_atomic_with(path: &Path, bytes: &[u8], opts: WriteOptions) -> Result<(), WriteError> {
    let Some(temp) = temp_path(path) else {
        return Err(WriteError::NoFileName {
            path: path.to_path_buf(),
        });
    };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    if opts.create_dirs
        && let Some(dir) = dir
    {
        std::fs::create_dir_all(dir).map_err(|source| WriteError::CreateDir {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
            source,
        })?;
    }
    let result = (|| -> Result<(), (WriteStep, std::io::Error)> {
        let mut f = std::fs::File::create(&temp).map_err(|e| (WriteStep::CreateTemp, e))?;
        f.write_all(bytes).map_err(|e| (WriteStep::Write, e))?;
        if opts.sync {
            f.sync_all().map_err(|e| (WriteStep::Sync, e))?;
        }
        drop(f);
        std::fs::rename(&temp, path).map_err(|e| (WriteStep::Rename, e))
    })();
    match result {
        Ok(()) => {
            if opts.sync {
                sync_dir(dir.unwrap_or(Path::new(".")));
            }
            Ok(())
        }
        Err((step, source)) => {
            // Not after a failed create: the name may then belong to something that is not ours
            // (a directory of that name), and there is no file of ours to remove.
            if step != WriteStep::CreateTemp {
                let _ = std::fs::remove_file(&temp);
            }
            Err(WriteError::Io {
                path: path.to_path_buf(),
                temp,
                step,
                source,
            })
        }
    }
}

/// Syncs a directory so that a rename in it survives a power cut. Best effort: the new file is
/// complete and in place by now, and some file systems refuse to sync a directory, which must
/// not turn a write that has happened into an error.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_within_the_limit_is_read_whole() {
        let d = std::env::temp_dir().join(format!("ftfof-fileio-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("ok.txt");
        std::fs::write(&p, "hello").unwrap();
        assert_eq!(
            read_capped_to_string(&p, 5, "a test file").unwrap(),
            "hello"
        );
        let e = read_capped(&p, 4, "a test file").unwrap_err();
        match &e {
            ReadError::TooLarge {
                size,
                size_known,
                limit,
                ..
            } => assert_eq!((*size, *size_known, *limit), (5, true, 4)),
            other => panic!("{other:?}"),
        }
        let msg = e.to_string();
        assert!(msg.contains("ok.txt"), "{msg}");
        assert!(msg.contains("its size 5 bytes"), "{msg}");
        assert!(
            msg.contains("over the 4 bytes limit for a test file"),
            "{msg}"
        );
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        let e = read_capped_to_string(&p, 16, "a test file").unwrap_err();
        assert!(e.to_string().contains("not UTF-8"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_device_whose_metadata_size_is_zero_is_still_bounded() {
        let e = read_capped(Path::new("/dev/zero"), 1 << 20, "a profile TOML file").unwrap_err();
        match &e {
            ReadError::TooLarge {
                size, size_known, ..
            } => assert_eq!((*size, *size_known), ((1 << 20) + 1, false)),
            other => panic!("{other:?}"),
        }
        assert!(
            e.to_string()
                .contains("/dev/zero: its content (more than 1 MiB) is over the 1 MiB limit for a profile TOML file"),
            "{e}"
        );
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let e = read_capped(Path::new("/nonexistent/x.toml"), 10, "x").unwrap_err();
        assert!(matches!(e, ReadError::Io { .. }));
        assert!(e.to_string().starts_with("/nonexistent/x.toml: "), "{e}");
    }

    #[test]
    fn sizes_print_in_mib_when_large() {
        assert_eq!(bytes_text(16 << 20), "16 MiB");
        assert_eq!(bytes_text((16 << 20) + 1), "16.0 MiB (16777217 bytes)");
        assert_eq!(bytes_text(512), "512 bytes");
    }
    /// A fresh, empty folder for one test (removed by the test on success).
    fn scratch(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ftfof-fileio-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn an_atomic_write_creates_and_overwrites_and_leaves_no_temporary_file() {
        let d = scratch("overwrite");
        let p = d.join("out.json");
        write_atomic(&p, b"first, longer content").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"first, longer content");
        // Overwriting with shorter content replaces the file whole (no tail of the old one).
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        write_atomic_with(&p, b"", WriteOptions::DURABLE.without_sync()).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"");
        assert_eq!(names(&d), ["out.json"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn parent_directories_are_created_only_when_asked() {
        let d = scratch("dirs");
        let p = d.join("a/b/out.csv");
        let e =
            write_atomic_with(&p, b"x", WriteOptions::DURABLE.without_create_dirs()).unwrap_err();
        match &e {
            WriteError::Io { step, source, .. } => {
                assert_eq!(*step, WriteStep::CreateTemp);
                assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(e.path(), p);
        assert!(names(&d).is_empty(), "{:?}", names(&d));
        write_atomic(&p, b"x").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"x");
        assert_eq!(names(&d.join("a/b")), ["out.csv"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_failed_rename_removes_the_temporary_file_and_leaves_the_target_alone() {
        let d = scratch("rename");
        // A non-empty directory under the target's name: the rename of a file over it fails.
        let p = d.join("target");
        std::fs::create_dir_all(p.join("inside")).unwrap();
        let e = write_atomic(&p, b"new content").unwrap_err();
        match &e {
            WriteError::Io { step, temp, .. } => {
                assert_eq!(*step, WriteStep::Rename);
                assert!(!temp.exists(), "{} left behind", temp.display());
            }
            other => panic!("{other:?}"),
        }
        assert!(
            e.to_string().starts_with(&format!("{}: ", p.display())),
            "{e}"
        );
        assert!(std::error::Error::source(&e).is_some());
        assert_eq!(names(&d), ["target"]);
        assert_eq!(names(&p), ["inside"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_failed_create_keeps_the_old_file_and_what_holds_the_temporary_name() {
        let d = scratch("create");
        let p = d.join("model.json");
        write_atomic(&p, b"old").unwrap();
        // Something that is not ours holds the temporary name: the write fails before touching
        // the target, and the thing is not removed.
        let temp = temp_path(&p).unwrap();
        std::fs::create_dir(&temp).unwrap();
        let e = write_atomic(&p, b"new").unwrap_err();
        assert!(
            matches!(
                e,
                WriteError::Io {
                    step: WriteStep::CreateTemp,
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert!(temp.is_dir());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_parent_that_is_a_file_is_a_create_dir_error_naming_it() {
        let d = scratch("parent-file");
        let f = d.join("plain");
        std::fs::write(&f, "x").unwrap();
        let e = write_atomic(&f.join("sub/out.txt"), b"y").unwrap_err();
        match &e {
            WriteError::CreateDir { path, .. } => assert_eq!(path, &f.join("sub/out.txt")),
            other => panic!("{other:?}"),
        }
        assert!(e.io_error().is_some());
        assert_eq!(names(&d), ["plain"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_path_without_a_file_name_is_refused() {
        for p in ["/", "some/dir/.."] {
            let e = write_atomic(Path::new(p), b"x").unwrap_err();
            assert!(matches!(e, WriteError::NoFileName { .. }), "{p}: {e:?}");
            assert!(e.io_error().is_none());
            assert!(e.to_string().contains("no file name"), "{e}");
        }
    }

    #[test]
    fn the_temporary_name_is_recognised_as_debris() {
        let t = temp_path(Path::new("run/models/fd.safetensors")).unwrap();
        let pid = std::process::id();
        assert_eq!(
            t,
            Path::new(&format!("run/models/.fd.safetensors.tmp-{pid}"))
        );
        let name = t.file_name().unwrap().to_str().unwrap();
        assert_eq!(temp_file_pid(name), Some(pid));
        assert_eq!(
            temp_path(Path::new("x")).unwrap(),
            Path::new(&format!(".x.tmp-{pid}"))
        );
        assert_eq!(temp_file_pid(".notes.tmp-abc"), None);
        assert_eq!(temp_file_pid("fd.json.tmp-12"), None);
        assert_eq!(temp_file_pid(".fd.json.tmp-12"), Some(12));
    }
}
