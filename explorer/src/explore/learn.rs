//! Learn: the summarizer turns a step's before/after pair into knowledge items for the store,
//! and every few steps the critic looks at the last frames and advises where to go next.

use std::sync::{Arc, Mutex};

use mobileuse_model::{labelled_field, ChatMessage, ImageData, PromptRole};
use mobileuse_protocol::{FrameMeta, ServiceError};
use tracing::warn;

use super::{or_none, Exploration, Outcome};
use crate::store::{Added, KnowledgeStore};

/// The knowledge lines of a summarizer reply: the `- ` items after `Knowledge:`; none when
/// it says there is nothing (or lists nothing).
pub fn knowledge_lines(reply: &str) -> Vec<String> {
    let is_nothing = |l: &str| {
        matches!(
            l.to_ascii_lowercase().trim_end_matches('.'),
            "none" | "nothing" | "(none)" | "nothing new" | "n/a" | ""
        )
    };
    let mut lines = reply.lines();
    let mut inline = None;
    for line in lines.by_ref() {
        let cleaned = line.trim().trim_start_matches(['*', '#', ' ']);
        // `get` and not slicing: the line is model text, and byte 9 may be inside a
        // character ("Knowledg’s", "知识...").
        let head = cleaned
            .get(..9)
            .filter(|h| h.eq_ignore_ascii_case("knowledge"));
        if let (Some(_), Some(rest)) = (head, cleaned.get(9..)) {
            let rest = rest.trim_start_matches('*').trim_start();
            if let Some(value) = rest.strip_prefix(':') {
                inline = Some(value.trim_start_matches('*').trim().to_owned());
                break;
            }
        }
    }
    let Some(inline) = inline else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let inline = inline.trim_start_matches(['-', '*', ' ']).trim();
    if !is_nothing(inline) {
        out.push(inline.to_owned());
    }
    for line in lines {
        let trimmed = line.trim();
        let Some(item) = trimmed
            .strip_prefix('-')
            .or_else(|| trimmed.strip_prefix('*'))
            .or_else(|| trimmed.strip_prefix('\u{2022}'))
        else {
            if trimmed.is_empty() {
                continue;
            }
            break;
        };
        let item = item.trim();
        if !is_nothing(item) {
            out.push(item.to_owned());
        }
    }
    out
}

impl Exploration<'_> {
    /// Summarizes an executed step into knowledge and stores what is new. A failing
    /// summarizer teaches nothing; only a frame that cannot be fetched is an error.
    pub(super) async fn learn(
        &self,
        step: u32,
        (line, thought): (&str, &str),
        knowledge: &str,
        before: ImageData,
        after: &FrameMeta,
        outcome: &mut Outcome,
    ) -> Result<(), ServiceError> {
        let after_image = self.fetch(after).await?;
        let trajectory = format!(
            "{line}\nThought: {}\nThe first screenshot is before the action, the second after it.",
            thought.trim()
        );
        let lines = match self
            .summarize(knowledge, &trajectory, before, after_image)
            .await
        {
            Ok(lines) => lines,
            Err(e) => {
                warn!(step, "summarizer failed; the step teaches nothing: {e}");
                return Ok(());
            }
        };
        let run_id = self.request.run_id.as_str();
        for text in lines {
            match add_item(self.store, &self.request.app, &text, run_id).await {
                Ok(added) => {
                    let item = added.item().clone();
                    if !outcome
                        .learned
                        .iter()
                        .any(|l| l.knowledge_id == item.knowledge_id)
                    {
                        outcome.learned.push(item);
                    }
                }
                Err(e) => warn!("cannot store knowledge: {e}"),
            }
        }
        Ok(())
    }

    /// Asks the critic after every `critic_every` steps; its advice is the next feedback.
    pub(super) async fn advise(&mut self, step: u32, steps: u32, knowledge: &str) {
        let every = self.settings.critic_every;
        if every == 0 || !steps.is_multiple_of(every) {
            return;
        }
        match self.critic(knowledge).await {
            Ok(Some(advice)) => self.feedback = format!("Reviewer's advice: {advice}"),
            Ok(None) => {}
            Err(e) => warn!(step, "critic failed: {e}"),
        }
    }

    async fn summarize(
        &self,
        knowledge: &str,
        trajectory: &str,
        before: ImageData,
        after: ImageData,
    ) -> Result<Vec<String>, String> {
        let text = PromptRole::ExplorerSummarizer
            .render(&[
                ("app", self.request.app.as_str()),
                ("knowledge", or_none(knowledge)),
                ("trajectory", trajectory),
            ])
            .map_err(|e| e.to_string())?;
        let reply = self
            .models
            .reviewer
            .chat(&[ChatMessage::user_with_images(text, [before, after])])
            .await
            .map_err(|e| e.to_string())?;
        Ok(knowledge_lines(&reply.text))
    }

    async fn critic(&self, knowledge: &str) -> Result<Option<String>, String> {
        let history = &self.history;
        let frames = self.settings.critic_frames.max(1);
        let mut images = Vec::new();
        for step in history.iter().rev().take(frames).rev() {
            if let Some(frame) = &step.frame_after {
                images.push(self.fetch(frame).await.map_err(|e| e.message)?);
            }
        }
        let lines = history
            .iter()
            .rev()
            .take(6)
            .rev()
            .map(|s| s.line.as_str())
            .collect::<Vec<_>>()
            .join("\n");
        let text = PromptRole::ExplorerCritic
            .render(&[
                ("app", self.request.app.as_str()),
                ("knowledge", or_none(knowledge)),
                ("history", or_none(&lines)),
            ])
            .map_err(|e| e.to_string())?;
        let reply = self
            .models
            .reviewer
            .chat(&[ChatMessage::user_with_images(text, images)])
            .await
            .map_err(|e| e.to_string())?;
        Ok(labelled_field(&reply.text, "advice").filter(|a| !a.trim().is_empty()))
    }
}

