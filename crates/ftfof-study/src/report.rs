//! The report stage: the run folder's self-contained `report.html` (built by `ftfof-report`).

use crate::events::Ctx;
use crate::output::write_atomic;
use crate::say;
use miette::{Result, miette};
use std::path::{Path, PathBuf};

/// Builds the report of run folder `run` and writes it to `out` (default `RUN/report.html`);
/// returns the path written.
pub fn report(ctx: &Ctx<'_>, run: &Path, out: Option<&Path>) -> Result<PathBuf> {
    let page = ftfof_report::build_report(run).map_err(|e| {
        miette!(
            help = "a run folder is what `ftfof run` writes; its manifest.json is required, every other part is optional",
            "cannot build the report of {}: {e}",
            run.display()
        )
    })?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| ftfof_report::default_report_path(run));
    write_atomic(&out, page.as_bytes())?;
    say!(
        ctx,
        "wrote {} ({} KB)",
        out.display(),
        page.len().div_ceil(1024)
    );
    Ok(out)
}
