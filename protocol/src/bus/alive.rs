//! Liveliness: the tokens that say a process (or a device) is there, and who holds one now.

use std::time::Duration;

use super::{zerr, Bus, BusError};

/// A liveliness token on the bus; dropping it says "gone" to everyone watching the key.
#[derive(Debug)]
pub struct AliveToken {
    _token: zenoh::liveliness::LivelinessToken,
}

impl Bus {
    /// Declares this process's liveliness token (`alive/{role}/{instance}`). Keep it for as
    /// long as the process is alive.
    pub async fn declare_alive(&self) -> Result<AliveToken, BusError> {
        let key = self.keys.alive(self.sender.role, &self.sender.instance);
        self.declare_token(&key).await
    }

    /// Declares a liveliness token on `key` (e.g. a device's `device/{serial}/alive`).
    pub async fn declare_token(&self, key: &str) -> Result<AliveToken, BusError> {
        let token = self
            .session
            .liveliness()
            .declare_token(key.to_owned())
            .await
            .map_err(zerr)?;
        Ok(AliveToken { _token: token })
    }

    /// The liveliness tokens alive now under `key` (e.g. `alive/**`).
    pub async fn alive_keys(&self, key: &str) -> Result<Vec<String>, BusError> {
        let replies = self
            .session
            .liveliness()
            .get(key.to_owned())
            .timeout(Duration::from_secs(2))
            .await
            .map_err(zerr)?;
        let mut keys = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result() {
                keys.push(sample.key_expr().as_str().to_owned());
            }
        }
        Ok(keys)
    }
}
