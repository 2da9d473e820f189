//! Typed errors of the safety layer.
//!
//! A safety configuration that is wrong must stop the program before anything moves, and the
//! message must say which value is wrong and why, so every check names its field.

use std::path::PathBuf;

use thiserror::Error;

/// What is wrong with a safety configuration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SafetyError {
    /// A value that is out of its allowed range (or not finite).
    #[error("{field}: {problem}")]
    Invalid {
        /// The offending field, as it is spelt in the TOML file (`limits.max_speed`).
        field: String,
        /// What is wrong with it, including the value.
        problem: String,
    },
    /// A configuration file that cannot be read, parsed or validated.
    #[error("safety config {}: {problem}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// What went wrong (I/O, TOML syntax, unknown field, invalid value).
        problem: String,
    },
}

impl SafetyError {
    /// An [`SafetyError::Invalid`] for `field`.
    pub(crate) fn invalid(field: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            problem: problem.into(),
        }
    }

    /// Checks that `value` is finite and strictly positive.
    pub(crate) fn check_positive(field: &str, value: f64) -> Result<(), Self> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(Self::invalid(
                field,
                format!("must be finite and > 0, got {value}"),
            ))
        }
    }
}
