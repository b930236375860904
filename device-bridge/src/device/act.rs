//! An action request, from checks to outcome: exactly once per action id, validated before
//! anything touches the phone, one at a time per phone, performed and settled under one
//! deadline.

use std::sync::Arc;
use std::time::{Duration, Instant};

use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionRequest, ActionStatus, FrameMeta, Point, Sender,
    SettleOptions, SettleReport,
};
use tracing::{debug, info, warn, Instrument};

use super::frames::Settled;
use super::{BridgeError, Device};
use crate::capture::CachedFrame;
use crate::{apps, keycodes, text};

/// What running an action came to, before it becomes an [`ActionOutcome`].
struct Ran {
    status: ActionStatus,
    frame_after: Option<FrameMeta>,
    execute_ms: u32,
    settle_ms: u32,
    settle: Option<SettleReport>,
}

impl Ran {
    fn executed(execute_ms: u32, frame: &CachedFrame, settled: Settled) -> Self {
        Self {
            status: ActionStatus::Executed,
            frame_after: Some(frame.meta.clone()),
            execute_ms,
            settle_ms: settled.settle_ms,
            settle: Some(settled.report),
        }
    }

    fn rejected(error: String) -> Self {
        Self {
            status: ActionStatus::Rejected { error },
            frame_after: None,
            execute_ms: 0,
            settle_ms: 0,
            settle: None,
        }
    }

    fn failed(error: String, started: Instant) -> Self {
        Self {
            status: ActionStatus::Failed { error },
            frame_after: None,
            execute_ms: started.elapsed().as_millis() as u32,
            settle_ms: 0,
            settle: None,
        }
    }

    fn outcome(self, action_id: ActionId) -> ActionOutcome {
        ActionOutcome {
            action_id,
            status: self.status,
            frame_after: self.frame_after,
            duplicate: false,
            execute_ms: self.execute_ms,
            settle_ms: self.settle_ms,
            settle: self.settle,
        }
    }
}

impl Device {
    /// Executes `request` at most once per action id, for the sender that used the id first
    /// (see [`OnceTable`]); the same id from another sender is refused.
    pub async fn act(
        &self,
        sender: &Sender,
        request: ActionRequest,
    ) -> Result<ActionOutcome, BridgeError> {
        let id = request.action_id.clone();
        let span = tracing::info_span!("act", action_id = %id, action = request.action.name());
        self.once
            .run(&id, sender, || self.execute(request).instrument(span))
            .await
            .map_err(BridgeError::ActionIdTaken)
    }

    fn check_point(&self, p: Point, what: &str) -> Result<(), BridgeError> {
        let screen = self.screen();
        let inside =
            p.x >= 0 && p.y >= 0 && (p.x as u32) < screen.width && (p.y as u32) < screen.height;
        if inside {
            Ok(())
        } else {
            Err(BridgeError::Rejected(format!(
                "{what} ({}, {}) is outside the {}x{} screen; coordinates are device pixels, 0 <= x < {} and 0 <= y < {}",
                p.x, p.y, screen.width, screen.height, screen.width, screen.height
            )))
        }
    }

    /// Checks an action before anything touches the device.
    fn validate(&self, action: &Action) -> Result<(), BridgeError> {
        const MAX_WAIT_MS: u32 = 60_000;
        match action {
            Action::Click { coordinate } => self.check_point(*coordinate, "click point"),
            Action::LongPress { coordinate, time_ms } => {
                self.check_point(*coordinate, "long-press point")?;
                if *time_ms == 0 || *time_ms > MAX_WAIT_MS {
                    return Err(BridgeError::Rejected(format!(
                        "long_press time_ms {time_ms} must be between 1 and {MAX_WAIT_MS}"
                    )));
                }
                Ok(())
            }
            Action::Swipe { coordinate, coordinate2 } => {
                self.check_point(*coordinate, "swipe start")?;
                self.check_point(*coordinate2, "swipe end")
            }
            Action::Type { text } if text.is_empty() => Err(BridgeError::Rejected("type needs a non-empty text".into())),
            Action::Type { text } if text.chars().any(|c| c.is_control() && c != '\n' && c != '\t') => Err(BridgeError::Rejected(
                "type text holds control characters other than newline and tab; remove them".into(),
            )),
            Action::Key { text } => keycodes::parse_key(text).map(|_| ()).map_err(|e| BridgeError::Rejected(e.to_string())),
            Action::Wait { time_ms } if *time_ms > MAX_WAIT_MS => Err(BridgeError::Rejected(format!(
                "wait time_ms {time_ms} is over the limit of {MAX_WAIT_MS}; wait in several steps"
            ))),
            Action::Open { text } => {
                let info = self.info();
                apps::resolve(&info.apps, text).map(|_| ()).map_err(|e| BridgeError::Rejected(e.to_string()))
            }
            Action::TakeNote { .. } | Action::Answer { .. } | Action::Terminate { .. } => Err(BridgeError::Rejected(format!(
                "`{}` is handled by the operator, not the device bridge; do not send it to device/*/act",
                action.name()
            ))),
            _ => Ok(()),
        }
    }

