//! The one error type of igmn-sim.

use thiserror::Error;

/// What can go wrong in the simulator, always from caller-supplied data.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A number that must be finite is not.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// What the value is.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// An action or observation of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Dimension {
        /// What the vector is.
        what: &'static str,
        /// Needed length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A world description that cannot be simulated.
    #[error("invalid world: {0}")]
    InvalidWorld(String),
    /// A start pose that overlaps an obstacle.
    #[error("the robot's start pose ({x}, {y}) overlaps an obstacle")]
    BlockedStart {
        /// x of the pose.
        x: f64,
        /// y of the pose.
        y: f64,
    },
    /// `step` after the episode ended, or before `reset`.
    #[error("the episode is over: call reset")]
    EpisodeOver,
    /// A malformed trace file.
    #[error("trace line {line}: {msg}")]
    Trace {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        msg: String,
    },
}

/// Result type of igmn-sim.
pub type Result<T> = std::result::Result<T, SimError>;

pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SimError::NonFinite { what, value })
    }
}
