//! What every service shares: the error reply, and a small message for health checks.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The request could not be decoded (e.g. sent by a newer version).
    BadRequest,
    /// The service understood but cannot do it (device missing, app unknown, ...).
    Unavailable,
    /// The work failed inside the service (model error, adb error, ...).
    Internal,
    Timeout,
    /// The caller may not do this, e.g. use an action id another sender used first.
    Forbidden,
}

/// A service's error reply. `message` says what the user can do about it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("{code:?}: {message}")]
pub struct ServiceError {
    pub code: ErrorCode,
    pub message: String,
}

impl ServiceError {
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

/// A small message with no content, used by tests and health checks.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Heartbeat {
    pub seq: u64,
    pub note: String,
}