    async fn execute(&self, request: ActionRequest) -> ActionOutcome {
        let ran = match self.validate(&request.action) {
            Err(e) => {
                info!("rejected: {e}");
                Ran::rejected(e.to_string())
            }
            Ok(()) => {
                let _one_at_a_time = self.act_lock.lock().await;
                self.run_within_deadline(&request).await
            }
        };
        ran.outcome(request.action_id)
    }

    /// Performs the action and settles the frame after it, both under the action's deadline.
    async fn run_within_deadline(&self, request: &ActionRequest) -> Ran {
        let deadline_ms = self.deadline_ms(&request.action, &request.settle);
        let started = Instant::now();
        let work = async {
            self.perform(&request.action).await?;
            let execute_ms = started.elapsed().as_millis() as u32;
            let (frame, settled) = self.settled_frame(&request.settle).await?;
            if let Some(form) = request.then_encode.clone() {
                let early = frame.clone();
                tokio::spawn(async move {
                    if let Err(e) = early.render(&form).await {
                        debug!("cannot encode frame {} ahead: {e}", early.meta.frame_id);
                    }
                });
            }
            Ok::<(u32, Arc<CachedFrame>, Settled), BridgeError>((execute_ms, frame, settled))
        };
        match tokio::time::timeout(Duration::from_millis(u64::from(deadline_ms)), work).await {
            Ok(Ok((execute_ms, frame, settled))) => {
                let r = &settled.report;
                info!(
                    execute_ms,
                    settle_ms = settled.settle_ms,
                    settle_wait_ms = r.wait_ms,
                    captures = r.captures,
                    stable = r.stable,
                    frame_id = %frame.meta.frame_id,
                    "executed"
                );
                Ran::executed(execute_ms, &frame, settled)
            }
            Ok(Err(BridgeError::Rejected(error))) => Ran::rejected(error),
            Ok(Err(e)) => {
                warn!("failed: {e}");
                Ran::failed(e.to_string(), started)
            }
            Err(_) => {
                warn!("no result within {deadline_ms} ms");
                Ran::failed(
                    format!(
                        "the device did not finish the action within {deadline_ms} ms; it may have dropped off (check `adb devices`)"
                    ),
                    started,
                )
            }
        }
    }

    /// How long an action may take: the action timeout, the settle time and the action's
    /// own wait, and a command timeout for every further adb request of a long text.
    fn deadline_ms(&self, action: &Action, settle: &SettleOptions) -> u32 {
        let wait_ms = match action {
            Action::Wait { time_ms } => *time_ms,
            Action::LongPress { time_ms, .. } => *time_ms,
            _ => 0,
        };
        // The cap, and the last pause that may start just before it.
        let settle_ms = settle
            .max_ms
            .min(self.config.settle_limit_ms)
            .saturating_add(settle.interval_ms);
        let extra_requests = match action {
            Action::Type { text } => text::request_count(text).saturating_sub(1),
            _ => 0,
        };
        let extra_ms = u32::try_from(extra_requests)
            .unwrap_or(u32::MAX)
            .saturating_mul(self.config.adb_command_timeout_ms);
        (self.config.action_timeout_ms.saturating_add(settle_ms))
            .saturating_add(wait_ms)
            .saturating_add(extra_ms)
    }
}
