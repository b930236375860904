//! What a run record needs beyond the step records: how each step's action went with its
//! timings, every model call (its prompt as text, its reply, its cost), and the operator's
//! log of a task, which a recorder that was away asks for to fill its gaps.

use serde::{Deserialize, Serialize};

use super::{
    FrameMeta, ModelUsage, ProgressRecord, ReflectionRecord, StepExecution, StepRecord, TaskEvent,
    TaskRequest,
};
use crate::ids::{ActionId, DeviceSerial, TaskId};
use crate::role::Role;

/// The most bytes of a prompt or a reply a [`ModelCall`] keeps; the rest is cut with a note.
pub const MAX_CALL_TEXT_BYTES: usize = 256 * 1024;

/// One model call as a run record keeps it: no images, no API key.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelCall {
    pub model: String,
    /// The prompt's text parts, messages separated by a line with the message's role
    /// (`[user]`, `[assistant]`), images left out (`[image]` where one was).
    pub prompt: String,
    pub reply: String,
    pub latency_ms: u32,
    pub prompt_tokens: u32,
    pub completion_tokens: u32,
    /// HTTP attempts beyond the first (the client's retries with backoff).
    pub retries: u32,
}

impl ModelCall {
    /// A call with its prompt and reply cut to [`MAX_CALL_TEXT_BYTES`] each.
    pub fn new(prompt: &str, reply: &str, usage: &ModelUsage) -> ModelCall {
        ModelCall {
            model: usage.model.clone(),
            prompt: clip(prompt),
            reply: clip(reply),
            prompt_tokens: usage.prompt_tokens,
            completion_tokens: usage.completion_tokens,
            ..ModelCall::default()
        }
    }

    /// The tokens and model as [`ModelUsage`].
    pub fn usage(&self) -> ModelUsage {
        ModelUsage {
            model: self.model.clone(),
            prompt_tokens: self.prompt_tokens,
            completion_tokens: self.completion_tokens,
        }
    }
}

/// `text` cut at a character boundary to at most [`MAX_CALL_TEXT_BYTES`], saying how much went.
fn clip(text: &str) -> String {
    if text.len() <= MAX_CALL_TEXT_BYTES {
        return text.to_owned();
    }
    let mut end = MAX_CALL_TEXT_BYTES - 64;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}\n[… {} bytes cut]", &text[..end], text.len() - end)
}

/// Published by the operator on `task/{task_id}/call/{seq}`: one model call made for the task,
/// by the operator itself or (from its reply) by a reflector or the progressor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCallRecord {
    pub task_id: TaskId,
    /// The task's calls counted from 0, in the order the operator learned of them.
    pub seq: u32,
    /// The step the call was made for.
    pub step: u32,
    /// Who made the call (operator, action-reflector, ..., progressor).
    pub role: Role,
    pub call: ModelCall,
}

/// How long a step took, in milliseconds.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepTimings {
    /// The model calls that planned the step, re-asks included.
    pub model_ms: u32,
    /// The action's round trip to the bridge, as the operator saw it (0 for the operator's
    /// own actions).
    pub act_ms: u32,
    /// The bridge's own time executing the action, and waiting for the screen to settle.
    pub execute_ms: u32,
    pub settle_ms: u32,
    /// Of `settle_ms`, the bridge's pauses between captures (0 from bridges that predate it).
    #[serde(default)]
    pub settle_wait_ms: u32,
    /// Getting the screenshot the step was planned from in the model's encoding (the frame
    /// query to the bridge, its encoding there included); 0 from operators that predate it.
    #[serde(default)]
    pub image_ms: u32,
    /// The bytes of that screenshot as the model was sent it.
    #[serde(default)]
    pub image_bytes: u32,
    /// Writing the step's plan to the journal before its action ran (the step's done entry
    /// is written after this record is published).
    #[serde(default)]
    pub journal_ms: u32,
}

/// Published by the operator on `task/{task_id}/step/{n}/outcome` once a step's action ran:
/// the frames before and after it with where they are held, and the step's timings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepOutcomeRecord {
    pub task_id: TaskId,
    pub step: u32,
    pub device: DeviceSerial,
    pub action_id: ActionId,
    /// The action's arguments as the model wrote them, in its own coordinates (JSON text).
    pub model_action: String,
    pub frame_before: FrameMeta,
    pub frame_after: FrameMeta,
    pub execution: StepExecution,
    /// The bridge had executed this action id already and gave its first outcome.
    pub duplicate: bool,
    pub timings: StepTimings,
}

/// One published record of a task, as the operator's log keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "item", rename_all = "snake_case")]
pub enum RunItem {
    Event(TaskEvent),
    Step(StepRecord),
    Outcome(StepOutcomeRecord),
    Reflection(ReflectionRecord),
    Progress(ProgressRecord),
    Call(ModelCallRecord),
}

impl RunItem {
    /// Which task the item belongs to.
    pub fn task_id(&self) -> &TaskId {
        match self {
            RunItem::Event(e) => &e.task_id,
            RunItem::Step(s) => &s.task_id,
            RunItem::Outcome(o) => &o.task_id,
            RunItem::Reflection(r) => &r.task_id,
            RunItem::Progress(p) => &p.task_id,
            RunItem::Call(c) => &c.task_id,
        }
    }
}

macro_rules! run_items {
    ($($ty:ident => $variant:ident),* $(,)?) => {
        $(impl From<$ty> for RunItem {
            fn from(body: $ty) -> RunItem {
                RunItem::$variant(body)
            }
        })*
    };
}

run_items! {
    TaskEvent => Event,
    StepRecord => Step,
    StepOutcomeRecord => Outcome,
    ReflectionRecord => Reflection,
    ProgressRecord => Progress,
    ModelCallRecord => Call,
}

/// Sent to `svc/operator/{instance}/log`: what has this operator published about a task
/// (`None`: about every task it holds)?
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskLogRequest {
    pub task_id: Option<TaskId>,
}

/// Everything an operator published about one task since it began driving it, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskLog {
    pub request: TaskRequest,
    pub items: Vec<RunItem>,
}

/// The operator's reply to a [`TaskLogRequest`]: its running tasks and its last finished ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskLogReply {
    pub tasks: Vec<TaskLog>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_prompts_are_cut_at_a_character_boundary_and_say_so() {
        let prompt = "é".repeat(MAX_CALL_TEXT_BYTES);
        let call = ModelCall::new(&prompt, "ok", &ModelUsage::default());
        assert!(call.prompt.len() <= MAX_CALL_TEXT_BYTES);
        assert!(call.prompt.ends_with("bytes cut]"));
        assert_eq!(call.reply, "ok");
    }
}
