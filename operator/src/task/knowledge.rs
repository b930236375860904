//! K_I: the knowledge items retrieved once for the instruction at the task's start.

use std::time::Duration;

use mobileuse_protocol::{KnowledgeQuery, KnowledgeReply};
use tracing::info;

use super::state::TaskState;
use super::{Shared, TaskError};
use crate::journal::Entry;

/// How many knowledge items a task gets, and how long the knowledge service may take.
const KNOWLEDGE_LIMIT: u32 = 5;
const KNOWLEDGE_TIMEOUT: Duration = Duration::from_secs(3);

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
            .query::<_, KnowledgeReply>(&key, query, KNOWLEDGE_TIMEOUT)
            .await
        {
            Ok(reply) => {
                let items: Vec<_> = reply.body.items.into_iter().map(|s| s.item).collect();
                info!(items = items.len(), "knowledge retrieved");
                items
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
