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

    /// After a step: when the phone's focused app is no longer the explored one (a Home
    /// press, a link to another app), Back, then if need be `open` again, brings it back, and
    /// the next proposal hears it left. `Some` is the screen after coming back.
    pub(super) async fn stay_in_app(&mut self) -> Result<Option<FrameMeta>, ServiceError> {
        let Some(left_for) = self.outside_app().await else {
            return Ok(None);
        };
        let app = self.request.app.clone();
        warn!(%left_for, "the exploration left {app}; going back");
        let back = mobileuse_protocol::Action::SystemButton {
            button: mobileuse_protocol::SystemButton::Back,
        };
        let _ = self
            .device
            .act(action_id(self, "back"), back, SettleOptions::default())
            .await;
        let frame = if self.outside_app().await.is_some() {
            self.open_app().await?
        } else {
            self.capture().await?
        };
        self.feedback = format!(
            "Your last action left {app} (the phone showed {left_for}); you were brought back. \
             Explore inside {app} only."
        );
        Ok(Some(frame))
    }

    /// The package in front when it is not the explored app's; `None` when it is, or when
    /// the phone does not say.
    async fn outside_app(&self) -> Option<String> {
        let info = self.device.info("explorer").await.ok()?;
        let front = info.foreground?;
        let wanted = crate::apps::canonical_app(&self.request.app);
        let label_of = |package: &str| {
            info.apps
                .iter()
                .find(|a| a.package == package)
                .and_then(|a| a.label.clone())
                .or_else(|| {
                    mobileuse_protocol::apps::by_package(package).map(|k| k.label.to_owned())
                })
        };
        let inside = front == self.request.app
            || label_of(&front)
                .is_some_and(|l| crate::apps::canonical_app(&l).eq_ignore_ascii_case(&wanted));
        (!inside).then_some(front)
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
