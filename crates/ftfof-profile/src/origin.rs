//! Where a profile came from: embedded or read from a file.
//!
//! Its own module because both the profile resolver ([`crate::profile`]) and the leg resolver
//! ([`crate::leg`], which finds a URDF relative to the profile file) need it, and the leg must
//! not depend on the profile that contains it.

use serde::Serialize;

/// Where a profile came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum ProfileOrigin {
    /// Embedded in the binary, by name.
    Builtin(String),
    /// Read from a file.
    File(String),
}
