//! Asking the model for the next action: the prompt from the task's state and the current
//! screenshot, the reply parsed (re-asked when unparseable), a fresh action id.

use mobileuse_model::{
    ask_action, history_line, operator_messages, tool_arguments, CoordinateContract, ImageData,
    ModelError, OperatorInputs,
};
use mobileuse_protocol::{
    Action, ActionId, ActionReflection, ActionVerdict, DeviceClock, FrameMeta, Role, StepExecution,
    TerminateStatus,
};

use super::state::TaskState;
use super::{record_call, Ctx};
use crate::journal::Planned;

/// Asks the model for the next action.
pub(super) async fn plan(
    ctx: &Ctx<'_>,
    state: &mut TaskState,
    (frame_before, image): (FrameMeta, ImageData),
) -> Result<Planned, ModelError> {
    let shared = ctx.shared;
    let contract = &ctx.contract;
    let inputs = OperatorInputs {
        instruction: state.request.instruction.clone(),
        knowledge: state.knowledge_text(),
        notes: state.notes.join("\n"),
        history: history(state, contract),
        feedback: state.feedback.clone().unwrap_or_default(),
        progress: state.progress.clone().unwrap_or_default(),
        device_time: ctx
            .clock
            .map(|(clock, at)| device_time(clock, at.elapsed()))
            .unwrap_or_default(),
        tips: shared.config.tips.clone(),
    };
    let messages = operator_messages(&inputs, contract, image)?;
    let reply = ask_action(&shared.model, messages, contract, shared.config.max_reasks).await?;
    let usage = reply.total_usage();
    let model_ms = reply.calls.iter().map(|c| c.latency_ms).sum();
    for call in reply.calls.clone() {
        record_call(shared, state, Role::Operator, call).await;
    }
    state.counters.operator_calls += reply.attempts;
    state.counters.parse_retries += reply.attempts - 1;
    state.add_usage(&reply.usage);
    // A family whose finishing action carries the answer (UI-TARS `finished(content=...)`,
    // AutoGLM `finish(message=...)`) gives it here.
    if let (
        Some(answer),
        Action::Terminate {
            status: TerminateStatus::Success,
        },
    ) = (&reply.parsed.answer, &reply.action)
    {
        state.answer = Some(answer.clone());
    }
    Ok(Planned {
        step: state.step,
        thought: reply.parsed.thought.clone(),
        description: reply.parsed.description.clone(),
        action: reply.action,
        // Unguessable, and journaled with the plan before it is sent: a resumed operator
        // re-sends this same id, which nobody else could have used first.
        action_id: ActionId::fresh(&state.request.task_id, &format!("s{}", state.step)),
        confidence: reply.confidence,
        usage,
        frame_before,
        model_ms,
        model_action: tool_arguments(&reply.parsed.action_in_model_space).to_string(),
    })
}

/// The steps so far, one line each with how it went: a failed action's error, or what the
/// Action Reflector found (the reference shows each step's own success or failure).
fn history(state: &TaskState, contract: &CoordinateContract) -> String {
    let checks = state.summaries.iter().map(|s| s.action_reflection.as_ref());
    state
        .records
        .iter()
        .zip(checks.chain(std::iter::repeat(None)))
        .map(|(r, check)| {
            let line = history_line(r.step, &r.description, &r.action, contract);
            format!("{line} => {}", outcome(&r.execution, check))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn outcome(execution: &StepExecution, check: Option<&ActionReflection>) -> String {
    if let StepExecution::Failed { error } = execution {
        return format!("failed: {}", error.trim());
    }
    let Some(check) = check else {
        return "done".to_owned();
    };
    let error = check.error.as_deref().map(str::trim).unwrap_or_default();
    let verdict = match check.verdict {
        ActionVerdict::Success => return "success (checked)".to_owned(),
        ActionVerdict::WrongPage => "wrong page",
        ActionVerdict::NoChange => "no change",
        ActionVerdict::Uncertain => return "done (the check could not tell)".to_owned(),
    };
    if error.is_empty() {
        format!("failed ({verdict})")
    } else {
        format!("failed ({verdict}): {error}")
    }
}

/// The phone's date and time now, as the prompt shows it: "Tuesday, 15 December 2026, 08:45
/// (UTC+00:00)". `elapsed` is how long ago the phone said `clock`.
pub(super) fn device_time(clock: DeviceClock, elapsed: std::time::Duration) -> String {
    let now = clock.unix_s.saturating_add(elapsed.as_secs() as i64);
    let offset =
        time::UtcOffset::from_whole_seconds(clock.utc_offset_s).unwrap_or(time::UtcOffset::UTC);
    let Ok(at) = time::OffsetDateTime::from_unix_timestamp(now) else {
        return String::new();
    };
    let at = at.to_offset(offset);
    let (h, m, _) = offset.as_hms();
    format!(
        "{}, {} {} {}, {:02}:{:02} (UTC{}{:02}:{:02})",
        at.weekday(),
        at.day(),
        at.month(),
        at.year(),
        at.hour(),
        at.minute(),
        if clock.utc_offset_s < 0 { '-' } else { '+' },
        h.unsigned_abs(),
        m.unsigned_abs()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_phones_time_as_the_prompt_shows_it() {
        let clock = DeviceClock {
            unix_s: 1_797_324_300,
            utc_offset_s: 0,
        };
        let zero = std::time::Duration::ZERO;
        assert_eq!(
            device_time(clock, zero),
            "Tuesday, 15 December 2026, 08:45 (UTC+00:00)"
        );
        let later = std::time::Duration::from_secs(16 * 60);
        assert_eq!(
            device_time(clock, later),
            "Tuesday, 15 December 2026, 09:01 (UTC+00:00)"
        );
        let india = DeviceClock {
            utc_offset_s: 5 * 3600 + 1800,
            ..clock
        };
        assert_eq!(
            device_time(india, zero),
            "Tuesday, 15 December 2026, 14:15 (UTC+05:30)"
        );
        let west = DeviceClock {
            utc_offset_s: -9 * 3600,
            ..clock
        };
        assert_eq!(
            device_time(west, zero),
            "Monday, 14 December 2026, 23:45 (UTC-09:00)"
        );
    }

    #[test]
    fn date_output_is_read() {
        let clock = DeviceClock::parse("1797324300+0000\n").unwrap();
        assert_eq!(clock.unix_s, 1_797_324_300);
        assert_eq!(
            DeviceClock::parse("1797324300-0530").unwrap().utc_offset_s,
            -19_800
        );
        for bad in ["", "+0000", "abc+0000", "1797324300", "1797324300+00"] {
            assert_eq!(DeviceClock::parse(bad), None, "{bad}");
        }
    }
}
