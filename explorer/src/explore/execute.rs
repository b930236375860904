//! Execute: the safety check refuses what exploration never does ([`crate::safety`]); the
//! bridge executes the rest. A refused or failed action goes into the history and the next
//! proposal's feedback.

use mobileuse_model::{history_line, ActionReply};
use mobileuse_protocol::{
    ActionId, ActionOutcome, ActionStatus, FrameMeta, ServiceError, SettleOptions,
};
use tracing::warn;

use super::{unavailable, Exploration, Step};
use crate::safety;

/// How a proposed action went.
pub(super) enum Executed {
    /// Refused, or handled without the phone (`take_note`, `answer`): the screen is as it was.
    NotOnDevice,
    /// Not executed or failed on the phone; `frame` is a fresh capture.
    Failed { frame: FrameMeta },
    /// Executed; `line` is its history line and `frame` the settled screen after it.
    Done { line: String, frame: FrameMeta },
}

impl Exploration<'_> {
    pub(super) async fn execute(
        &mut self,
        step: u32,
        reply: &ActionReply,
    ) -> Result<Executed, ServiceError> {
        let (action, description) = (&reply.action, &reply.parsed.description);
        let line = history_line(step, description, action, &self.contract);
        let app = &self.request.app;
        if let Err(refusal) = safety::check(action, description, &reply.parsed.thought, app) {
            warn!(step, action = action.name(), "refused: {refusal}");
            self.remember(format!("{line} (REFUSED, not executed: {refusal})"), None);
            self.feedback = format!(
                "Your last proposed action was refused and not executed: {refusal}. Explore \
                 something else inside {app}."
            );
            return Ok(Executed::NotOnDevice);
        }
        if !action.runs_on_device() {
            self.remember(line, None);
            return Ok(Executed::NotOnDevice);
        }
        let id = action_id(self, &format!("s{step}"));
        let outcome = self
            .device
            .act(id, action.clone(), SettleOptions::default())
            .await;
        let (feedback, marker) = match outcome {
            Ok(ActionOutcome {
                status: ActionStatus::Executed,
                frame_after: Some(after),
                ..
            }) => {
                self.remember(line.clone(), Some(after.clone()));
                return Ok(Executed::Done { line, frame: after });
            }
            Ok(ActionOutcome { status, .. }) => (
                format!("Your last action ({}) failed: {status:?}", action.name()),
                "failed",
            ),
            Err(e) => (
                format!(
                    "Your last action ({}) could not be executed: {}",
                    action.name(),
                    e.source
                ),
                "not executed",
            ),
        };
        self.feedback = feedback;
        self.remember(format!("{line} ({marker})"), None);
        let frame = self.capture().await?;
        Ok(Executed::Failed { frame })
    }

    /// Opens the app to explore; the run starts on its screen.
    pub(super) async fn open_app(&self) -> Result<FrameMeta, ServiceError> {
        let app = &self.request.app;
        let open = mobileuse_protocol::Action::Open { text: app.clone() };
        let outcome = self
            .device
            .act(action_id(self, "open"), open, SettleOptions::default())
            .await;
        match outcome {
            Ok(ActionOutcome {
                status: ActionStatus::Executed,
                frame_after: Some(after),
                ..
            }) => Ok(after),
            Ok(ActionOutcome { status, .. }) => Err(unavailable(format!(
                "cannot open {app} on {}: {status:?}",
                self.request.device
            ))),
            Err(e) => Err(unavailable(format!("cannot open {app}: {}", e.source))),
        }
    }

    async fn capture(&self) -> Result<FrameMeta, ServiceError> {
        self.device
            .capture(Some(SettleOptions::default()))
            .await
            .map_err(|e| unavailable(e.to_string()))
    }

    fn remember(&mut self, line: String, frame_after: Option<FrameMeta>) {
        self.history.push(Step { line, frame_after });
    }
}

/// A fresh, unguessable id for one exploration action (`{run}.{label}.{nonce}`), so no other
/// client can use it first. Exploration is not resumed, so nothing needs it again.
fn action_id(run: &Exploration<'_>, label: &str) -> ActionId {
    ActionId::fresh(&run.request.run_id, label)
}
