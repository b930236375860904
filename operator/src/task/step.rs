//! One planned step, in the order of DESIGN.md section 4: act, publish the step record,
//! check a `terminate` with the Global Reflector, reflect on the action and the trajectory,
//! update the progress, and journal the step as done.

use mobileuse_protocol::{
    Action, ActionReflection, ActionVerdict, FrameMeta, GlobalVerdict, ReflectionLevel,
    ReflectionRecord, StepRecord, StepSummary, TaskEventKind, TaskOutcome, TerminateStatus,
};

use super::device::{self, Executed};
use super::state::TaskState;
use super::{progress, publish, publish_event, reflection, Ctx, Next, Shared, TaskError};
use crate::journal::{Done, Entry, Planned};

/// Executes a planned step, asks the reflectors and the progressor, and journals it done.
pub(super) async fn execute(
    ctx: &Ctx<'_>,
    state: &mut TaskState,
    planned: Planned,
) -> Result<Next, TaskError> {
    let shared = ctx.shared;
    let Executed {
        execution,
        frame_after,
        mut feedback,
    } = device::execute(ctx, &planned).await?;
    let record = StepRecord {
        task_id: state.request.task_id.clone(),
        step: planned.step,
        thought: planned.thought.clone(),
        description: planned.description.clone(),
        action: planned.action.clone(),
        action_id: planned.action_id.clone(),
        confidence: planned.confidence,
        frame_before: planned.frame_before.frame_id.clone(),
        frame_after: Some(frame_after.frame_id.clone()),
        execution,
        knowledge_used: state.knowledge_ids(),
        usage: planned.usage.clone(),
    };
    let key = shared.bus.keys().step(&record.task_id, record.step);
    publish(&shared.bus, &key, record.clone()).await;

    let next = match &planned.action {
        Action::Terminate { status } => {
            check_terminate(shared, state, &planned, *status, &mut feedback).await
        }
        _ => Next::Continue,
    };
    let (summary, reflections, action_reflection) =
        reflect(shared, state, &planned, &frame_after, &next, &mut feedback).await;
    let progress = progress::update(shared, state, &summary, reflections).await;
    let done = Done {
        record,
        frame_after,
        feedback,
        progress,
        counters: state.counters.clone(),
    };
    finish(shared, state, done, action_reflection).await?;
    Ok(next)
}

/// A `terminate`: failure ends the task; the first success goes through the Global
/// Reflector, which may send the operator back to work; a second terminate ends the task.
async fn check_terminate(
    shared: &Shared,
    state: &mut TaskState,
    planned: &Planned,
    status: TerminateStatus,
    feedback: &mut Option<String>,
) -> Next {
    let first = state.terminates == 0;
    let verdict =
        if status == TerminateStatus::Success && first && state.request.options.global_reflector {
            reflection::global(shared, state, planned).await
        } else {
            let reason = if status == TerminateStatus::Failure {
                "the operator gave up (terminate: failure)"
            } else if !first {
                "second terminate: the task ends"
            } else {
                "global reflector switched off for this task"
            };
            reflection::skip(shared, state, planned.step, ReflectionLevel::Global, reason).await;
            None
        };
    match (status, verdict) {
        (TerminateStatus::Failure, _) => {
            Next::Finish(TaskOutcome::Failure, "the operator reported failure".into())
        }
        (TerminateStatus::Success, Some((GlobalVerdict::NotDone, reason))) => {
            *feedback = Some(format!(
                "You said the task is done, but a check of the whole run found it is not: \
                 {reason}. Continue the task."
            ));
            Next::Continue
        }
        (TerminateStatus::Success, Some((_, reason))) => {
            Next::Finish(TaskOutcome::Success, format!("global reflector: {reason}"))
        }
        (TerminateStatus::Success, None) => {
            Next::Finish(TaskOutcome::Success, "the operator reported success".into())
        }
    }
}

/// Appends a line to the step's feedback for the next prompt.
fn add_feedback(feedback: &mut Option<String>, line: String) {
    *feedback = Some(match feedback.take() {
        Some(f) => format!("{f}\n{line}"),
        None => line,
    });
}

/// Action reflection on demand, then trajectory reflection when a trigger fires (unless the
/// task is ending). Returns the step's summary, the reflection records for the progressor,
/// and the action reflection for the history.
async fn reflect(
    shared: &Shared,
    state: &mut TaskState,
    planned: &Planned,
    frame_after: &FrameMeta,
    next: &Next,
    feedback: &mut Option<String>,
) -> (StepSummary, Vec<ReflectionRecord>, Option<ActionReflection>) {
    let mut reflections = Vec::new();
    let action_reflection = if planned.action.runs_on_device() {
        reflection::action(shared, state, planned, frame_after, &mut reflections).await
    } else {
        None
    };
    if let Some(reflection) = &action_reflection {
        if reflection.verdict != ActionVerdict::Success {
            let error = reflection
                .error
                .clone()
                .unwrap_or_else(|| format!("{:?}", reflection.verdict));
            add_feedback(
                feedback,
                format!("A check of your last action found a problem: {error}"),
            );
        }
    }
    let summary = StepSummary {
        step: planned.step,
        action: planned.action.clone(),
        description: planned.description.clone(),
        thought: planned.thought.clone(),
        action_reflection: action_reflection.clone(),
        frame_after: Some(frame_after.frame_id.clone()),
    };
    if matches!(next, Next::Continue) {
        let mut summaries = state.summaries.clone();
        summaries.push(summary.clone());
        let mut screens = state.screens.clone();
        screens.push(frame_after.content_hash);
        let steps = (summaries.as_slice(), screens.as_slice());
        let advice =
            reflection::trajectory(shared, state, planned.step, steps, &mut reflections).await;
        if let Some(advice) = advice {
            add_feedback(feedback, advice);
        }
    }
    (summary, reflections, action_reflection)
}

/// Journals the step as done, takes it into the state and announces it.
async fn finish(
    shared: &Shared,
    state: &mut TaskState,
    done: Done,
    action_reflection: Option<ActionReflection>,
) -> Result<(), TaskError> {
    let step = done.record.step;
    let entry = Entry::Done(done.clone());
    shared
        .journal
        .append(&state.request.task_id, &entry)
        .await?;
    state.apply_done(done);
    if let Some(last) = state.summaries.last_mut() {
        last.action_reflection = action_reflection;
    }
    publish_event(&shared.bus, state, TaskEventKind::StepFinished { step }).await;
    Ok(())
}
