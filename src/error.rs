//! One error type for the whole library. Every variant names the offending value so that
//! the CLI and the GUI can show the user what to change.

use thiserror::Error;

/// Errors of pfclab's numerics and scenario handling.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A scenario file could not be read.
    #[error("cannot read scenario file {path}: {reason}")]
    Io { path: String, reason: String },

    /// Writing an output file failed (nothing is left under `path`: writers go through a
    /// temporary file in the same folder that is renamed at the end, see [`crate::fsio`]).
    #[error("cannot write {what} {path}: {reason}")]
    Write { what: String, path: String, reason: String },

    /// A scenario file is not valid TOML or has an unknown key / wrong type.
    #[error("scenario {path}: {reason}")]
    Parse { path: String, reason: String },

    /// A parameter has a non-physical or out-of-range value.
    #[error("{key} = {value}: {reason}")]
    Invalid { key: String, value: String, reason: String },

    /// The Sylvester matrix of the Diophantine equation (20) is singular.
    #[error(
        "PFC design: the Sylvester matrix of sD(s)A(s) + M(s)B(s) = L_d(s) is singular \
         (condition number {cond:.3e}): sD(s) and M(s) share a common factor, closest pair of \
         roots {root_d} (of sD) and {root_m} (of M)"
    )]
    SingularSylvester { cond: f64, root_d: String, root_m: String },

    /// The degree of L_d does not fit (21).
    #[error("PFC design: L_d has degree {got}, but (21) needs degree {expected} for a plant with d = {d}, m = {m}")]
    LdDegree { got: usize, expected: usize, d: usize, m: usize },

    /// A numerical algorithm did not converge.
    #[error("{what} did not converge: {detail}")]
    NoConvergence { what: String, detail: String },

    /// A simulation failed (step-size underflow, non-finite state, ...).
    #[error("simulation failed at t = {t:.6} s: {reason}")]
    Simulation { t: f64, reason: String },

    /// The caller asked to stop (e.g. the app superseded the request).
    #[error("cancelled")]
    Cancelled,

    /// Anything else a user could cause.
    #[error("{0}")]
    Other(String),
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Helper: an `Invalid` error for a key with a value and a reason.
pub(crate) fn invalid(key: &str, value: impl std::fmt::Display, reason: &str) -> Error {
    Error::Invalid { key: key.to_string(), value: value.to_string(), reason: reason.to_string() }
}
