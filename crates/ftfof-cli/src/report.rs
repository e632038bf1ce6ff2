//! `ftfof report`: the run folder's self-contained `report.html` (inline SVG, no network).

use crate::output::write_atomic;
use clap::Args;
use miette::{Result, miette};
use std::path::PathBuf;

/// Arguments of `ftfof report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The run folder (manifest.json, profile.toml, sample/, data/, models/, models-mse/,
    /// optimize/, compare/, export/).
    #[arg(long)]
    pub run: PathBuf,
    /// Where to write the page (default: RUN/report.html).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `ftfof report`.
pub fn report(a: ReportArgs) -> Result<()> {
    let page = ftfof_report::build_report(&a.run).map_err(|e| {
        miette!(
            help = "a run folder is what `ftfof run` writes; its manifest.json is required, every other part is optional",
            "cannot build the report of {}: {e}",
            a.run.display()
        )
    })?;
    let out = a
        .out
        .unwrap_or_else(|| ftfof_report::default_report_path(&a.run));
    write_atomic(&out, page.as_bytes())?;
    crate::say!("wrote {} ({} KB)", out.display(), page.len().div_ceil(1024));
    Ok(())
}
