//! Errors, grouped by who has to act: the input's author, the caller, or the environment.

use std::fmt;
use std::path::PathBuf;

/// Result alias for this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// What went wrong, and whose move it is.
#[derive(Debug)]
pub enum Error {
    /// The input is broken or is not what it claims (truncated file, not a normal map, ...).
    /// `code` is a stable machine-readable name (see docs/VALIDATION.md).
    Input { code: &'static str, message: String },
    /// A format or feature this crate does not handle.
    Unsupported(String),
    /// The caller asked for something impossible (bad option combination).
    Parameter(String),
    /// Reading or writing failed.
    Io(std::io::Error),
    /// An error with the file it concerns.
    WithPath { path: PathBuf, source: Box<Error> },
}

impl Error {
    /// An input error with a stable code.
    pub fn input(code: &'static str, message: impl Into<String>) -> Self {
        Error::Input {
            code,
            message: message.into(),
        }
    }

    /// Attach the file this error concerns (only once: the innermost path wins).
    pub fn with_path(self, path: impl Into<PathBuf>) -> Self {
        match self {
            e @ Error::WithPath { .. } => e,
            e => Error::WithPath {
                path: path.into(),
                source: Box::new(e),
            },
        }
    }

    /// The stable code of this error, as used in `error[CODE]: FILE: message`.
    pub fn code(&self) -> &'static str {
        match self {
            Error::Input { code, .. } => code,
            Error::Unsupported(_) => "unsupported",
            Error::Parameter(_) => "parameter",
            Error::Io(_) => "io",
            Error::WithPath { source, .. } => source.code(),
        }
    }

    /// The message without the path.
    pub fn message(&self) -> String {
        match self {
            Error::Input { message, .. } => message.clone(),
            Error::Unsupported(m) | Error::Parameter(m) => m.clone(),
            Error::Io(e) => e.to_string(),
            Error::WithPath { source, .. } => source.message(),
        }
    }

    /// The file this error concerns, if known.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            Error::WithPath { path, .. } => Some(path),
            _ => None,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::WithPath { path, source } => write!(f, "{}: {}", path.display(), source),
            other => f.write_str(&other.message()),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io(e) => Some(e),
            Error::WithPath { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e)
    }
}
