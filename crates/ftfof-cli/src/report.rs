//! `ftfof report`: the run folder's self-contained `report.html` (inline SVG, no network).

use clap::Args;
use ftfof_study::Ctx;
use miette::Result;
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
    let (events, cancel) = crate::terminal::plain();
    ftfof_study::report::report(&Ctx::new(&events, &cancel), &a.run, a.out.as_deref())?;
    Ok(())
}
