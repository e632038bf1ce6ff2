//! Built-in robot profiles, embedded in the binary.

use crate::error::ProfileError;
use crate::profile::{Profile, ProfileOrigin};

/// (name, TOML text) of every built-in profile.
pub const BUILTIN_PROFILES: [(&str, &str); 2] = [
    ("mst-m3f", include_str!("../profiles/mst-m3f.toml")),
    ("mst-q", include_str!("../profiles/mst-q.toml")),
];

/// The TOML text of a built-in profile, by name (case-insensitive, `_` = `-`).
pub fn builtin_text(name: &str) -> Option<&'static str> {
    let key = name.to_ascii_lowercase().replace('_', "-");
    BUILTIN_PROFILES
        .iter()
        .find(|(n, _)| *n == key)
        .map(|(_, t)| *t)
}

/// Loads a built-in profile by name.
pub fn builtin(name: &str) -> Result<Profile, ProfileError> {
    let text = builtin_text(name).ok_or_else(|| {
        let names: Vec<&str> = BUILTIN_PROFILES.iter().map(|(n, _)| *n).collect();
        ProfileError::new(format!(
            "no built-in profile `{name}`; built-in profiles are {}",
            names.join(", ")
        ))
        .with_help("or pass the path of a profile file")
    })?;
    Profile::from_toml(
        text,
        ProfileOrigin::Builtin(name.to_ascii_lowercase().replace('_', "-")),
    )
}
