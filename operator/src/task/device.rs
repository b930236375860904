//! The task's side of the phone: a settled capture, and executing a planned action with what
//! its outcome means for the step (the after-frame, and feedback for the model on failure).

use mobileuse_protocol::{
    ActionOutcome, ActionStatus, FrameMeta, SettleOptions, StepExecution, StepTimings,
};
use std::time::Instant;

use mobileuse_model::ImageData;
use tracing::{info, warn};

use super::state::TaskState;
use super::{Ctx, TaskError};
use crate::journal::Planned;

/// A fresh screenshot once the screen has settled.
pub(super) async fn capture(ctx: &Ctx<'_>) -> Result<FrameMeta, TaskError> {
    ctx.device
        .capture(Some(SettleOptions::default()))
        .await
        .map_err(|e| TaskError::Fatal(e.to_string()))
}

/// A frame as the model is sent it: asked of the bridge in the model's image encoding and,
/// for a family whose server would shrink the screenshot, at the size it would shrink it to,
/// so the image is encoded once, by the bridge, and passed on as it came.
pub(super) async fn model_image(ctx: &Ctx<'_>, frame: &FrameMeta) -> Result<ImageData, String> {
    let encoding = ctx.shared.model.config().image;
    encoding
        .fetch(&ctx.device, &frame.frame_id, ctx.contract.image_size())
        .await
}

/// The frame the next step plans from, as the model is sent it; the time that took and its
/// bytes go to `state.planning`. When the bridge no longer holds the frame (its cache moved
/// on while the task was paused, or the bridge restarted before a resume), a fresh
/// screenshot is taken instead: the phone's screen now is what the model must see.
pub(super) async fn current_screen(
    ctx: &Ctx<'_>,
    state: &mut TaskState,
) -> Result<(FrameMeta, ImageData), TaskError> {
    let started = Instant::now();
    let mut screen = None;
    if let Some(frame) = state.frame.clone() {
        match model_image(ctx, &frame).await {
            Ok(image) => screen = Some((frame, image)),
            Err(e) => info!("the last screenshot is gone ({e}); taking a fresh one"),
        }
    }
    let (frame, image) = match screen {
        Some(screen) => screen,
        None => {
            let frame = capture(ctx).await?;
            state.frame = Some(frame.clone());
            let image = model_image(ctx, &frame).await.map_err(TaskError::Fatal)?;
            (frame, image)
        }
    };
    state.planning.image_ms = millis(started.elapsed());
    state.planning.image_bytes = u32::try_from(image.bytes.len()).unwrap_or(u32::MAX);
    Ok((frame, image))
}

pub(super) fn millis(elapsed: std::time::Duration) -> u32 {
    u32::try_from(elapsed.as_millis()).unwrap_or(u32::MAX)
}

/// How a planned action went: what happened, the screen after it, and feedback for the
/// model when it did not run.
pub(super) struct Executed {
    pub execution: StepExecution,
    pub frame_after: FrameMeta,
    pub feedback: Option<String>,
    /// The act round trip and the bridge's own times (`model_ms` is the plan's to fill).
    pub timings: StepTimings,
    /// The bridge had executed this action id already.
    pub duplicate: bool,
}

impl Executed {
    /// A step that never reached the phone: the screen is what it was.
    pub fn internal(execution: StepExecution, frame: &FrameMeta, feedback: Option<String>) -> Self {
        Executed {
            execution,
            frame_after: frame.clone(),
            feedback,
            timings: StepTimings::default(),
            duplicate: false,
        }
    }
}

/// Executes a planned action. Actions the operator handles itself (`take_note`, `answer`,
/// `terminate`) leave the screen as it was. A failed or unanswered action is a failed step,
/// never a failed task: the model hears why and the screen is captured afresh.
pub(super) async fn execute(ctx: &Ctx<'_>, planned: &Planned) -> Result<Executed, TaskError> {
    if !planned.action.runs_on_device() {
        let internal = StepExecution::Internal;
        return Ok(Executed::internal(internal, &planned.frame_before, None));
    }
    let name = planned.action.name();
    let started = std::time::Instant::now();
    let model_form = ctx
        .shared
        .model
        .config()
        .image
        .model_form(ctx.contract.image_size());
    let outcome = ctx
        .device
        .act_then_encode(
            planned.action_id.clone(),
            planned.action.clone(),
            SettleOptions::default(),
            Some(model_form),
        )
        .await;
    let mut timings = StepTimings {
        act_ms: millis(started.elapsed()),
        ..StepTimings::default()
    };
    if let Ok(outcome) = &outcome {
        timings.execute_ms = outcome.execute_ms;
        timings.settle_ms = outcome.settle_ms;
        timings.settle_wait_ms = outcome.settle.as_ref().map_or(0, |s| s.wait_ms);
    }
    let (error, feedback, frame_after) = match outcome {
        Ok(ActionOutcome {
            status: ActionStatus::Executed,
            frame_after: Some(after),
            duplicate,
            ..
        }) => {
            if duplicate {
                info!(
                    step = planned.step,
                    "the bridge had executed this action already; using its first outcome"
                );
            }
            return Ok(Executed {
                execution: StepExecution::Executed,
                frame_after: after,
                feedback: None,
                timings,
                duplicate,
            });
        }
        Ok(ActionOutcome {
            status,
            frame_after,
            ..
        }) => {
            let error = match status {
                ActionStatus::Rejected { error } | ActionStatus::Failed { error } => error,
                ActionStatus::Executed => "executed but no frame came back".to_owned(),
            };
            warn!(step = planned.step, "action failed: {error}");
            let feedback = format!("Your last action ({name}) failed: {error}");
            (error, feedback, frame_after)
        }
        Err(e) => {
            warn!(step = planned.step, "action not executed: {}", e.source);
            let feedback = format!(
                "Your last action ({name}) could not be executed: {}",
                e.source
            );
            (e.source.to_string(), feedback, None)
        }
    };
    let frame_after = match frame_after {
        Some(after) => after,
        None => capture(ctx).await?,
    };
    Ok(Executed {
        execution: StepExecution::Failed { error },
        frame_after,
        feedback: Some(feedback),
        timings,
        duplicate: false,
    })
}
