//! The one error type of the inference engine.

use std::fmt;

/// What went wrong, in a form a caller can branch on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The text is not JSON; the error carries its line and column.
    Syntax,
    /// A value has the wrong JSON type, or a field is unknown or missing.
    Schema,
    /// The model is well-formed JSON but not a valid model: a wrong shape, a
    /// column that does not sum to 1, an unknown name, ...
    Invalid,
}

/// An error of the inference engine: what kind, where (the JSON path of the
/// offending value, such as `modalities[0].A`), and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct Error {
    kind: ErrorKind,
    path: String,
    message: String,
}

impl Error {
    pub(crate) fn new(kind: ErrorKind, path: impl Into<String>, message: impl Into<String>) -> Self {
        Error { kind, path: path.into(), message: message.into() }
    }

    pub(crate) fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        Error::new(ErrorKind::Invalid, path, message)
    }

    /// The kind of error.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The JSON path of the offending value (empty for the whole document).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// What is wrong and what was expected.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for Error {}
