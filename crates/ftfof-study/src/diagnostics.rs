//! Turns library errors into miette diagnostics that show the file, line and column.

use ftfof_profile::ProfileError;
use miette::{Diagnostic, NamedSource, SourceSpan};
use thiserror::Error;

/// A profile error located in its source text.
#[derive(Debug, Error, Diagnostic)]
#[error("{message}")]
#[diagnostic(code(ftfof::profile))]
pub struct ProfileDiagnostic {
    message: String,
    #[source_code]
    src: NamedSource<String>,
    #[label("here")]
    span: Option<SourceSpan>,
    #[help]
    help: Option<String>,
}

impl ProfileDiagnostic {
    /// Wraps `err` with the profile text it refers to.
    pub fn new(err: ProfileError, source_name: &str, text: &str) -> Self {
        let span = err.span.clone().map(|r| {
            let start = r.start.min(text.len());
            let len = r.end.saturating_sub(r.start).min(text.len() - start);
            SourceSpan::new(start.into(), len)
        });
        ProfileDiagnostic {
            message: err.message,
            src: NamedSource::new(source_name, text.to_string()),
            span,
            help: err.help,
        }
    }
}
