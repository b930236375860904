//! The answer step, as in the reference: a task whose instruction asks a question and that
//! ended in success without an `answer` gets one, written by the model from the steps, the
//! notes, the progress and the last screenshot.

use mobileuse_model::{labelled_field, model_call, or_none, ChatMessage, PromptRole};
use mobileuse_protocol::Role;
use tracing::{info, warn};

use super::state::TaskState;
use super::{record_call, Ctx};

/// Words that open a question ("What is the alarm time…", "How many contacts…").
const QUESTION_WORDS: &[&str] = &[
    "what", "which", "who", "whom", "whose", "when", "where", "why", "how", "is", "are", "was",
    "were", "do", "does", "did", "can", "could", "will", "would", "should", "has", "have",
];

/// Whether the instruction asks for an answer rather than for something to be done.
pub(super) fn asks_question(instruction: &str) -> bool {
    let text = instruction.trim();
    if text.ends_with('?') {
        return true;
    }
    let lower = text.to_lowercase();
    let first = lower.split_whitespace().next().unwrap_or_default();
    QUESTION_WORDS.contains(&first)
        || ["tell me", "find out", "let me know"]
            .iter()
            .any(|p| lower.starts_with(p))
}

/// Writes the task's answer when it needs one; a failing model call leaves the task's
/// success as it is, with no answer (logged).
pub(super) async fn write_if_missing(ctx: &Ctx<'_>, state: &mut TaskState) {
    if state.answer.is_some() || !asks_question(&state.request.instruction) {
        return;
    }
    match ask(ctx, state).await {
        Ok(answer) => {
            info!(%answer, "answer step: the task's answer written from its history");
            state.answer = Some(answer);
        }
        Err(e) => warn!("answer step failed; the task ends without an answer: {e}"),
    }
}

async fn ask(ctx: &Ctx<'_>, state: &mut TaskState) -> Result<String, String> {
    let history = state
        .records
        .iter()
        .map(|r| format!("Step {}: {}", r.step, r.description.trim()))
        .collect::<Vec<_>>()
        .join("\n");
    let text = PromptRole::Answer
        .render(&[
            ("instruction", state.request.instruction.as_str()),
            ("history", or_none(&history)),
            ("notes", or_none(&state.notes.join("\n"))),
            (
                "progress",
                or_none(state.progress.as_deref().unwrap_or_default()),
            ),
        ])
        .map_err(|e| e.to_string())?;
    let mut images = Vec::new();
    if let Some(frame) = &state.frame {
        match super::device::model_image(ctx, frame).await {
            Ok(image) => images.push(image),
            Err(e) => info!("the answer step goes on without the last screenshot: {e}"),
        }
    }
    let messages = [ChatMessage::user_with_images(text, images)];
    let started = std::time::Instant::now();
    let reply = ctx
        .shared
        .model
        .chat(&messages)
        .await
        .map_err(|e| e.to_string())?;
    let call = model_call(&messages, &reply, started.elapsed());
    record_call(ctx.shared, state, Role::Operator, call).await;
    state.counters.operator_calls += 1;
    state.add_usage(std::slice::from_ref(&reply.usage));
    let answer = labelled_field(&reply.text, "answer").unwrap_or_else(|| reply.text.clone());
    let answer = answer.trim();
    if answer.is_empty() {
        return Err("the model's answer was empty".into());
    }
    Ok(answer.to_owned())
}

#[cfg(test)]
mod tests {
    use super::asks_question;

    #[test]
    fn questions_are_told_from_tasks() {
        for q in [
            "What is the alarm time set for tomorrow?",
            "How many contacts are saved",
            "Is Wi-Fi on?",
            "Tell me the title of the newest note",
            "which alarm rings first",
        ] {
            assert!(asks_question(q), "{q}");
        }
        for t in [
            "Create a note called Groceries",
            "Turn on Bluetooth",
            "Set an alarm for 7:30",
            "",
        ] {
            assert!(!asks_question(t), "{t}");
        }
    }
}
