//! The one error type of the core crate: everything a user can get wrong.

use std::path::PathBuf;

/// Errors from loading scenes and images, validating parameters and shaping buffers.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read. What the operating system said is the error's
    /// `source()`, not repeated in its message: a report that prints the chain, such as
    /// anyhow's `{:#}`, would say it twice.
    #[error("cannot read {path}")]
    Io {
        /// The file in question.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A glTF file is malformed, truncated or refers to data that is missing.
    #[error("{path}: not a usable glTF file: {message}")]
    Gltf {
        /// The file in question.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// An image (environment map, texture) could not be decoded or encoded.
    #[error("{path}: {message}")]
    Image {
        /// The file in question.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A parameter is outside the range where it means anything.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter {
        /// The parameter's name as it appears in the API and on the command line.
        name: &'static str,
        /// Why it was rejected.
        message: String,
    },
    /// Two buffers that must describe the same image do not.
    #[error("size mismatch: {0}")]
    SizeMismatch(String),
    /// A scene that has nothing to render.
    #[error("empty scene: {0}")]
    EmptyScene(String),
    /// A `builtin:` name that does not exist.
    #[error("unknown built-in `{name}`; known: {known}")]
    UnknownBuiltin {
        /// What was asked for.
        name: String,
        /// What exists.
        known: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn param(name: &'static str, message: impl Into<String>) -> Self {
        Error::InvalidParameter {
            name,
            message: message.into(),
        }
    }
}

/// Result with the core [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
