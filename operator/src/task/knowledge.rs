//! K_I: the knowledge items retrieved once for the instruction at the task's start.

use std::time::Duration;

use mobileuse_protocol::{KnowledgeItem, KnowledgeQuery, KnowledgeReply, ScoredKnowledge};
use tracing::info;

use super::state::TaskState;
use super::{Shared, TaskError};
use crate::journal::Entry;

/// How many knowledge items a task gets, and how long the knowledge service may take.
const KNOWLEDGE_LIMIT: u32 = 5;
const KNOWLEDGE_TIMEOUT: Duration = Duration::from_secs(3);

/// The replies of every store that answered, as one list: best score first, then by app and
/// text, so the same stores give the same K_I whatever order they answered in; an item two
/// stores both hold (same app and text) once; at most `limit`.
fn merge(replies: impl Iterator<Item = KnowledgeReply>, limit: u32) -> Vec<KnowledgeItem> {
    let mut all: Vec<ScoredKnowledge> = replies.flat_map(|r| r.items).collect();
    all.sort_by(|a, b| {
        b.score
            .total_cmp(&a.score)
            .then_with(|| a.item.app.cmp(&b.item.app))
            .then_with(|| a.item.text.cmp(&b.item.text))
            .then_with(|| {
                a.item
                    .knowledge_id
                    .as_str()
                    .cmp(b.item.knowledge_id.as_str())
            })
    });
    let mut out: Vec<KnowledgeItem> = Vec::new();
    for scored in all {
        let item = scored.item;
        if !out.iter().any(|o| o.app == item.app && o.text == item.text) {
            out.push(item);
        }
    }
    out.truncate(limit as usize);
    out
}

/// Retrieves K_I for the instruction from the knowledge service (when the task has knowledge
/// on) and journals it, so a resumed task uses the same items. An absent or failing service
/// means no knowledge, never a failed task.
pub(super) async fn retrieve(shared: &Shared, state: &mut TaskState) -> Result<(), TaskError> {
    let items = if state.request.options.knowledge {
        let bus = &shared.bus;
        let query = KnowledgeQuery {
            instruction: state.request.instruction.clone(),
            app: None,
            limit: KNOWLEDGE_LIMIT,
        };
        let key = bus.keys().knowledge_query();
        match bus
            .query_all::<_, KnowledgeReply>(&key, query, KNOWLEDGE_TIMEOUT)
            .await
        {
            Ok(replies) if !replies.is_empty() => {
                let stores = replies.len();
                let items = merge(replies.into_iter().map(|r| r.body), KNOWLEDGE_LIMIT);
                info!(items = items.len(), stores, "knowledge retrieved");
                items
            }
            Ok(_) => {
                info!("going on without knowledge: no knowledge store answered");
                Vec::new()
            }
            Err(e) => {
                info!("going on without knowledge: {e}");
                Vec::new()
            }
        }
    } else {
        Vec::new()
    };
    let entry = Entry::Knowledge {
        items: items.clone(),
    };
    shared
        .journal
        .append(&state.request.task_id, &entry)
        .await?;
    state.knowledge = Some(items);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mobileuse_protocol::KnowledgeId;

    fn scored(id: &str, app: &str, text: &str, score: f64) -> ScoredKnowledge {
        ScoredKnowledge {
            item: KnowledgeItem {
                knowledge_id: KnowledgeId::new(id).unwrap(),
                app: app.into(),
                text: text.into(),
                source_run: None,
                created_at_ms: 0,
            },
            score,
        }
    }

    #[test]
    fn every_stores_items_merge_the_same_way_whatever_the_order() {
        let a = KnowledgeReply {
            items: vec![
                scored("kn-1", "Notes", "The + button makes a note.", 2.0),
                scored("kn-2", "Notes", "Save is top right.", 1.0),
            ],
        };
        let b = KnowledgeReply {
            items: vec![
                scored("kn-9", "Notes", "The + button makes a note.", 1.5),
                scored("kn-3", "Clock", "Alarms are on the Alarm tab.", 1.0),
            ],
        };
        let one = merge([a.clone(), b.clone()].into_iter(), 5);
        let other = merge([b, a].into_iter(), 5);
        assert_eq!(one, other, "deterministic");
        let texts: Vec<&str> = one.iter().map(|i| i.text.as_str()).collect();
        assert_eq!(
            texts,
            vec![
                "The + button makes a note.",
                "Alarms are on the Alarm tab.",
                "Save is top right."
            ]
        );
        assert_eq!(merge(std::iter::empty(), 5), Vec::new());
    }
}
