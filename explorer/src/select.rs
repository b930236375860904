//! The optional model step of retrieval (`--knowledge-select model`), as in the reference:
//! the store's best candidates go to the model, which picks the app the task is done in and
//! the notes that help; those are the reply. A model that fails or answers nothing usable
//! leaves the store's own ranking, so retrieval never fails for it.

use mobileuse_model::{labelled_field, ChatMessage, ModelClient, PromptRole};
use mobileuse_protocol::ScoredKnowledge;
use tracing::{debug, warn};

/// How retrieval picks the items of a reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum KnowledgeSelect {
    /// The store's ranking alone (no model call per task).
    #[default]
    Search,
    /// The store's best candidates, then the model picks the app and the items.
    Model,
}

/// How many of the store's candidates the model sees.
pub const CANDIDATES: usize = 20;

/// The items the model picks from `candidates` for `instruction`, at most `limit`; the
/// store's first `limit` when the model cannot say.
pub async fn pick(
    model: &ModelClient,
    instruction: &str,
    candidates: Vec<ScoredKnowledge>,
    limit: usize,
) -> Vec<ScoredKnowledge> {
    if candidates.len() <= 1 {
        return candidates;
    }
    match ask(model, instruction, &candidates, limit).await {
        Ok(picked) if !picked.is_empty() => picked
            .into_iter()
            .filter_map(|i| candidates.get(i).cloned())
            .take(limit)
            .collect(),
        Ok(_) => {
            debug!("the model picked no knowledge for the task");
            Vec::new()
        }
        Err(e) => {
            warn!("knowledge selection by the model failed; using the store's ranking: {e}");
            candidates.into_iter().take(limit).collect()
        }
    }
}

/// The indexes (into `candidates`) the model picked, most useful first.
async fn ask(
    model: &ModelClient,
    instruction: &str,
    candidates: &[ScoredKnowledge],
    limit: usize,
) -> Result<Vec<usize>, String> {
    let items = candidates
        .iter()
        .enumerate()
        .map(|(i, s)| format!("{}. [{}] {}", i + 1, s.item.app, s.item.text))
        .collect::<Vec<_>>()
        .join("\n");
    let limit_text = limit.to_string();
    let text = PromptRole::KnowledgeSelect
        .render(&[
            ("instruction", instruction),
            ("items", &items),
            ("limit", &limit_text),
        ])
        .map_err(|e| e.to_string())?;
    let reply = model
        .chat(&[ChatMessage::user(text)])
        .await
        .map_err(|e| e.to_string())?;
    let numbers = labelled_field(&reply.text, "items")
        .ok_or_else(|| format!("no `Items:` line in {:?}", reply.text))?;
    Ok(indexes(&numbers, candidates.len()))
}

/// "3, 1" as 0-based indexes below `count`, each once; "none" is empty.
fn indexes(numbers: &str, count: usize) -> Vec<usize> {
    let mut out = Vec::new();
    for n in numbers
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse::<usize>().ok())
    {
        if (1..=count).contains(&n) && !out.contains(&(n - 1)) {
            out.push(n - 1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::indexes;

    #[test]
    fn picked_numbers_are_read_loosely() {
        assert_eq!(indexes("3, 1", 5), vec![2, 0]);
        assert_eq!(indexes("#2 and #2, then 9", 5), vec![1]);
        assert_eq!(indexes("none", 5), Vec::<usize>::new());
        assert_eq!(indexes("0, 6", 5), Vec::<usize>::new());
    }
}
