//! Knowledge and exploration: retrieving what the explorer learned, and asking it to learn.

use serde::{Deserialize, Serialize};

use crate::ids::{DeviceSerial, KnowledgeId, TaskId};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KnowledgeQuery {
    pub instruction: String,
    pub app: Option<String>,
    pub limit: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KnowledgeItem {
    pub knowledge_id: KnowledgeId,
    pub app: String,
    pub text: String,
    pub source_run: Option<String>,
    pub created_at_ms: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoredKnowledge {
    pub item: KnowledgeItem,
    pub score: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KnowledgeReply {
    pub items: Vec<ScoredKnowledge>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExploreRequest {
    pub run_id: TaskId,
    pub device: DeviceSerial,
    pub app: String,
    pub max_steps: u32,
    pub max_duration_ms: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExploreReport {
    pub run_id: TaskId,
    pub steps: u32,
    pub learned: Vec<KnowledgeItem>,
    pub stopped_because: String,
}
