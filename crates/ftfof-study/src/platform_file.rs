//! Platform files: a `[platform]` table (as `ftfof calibrate` writes it) that replaces a
//! profile's table in the stages that run the platform (acquire, compare, refine).

use crate::events::Ctx;
use crate::say;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use std::path::Path;

/// Replaces the profile's `[platform]` table by the one in platform file `f` (a fitted table
/// of `ftfof calibrate`), checked for `surface`; every stage that runs the platform in a study
/// (acquire, compare, refine) applies the same file.
pub fn apply_platform_file(
    ctx: &Ctx<'_>,
    p: &mut ftfof_profile::Profile,
    f: &Path,
    surface: &str,
) -> Result<()> {
    let table = read_platform_file(f)?;
    let has_custom = table
        .get("surface")
        .and_then(|s| s.as_table())
        .is_some_and(|s| s.contains_key("custom"));
    if has_custom && !surface.eq_ignore_ascii_case("custom") {
        say!(
            ctx,
            "note: {} has a [platform.surface.custom] table, which only --surface custom uses (this run: --surface {})",
            f.display(),
            surface
        );
    }
    p.platform = Some(table);
    // Check the table now, so an error names the file.
    ftfof_platform::PlatformParams::from_profile(p, surface)
        .map_err(|e| miette!("{}: {e}", f.display()))?;
    Ok(())
}

/// Reads a `--platform-file` (or a study's `[acquire] platform_file`): a TOML file with a
/// `[platform]` table (as `ftfof calibrate` writes it) or the table's keys at the top level.
pub fn read_platform_file(path: &Path) -> Result<toml::Table> {
    let text = ftfof_core::fileio::read_capped_to_string(
        path,
        ftfof_core::fileio::MAX_TEXT_BYTES,
        "a platform TOML file",
    )
    .into_diagnostic()
    .wrap_err_with(|| format!("cannot read the platform file {}", path.display()))?;
    let mut t: toml::Table = toml::from_str(&text)
        .map_err(|e| miette!("{}: not a valid TOML file: {e}", path.display()))?;
    Ok(match t.remove("platform") {
        Some(toml::Value::Table(p)) if t.is_empty() => p,
        Some(_) => {
            return Err(miette!(
                "{}: `platform` must be the only top-level table (a [platform] table as `ftfof calibrate` writes it)",
                path.display()
            ));
        }
        None => t,
    })
}
