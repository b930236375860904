//! Asking the model for the next action: the prompt from the task's state and the current
//! screenshot, the reply parsed (re-asked when unparseable), a fresh action id.

use mobileuse_model::{
    ask_action, history_line, operator_messages, ImageData, ModelError, OperatorInputs,
};
use mobileuse_protocol::ActionId;

use super::state::TaskState;
use super::Ctx;
use crate::journal::Planned;

/// Asks the model for the next action.
pub(super) async fn plan(ctx: &Ctx<'_>, state: &mut TaskState) -> Result<Planned, ModelError> {
    let shared = ctx.shared;
    let contract = &ctx.contract;
    let Some(frame_before) = state.frame.clone() else {
        return Err(ModelError::Config("no screenshot to plan from".into()));
    };
    let png = ctx
        .device
        .png(&frame_before.frame_id)
        .await
        .map_err(|e| ModelError::Config(format!("cannot fetch the screenshot: {e}")))?;
    let history = state
        .records
        .iter()
        .map(|r| history_line(r.step, &r.description, &r.action, contract))
        .collect::<Vec<_>>()
        .join("\n");
    let inputs = OperatorInputs {
        instruction: state.request.instruction.clone(),
        knowledge: state.knowledge_text(),
        notes: state.notes.join("\n"),
        history,
        feedback: state.feedback.clone().unwrap_or_default(),
        progress: state.progress.clone().unwrap_or_default(),
    };
    let messages = operator_messages(&inputs, contract, ImageData::png(png))?;
    let reply = ask_action(&shared.model, messages, contract, shared.config.max_reasks).await?;
    let usage = reply.total_usage();
    state.counters.operator_calls += reply.attempts;
    state.counters.parse_retries += reply.attempts - 1;
    state.add_usage(&reply.usage);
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
    })
}
