//! The one error type of the demo library.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong with a demonstration or the library.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DemoError {
    /// A value of a demonstration is not what it must be (at write time).
    #[error("field `{field}`: {message}")]
    Field {
        /// The field, e.g. `arms[0].samples[12].time_ns`.
        field: String,
        /// What it holds and what was expected.
        message: String,
    },
    /// A file operation failed.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The failure.
        #[source]
        source: std::io::Error,
    },
    /// A demo file is damaged or not a demo: bad structure, CRC, truncated chunk, wrong
    /// schema or impossible values.
    #[error("{path}: {what}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A demo file of a format version this program does not read.
    #[error("{path}: format version {found}; this lfd reads version {supported}")]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: String,
        /// The version this program reads and writes.
        supported: u32,
    },
    /// A demo with this id exists already; demos are never overwritten.
    #[error("{path}: a demo with this id exists already; demos are never overwritten")]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
    /// No demo has this id.
    #[error("no demo `{id}` in the library {library}")]
    NotFound {
        /// The id.
        id: String,
        /// The library's directory.
        library: PathBuf,
    },
    /// A scripted recording cut short, its outcome never judged: not a demo to recover
    /// (the scripted run that made it performs it again).
    #[error(
        "{path}: a scripted recording cut short before its outcome was judged is not recovered; running the script again replaces it"
    )]
    Unjudged {
        /// The partial file.
        path: PathBuf,
    },
    /// A partial demo is still being recorded by a live writer.
    #[error("{path}: still being recorded by another process")]
    Busy {
        /// The partial file.
        path: PathBuf,
    },
}

impl DemoError {
    /// A [`DemoError::Field`] naming `field`.
    pub fn field(field: &str, message: impl Into<String>) -> Self {
        DemoError::Field { field: field.to_owned(), message: message.into() }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, action: &'static str) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| DemoError::Io { path, action, source }
    }

    pub(crate) fn corrupt(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        DemoError::Corrupt { path: path.into(), what: what.into() }
    }
}
