//! Deadlines for tests: every await of a test has one, so a hang fails fast with its name.

use std::future::Future;
use std::time::Duration;

/// Awaits `future` for at most `seconds`, panicking with `what` when it takes longer.
pub async fn within<F: Future>(seconds: u64, what: &str, future: F) -> F::Output {
    tokio::time::timeout(Duration::from_secs(seconds), future)
        .await
        .unwrap_or_else(|_| panic!("{what} did not finish within {seconds} s"))
}