/// What the store holds of the app, newest 30 items, as the prompts show it.
pub(super) async fn stored_knowledge(store: &Arc<Mutex<KnowledgeStore>>, app: &str) -> String {
    let store = store.clone();
    let app = app.to_owned();
    let items = tokio::task::spawn_blocking(move || {
        store
            .lock()
            .map_err(|_| "store lock poisoned".to_owned())
            .and_then(|s| s.list(Some(&app)).map_err(|e| e.to_string()))
    })
    .await
    .map_err(|e| e.to_string())
    .and_then(|r| r);
    match items {
        Ok(items) => items
            .iter()
            .rev()
            .take(30)
            .map(|i| format!("- {}", i.text))
            .collect::<Vec<_>>()
            .join("\n"),
        Err(e) => {
            warn!("cannot read the store: {e}");
            String::new()
        }
    }
}

async fn add_item(
    store: &Arc<Mutex<KnowledgeStore>>,
    app: &str,
    text: &str,
    run: &str,
) -> Result<Added, String> {
    let store = store.clone();
    let (app, text, run) = (app.to_owned(), text.to_owned(), run.to_owned());
    tokio::task::spawn_blocking(move || {
        store
            .lock()
            .map_err(|_| "store lock poisoned".to_owned())?
            .add(&app, &text, Some(&run))
            .map_err(|e| e.to_string())
    })
    .await
    .map_err(|e| e.to_string())?
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summarizer_replies_become_lines() {
        let reply = "Knowledge:\n- New notes start with the + button.\n- Save is top right.\n";
        assert_eq!(
            knowledge_lines(reply),
            vec!["New notes start with the + button.", "Save is top right."]
        );
        assert!(knowledge_lines("Knowledge: none").is_empty());
        assert!(knowledge_lines("Knowledge:\n- nothing new").is_empty());
        assert!(knowledge_lines("I see nothing").is_empty());
        assert_eq!(
            knowledge_lines("**Knowledge:**\n- Title field: tap it first.\n- Two\nDone."),
            vec!["Title field: tap it first.", "Two"]
        );
        // Model text is not ASCII: a character across byte 9 is no "knowledge" label.
        assert!(knowledge_lines("Knowledg’s: none of it").is_empty());
        assert!(knowledge_lines("知识知识知识: 一").is_empty());
        assert_eq!(knowledge_lines("KNOWLEDGE: ünïcode"), vec!["ünïcode"]);
    }
}
