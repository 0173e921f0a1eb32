//! One error type for the whole engine. Every user-facing error names the file,
//! the entry (key, line, cell, field) and what was expected, so that the binary
//! can print it and exit non-zero without a panic.

use std::path::PathBuf;

/// Errors of the engine. Modules add variants as they need them; keep messages
/// in the form "FILE: ENTRY: what was found, what was expected".
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input file (dictionary, mesh, field, checkpoint) is malformed.
    #[error("{file}: {entry}: {message}")]
    Input {
        file: PathBuf,
        entry: String,
        message: String,
    },
    /// An I/O operation on a named file failed.
    #[error("{file}: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The coupling peer (cylflowFoam) failed, stalled, or sent bad data.
    #[error("coupling: {0}")]
    Coupling(String),
    /// A numerical or physical invariant failed at run time (NaN, lost particle...).
    #[error("{0}")]
    Runtime(String),
}

impl Error {
    /// Shorthand for [`Error::Input`].
    pub fn input(
        file: impl Into<PathBuf>,
        entry: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Input {
            file: file.into(),
            entry: entry.into(),
            message: message.into(),
        }
    }

    /// A run-time error of a particle stage, with the stage, the step and
    /// the time in front (other kinds are returned as they are: they name
    /// their file already).
    pub fn in_stage(self, stage: &str, step: u64, time: f64) -> Self {
        match self {
            Error::Runtime(m) => Error::Runtime(format!(
                "particle step {step} (t = {} s), stage {stage}: {m}",
                crate::times::display_time(time)
            )),
            other => other,
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(file: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            file: file.into(),
            source,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// The words that open a panic's report ([`panic_report`]), which no
/// error of a case ever shows (the tests of bad input look for them).
pub const INTERNAL_ERROR: &str = "cylflow: internal error";

/// What the binary prints for a panic instead of Rust's own message
/// (`cylflow`'s panic hook): a panic is a bug of cylflow, never a fault of
/// the case, so the line says so, where it happened and what to send, in
/// the voice of the other log lines. `payload` and `location` are the
/// panic's ([`std::panic::PanicHookInfo`]), `thread` the name of the thread
/// it happened on, if it has one (the background writer, a worker).
pub fn panic_report(
    payload: &(dyn std::any::Any + Send),
    location: Option<&std::panic::Location<'_>>,
    thread: Option<&str>,
) -> String {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into());
    let at = location.map_or(String::new(), |l| {
        format!(" at {}:{}:{}", l.file(), l.line(), l.column())
    });
    let on = thread.map_or(String::new(), |t| format!(" (thread {t})"));
    format!(
        "{INTERNAL_ERROR}{at}{on}: {what}\n\
         cylflow: this is a bug in cylflow, not a fault of the case: please report it with \
         the case and this log (RUST_BACKTRACE=1 adds a backtrace)"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two payloads `panic!` makes (a literal, a formatted message)
    /// and one of neither kind, with and without a location.
    #[test]
    fn a_panic_is_reported_as_an_internal_error_with_its_place() {
        let here = std::panic::Location::caller();
        let literal: Box<dyn std::any::Any + Send> = Box::new("index out of bounds");
        let text = panic_report(literal.as_ref(), Some(here), Some("main"));
        assert!(
            text.starts_with(&format!(
                "cylflow: internal error at {}:{}:{} (thread main): index out of bounds\n",
                here.file(),
                here.line(),
                here.column()
            )),
            "{text}"
        );
        assert!(text.contains("not a fault of the case"), "{text}");
        let formatted: Box<dyn std::any::Any + Send> = Box::new(format!("step {}", 7));
        assert!(
            panic_report(formatted.as_ref(), None, None)
                .starts_with("cylflow: internal error: step 7\n")
        );
        let other: Box<dyn std::any::Any + Send> = Box::new(42u8);
        assert!(
            panic_report(other.as_ref(), None, None)
                .starts_with("cylflow: internal error: no message\n")
        );
    }
}
