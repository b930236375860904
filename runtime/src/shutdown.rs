//! Shutdown on SIGTERM or Ctrl-C, bounded in time.
//!
//! Signals are read on a thread of their own with its own small Tokio runtime, so a signal is
//! seen even when every worker of the process's runtime is busy. The first one asks for a
//! graceful stop; a second one exits at once. A role process also calls
//! [`Shutdown::exit_within`]: a Tokio runtime waits, when it is dropped, for every blocking
//! task still running (a long SQLite query, an image decode), so without a bound one such
//! task keeps the process alive long after SIGTERM.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use tokio::signal::unix::{signal as unix_signal, SignalKind};
use tokio::sync::watch;
use tracing::{error, info, warn};

/// A shutdown signal that many tasks can wait on. Created once per process; resolves when
/// SIGTERM or SIGINT arrives, or when [`Shutdown::trigger`] is called (tests).
#[derive(Debug, Clone)]
pub struct Shutdown {
    rx: watch::Receiver<bool>,
    tx: Arc<watch::Sender<bool>>,
    /// After a signal, exit this many milliseconds later whatever is still running (0: wait).
    exit_within_ms: Arc<AtomicU64>,
}

impl Default for Shutdown {
    fn default() -> Self {
        Self::manual()
    }
}

/// How a process ends when a stop signal is not obeyed in time.
const FORCED_EXIT_CODE: i32 = 1;

impl Shutdown {
    /// Listens for SIGTERM and SIGINT (on its own thread; see the module doc). Returns once
    /// the handlers are installed, so a signal sent right after is never the default kill.
    pub fn new() -> Shutdown {
        let shutdown = Shutdown::manual();
        let listener = shutdown.clone();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
        let spawned = std::thread::Builder::new()
            .name("mobileuse-signals".into())
            .spawn(move || listener.listen(ready_tx));
        let ready = match spawned {
            Ok(_) => ready_rx
                .recv_timeout(Duration::from_secs(5))
                .map_err(|e| e.to_string())
                .and_then(|r| r),
            Err(e) => Err(e.to_string()),
        };
        if let Err(e) = ready {
            error!("cannot listen for SIGTERM and Ctrl-C ({e}); stop this process with SIGKILL");
        }
        shutdown
    }

    /// Triggered only by [`Shutdown::trigger`].
    pub fn manual() -> Shutdown {
        let (tx, rx) = watch::channel(false);
        Shutdown {
            rx,
            tx: Arc::new(tx),
            exit_within_ms: Arc::new(AtomicU64::new(0)),
        }
    }

    pub fn trigger(&self) {
        self.tx.send_replace(true);
    }

    pub fn is_triggered(&self) -> bool {
        *self.rx.borrow()
    }

    /// Resolves once shutdown has been asked for.
    pub async fn wait(&self) {
        let mut rx = self.rx.clone();
        let _ = rx.wait_for(|stop| *stop).await;
    }

    /// After a stop signal, the process exits at the latest `grace` later, even when work
    /// is still running (it is abandoned, and logged as such). Without it the process waits
    /// for every blocking task. Has no effect on a [`Shutdown::manual`] one.
    pub fn exit_within(&self, grace: Duration) {
        let ms = u64::try_from(grace.as_millis()).unwrap_or(u64::MAX).max(1);
        self.exit_within_ms.store(ms, Ordering::SeqCst);
    }

    /// The signal thread: install the handlers, report, then wait for signals.
    fn listen(self, ready: std::sync::mpsc::Sender<Result<(), String>>) {
        let runtime = match tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        {
            Ok(runtime) => runtime,
            Err(e) => {
                let _ = ready.send(Err(format!("no runtime for signals: {e}")));
                return;
            }
        };
        runtime.block_on(async move {
            let handlers = unix_signal(SignalKind::terminate())
                .and_then(|term| Ok((term, unix_signal(SignalKind::interrupt())?)));
            let (mut term, mut int) = match handlers {
                Ok(handlers) => handlers,
                Err(e) => {
                    let _ = ready.send(Err(e.to_string()));
                    return;
                }
            };
            let _ = ready.send(Ok(()));
            let first = tokio::select! {
                _ = term.recv() => "SIGTERM",
                _ = int.recv() => "Ctrl-C",
            };
            info!("{first} received, stopping");
            self.trigger();
            let grace_ms = self.exit_within_ms.load(Ordering::SeqCst);
            let deadline = async {
                if grace_ms == 0 {
                    std::future::pending::<()>().await;
                }
                tokio::time::sleep(Duration::from_millis(grace_ms)).await;
            };
            tokio::select! {
                _ = term.recv() => {
                    warn!("second SIGTERM: exiting now");
                    std::process::exit(128 + libc::SIGTERM);
                }
                _ = int.recv() => {
                    warn!("second Ctrl-C: exiting now");
                    std::process::exit(128 + libc::SIGINT);
                }
                () = deadline => {
                    error!(
                        "still busy {grace_ms} ms after {first}; exiting without waiting for the \
                         work in progress"
                    );
                    std::process::exit(FORCED_EXIT_CODE);
                }
            }
        });
    }
}

/// Resolves on the first SIGTERM or SIGINT. Prefer [`Shutdown::new`], which also bounds the
/// exit and reads signals when the runtime is busy.
pub async fn signal() {
    let term = unix_signal(SignalKind::terminate());
    let mut term = match term {
        Ok(term) => term,
        Err(e) => {
            error!("cannot listen for SIGTERM ({e}); waiting for Ctrl-C only");
            let _ = tokio::signal::ctrl_c().await;
            info!("Ctrl-C received, stopping");
            return;
        }
    };
    tokio::select! {
        _ = term.recv() => info!("SIGTERM received, stopping"),
        _ = tokio::signal::ctrl_c() => info!("Ctrl-C received, stopping"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(flavor = "multi_thread")]
    async fn manual_trigger_wakes_every_waiter() {
        let shutdown = Shutdown::manual();
        let waiter = shutdown.clone();
        let handle = tokio::spawn(async move { waiter.wait().await });
        assert!(!shutdown.is_triggered());
        shutdown.trigger();
        tokio::time::timeout(Duration::from_secs(2), handle)
            .await
            .expect("waiter woke")
            .expect("waiter ran");
        assert!(shutdown.is_triggered());
    }
}
