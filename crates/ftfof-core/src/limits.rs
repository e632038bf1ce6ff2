//! Size limits on files of outside input, and the one bounded reader every crate uses for them.
//!
//! Every whole-file reader of a profile, study file, recording, model or checkpoint goes through
//! [`read_capped`] / [`read_capped_to_string`]: a file above its limit is refused with a
//! [`ReadError::TooLarge`] naming the file, its size and the limit, before it is read whole. The
//! size is checked twice: from the metadata first (so a 10 GB file is refused without reading
//! a byte of it), then by reading through `take(limit + 1)`, because character devices and
//! pipes (`/dev/zero`, a FIFO) report a metadata size of 0 and would otherwise be read until
//! memory runs out.
//!
//! The limits are generous multiples of what the formats can legitimately need, so that no real
//! file comes near them; they exist to turn "the process was killed for exhausting memory" into
//! a clear error.

use std::io::Read;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_within_the_limit_is_read_whole() {
        let d = std::env::temp_dir().join(format!("ftfof-limits-{}", std::process::id()));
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
}
