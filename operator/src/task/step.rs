//! One planned step, in the order of DESIGN.md section 4: act, publish the step record,
//! check a `terminate` with the Global Reflector, reflect on the action and the trajectory,
//! update the progress, and journal the step as done.

use mobileuse_protocol::{
    Action, ActionReflection, ActionVerdict, FrameMeta, GlobalVerdict, ReflectionLevel,
    ReflectionRecord, StepExecution, StepOutcomeRecord, StepRecord, StepSummary, StepTimings,
    TaskEventKind, TaskOutcome, TerminateStatus,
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
    let refusal = pre_reflect(state, &planned);
    let executed = match &refusal {
        Some(refusal) => {
            let failed = StepExecution::Failed {
                error: refusal.clone(),
            };
            Executed::internal(failed, &planned.frame_before, Some(refusal.clone()))
        }
        None => device::execute(ctx, &planned).await?,
    };
    let outcome = outcome_record(state, &planned, &executed);
    let Executed {
        execution,
        frame_after,
        mut feedback,
        ..
    } = executed;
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
    publish(shared, &key, record.clone()).await;
    let key = shared.bus.keys().step_outcome(&record.task_id, record.step);
    publish(shared, &key, outcome).await;

    let next = match &planned.action {
        Action::Terminate { status } => {
            check_terminate(shared, state, &planned, *status, &mut feedback).await
        }
        // As in the reference, an answer ends a question-answering task.
        Action::Answer { text } => Next::Finish(
            TaskOutcome::Success,
            format!("the operator answered: {}", text.trim()),
        ),
        _ => Next::Continue,
    };
    let checked = Checked {
        frame_after: &frame_after,
        executed: refusal.is_none(),
        next: &next,
    };
    let (summary, reflections, action_reflection) =
        reflect(shared, state, &planned, checked, &mut feedback).await;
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

/// How the step's action went, with its frames and timings, for the run record.
fn outcome_record(state: &TaskState, planned: &Planned, executed: &Executed) -> StepOutcomeRecord {
    StepOutcomeRecord {
        task_id: state.request.task_id.clone(),
        step: planned.step,
        device: state.request.device.clone(),
        action_id: planned.action_id.clone(),
        model_action: planned.model_action.clone(),
        frame_before: planned.frame_before.clone(),
        frame_after: executed.frame_after.clone(),
        execution: executed.execution.clone(),
        duplicate: executed.duplicate,
        timings: StepTimings {
            model_ms: planned.model_ms,
            image_ms: state.planning.image_ms,
            image_bytes: state.planning.image_bytes,
            journal_ms: state.planning.journal_ms,
            ..executed.timings.clone()
        },
    }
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

/// What the reflections of a step look at besides the plan.
struct Checked<'a> {
    frame_after: &'a FrameMeta,
    /// Whether the action was sent (a pre-reflection refusal was not: nothing to check).
    executed: bool,
    next: &'a Next,
}

/// Pre-reflection, as in the reference: a `type` right after a `type`, with no tap between,
/// is not sent; the model is told to tap the field first (the second text would otherwise
/// land in whatever field kept the focus, or nowhere).
fn pre_reflect(state: &TaskState, planned: &Planned) -> Option<String> {
    let previous = state.records.last().map(|r| &r.action);
    match (previous, &planned.action) {
        (Some(Action::Type { .. }), Action::Type { .. }) => Some(
            "Not executed: you typed in the previous step and have not tapped a field since. \
             Tap the field you want to type into first, then type."
                .to_owned(),
        ),
        _ => None,
    }
}

/// What the operator hears of an action check. As in the reference, only a wrong page or no
/// change goes back, as advice the operator may overrule; `uncertain` (an unreadable reply
/// included) and success say nothing.
fn check_feedback(reflection: &ActionReflection) -> Option<String> {
    let what = match reflection.verdict {
        ActionVerdict::WrongPage => "it led to the wrong page",
        ActionVerdict::NoChange => "it changed nothing on the screen",
        ActionVerdict::Success | ActionVerdict::Uncertain => return None,
    };
    let error = reflection
        .error
        .as_deref()
        .map(str::trim)
        .unwrap_or_default();
    let detail = if error.is_empty() {
        String::new()
    } else {
        format!(": {error}")
    };
    Some(format!(
        "A check of your last action found a problem ({what}){detail}. If you are sure the \
         action did what you meant, you may ignore this."
    ))
}

/// Action reflection on demand, then trajectory reflection when a trigger fires (unless the
/// task is ending). Returns the step's summary, the reflection records for the progressor,
/// and the action reflection for the history.
async fn reflect(
    shared: &Shared,
    state: &mut TaskState,
    planned: &Planned,
    Checked {
        frame_after,
        executed,
        next,
    }: Checked<'_>,
    feedback: &mut Option<String>,
) -> (StepSummary, Vec<ReflectionRecord>, Option<ActionReflection>) {
    let mut reflections = Vec::new();
    let action_reflection = if planned.action.runs_on_device() && executed {
        reflection::action(shared, state, planned, frame_after, &mut reflections).await
    } else {
        None
    };
    if let Some(line) = action_reflection.as_ref().and_then(check_feedback) {
        add_feedback(feedback, line);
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
    publish_event(shared, state, TaskEventKind::StepFinished { step }).await;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mobileuse_protocol::{
        ActionId, DeviceSerial, FrameId, ImageFormat, ModelUsage, Point, TaskId, TaskOptions,
        TaskRequest,
    };

    fn state_after(actions: &[Action]) -> TaskState {
        let task_id = TaskId::new("t1").unwrap();
        let mut state = TaskState::new(TaskRequest {
            task_id: task_id.clone(),
            instruction: "Create a note".into(),
            device: DeviceSerial::new("emulator-5554").unwrap(),
            options: TaskOptions::default(),
        });
        for (i, action) in actions.iter().enumerate() {
            state.records.push(StepRecord {
                task_id: task_id.clone(),
                step: i as u32,
                thought: String::new(),
                description: String::new(),
                action: action.clone(),
                action_id: ActionId::random(),
                confidence: None,
                frame_before: FrameId::new("f0").unwrap(),
                frame_after: None,
                execution: StepExecution::Executed,
                knowledge_used: vec![],
                usage: ModelUsage::default(),
            });
        }
        state
    }

    fn planned(action: Action) -> Planned {
        Planned {
            step: 9,
            thought: String::new(),
            description: String::new(),
            action,
            action_id: ActionId::random(),
            confidence: None,
            usage: ModelUsage::default(),
            model_ms: 0,
            model_action: String::new(),
            frame_before: FrameMeta {
                frame_id: FrameId::new("f1").unwrap(),
                device: DeviceSerial::new("emulator-5554").unwrap(),
                format: ImageFormat::Png,
                width: 1080,
                height: 2400,
                captured_at_ms: 1,
                capture_method: "screencap-raw".into(),
                content_hash: None,
            },
        }
    }

    #[test]
    fn a_second_type_with_no_tap_between_is_refused_before_it_is_sent() {
        // The reference's pre-reflection: two `type` actions in a row are refused and the
        // model is told to tap the field first.
        let typed = || Action::Type {
            text: "milk".into(),
        };
        let tap = Action::Click {
            coordinate: Point { x: 540, y: 900 },
        };
        let refusal = pre_reflect(&state_after(&[tap.clone(), typed()]), &planned(typed()));
        assert!(refusal.is_some_and(|r| r.contains("Tap the field")));
        assert_eq!(
            pre_reflect(&state_after(&[typed(), tap.clone()]), &planned(typed())),
            None
        );
        assert_eq!(pre_reflect(&state_after(&[]), &planned(typed())), None);
        assert_eq!(pre_reflect(&state_after(&[typed()]), &planned(tap)), None);
        let clear = Action::ClearText;
        assert_eq!(
            pre_reflect(&state_after(&[typed(), clear]), &planned(typed())),
            None
        );
    }

    fn check(verdict: ActionVerdict, error: Option<&str>) -> Option<String> {
        check_feedback(&ActionReflection {
            verdict,
            error: error.map(str::to_owned),
            changed: vec![],
        })
    }

    #[test]
    fn only_wrong_page_and_no_change_reach_the_prompt_as_advice_it_may_ignore() {
        // DESIGN.md section 1 (the paper's Action Reflector): only B and C go back to the
        // Operator, as feedback it may ignore; D (uncertain, an unreadable reply) is dropped.
        let wrong = check(ActionVerdict::WrongPage, Some("Contacts opened")).unwrap();
        assert!(wrong.contains("found a problem") && wrong.contains("Contacts opened"));
        assert!(wrong.contains("wrong page") && wrong.contains("may ignore"));
        let none = check(ActionVerdict::NoChange, None).unwrap();
        assert!(none.contains("changed nothing") && none.contains("may ignore"));
        assert_eq!(check(ActionVerdict::Uncertain, Some("cannot tell")), None);
        let unreadable = "the action check's reply could not be read: ???";
        assert_eq!(check(ActionVerdict::Uncertain, Some(unreadable)), None);
        assert_eq!(check(ActionVerdict::Success, None), None);
    }
}
