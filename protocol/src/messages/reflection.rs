//! Reflection: the three reflectors' requests and verdicts, and the records they publish.

use serde::{Deserialize, Serialize};

use super::{Action, ModelUsage, Rect};
use crate::ids::{DeviceSerial, FrameId, TaskId};
use crate::role::Role;

/// A frame held by a device bridge, fetched by id (`device/{serial}/frame/{frame_id}`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRef {
    pub device: DeviceSerial,
    pub frame_id: FrameId,
}

/// What the reflectors and the progressor need to know about one past step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepSummary {
    pub step: u32,
    pub action: Action,
    pub description: String,
    pub thought: String,
    pub action_reflection: Option<ActionReflection>,
    pub frame_after: Option<FrameId>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionReflectionRequest {
    pub task_id: TaskId,
    pub step: u32,
    pub instruction: String,
    pub action: Action,
    pub description: String,
    pub thought: String,
    pub before: FrameRef,
    pub after: FrameRef,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionVerdict {
    Success,
    WrongPage,
    NoChange,
    Uncertain,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionReflection {
    pub verdict: ActionVerdict,
    /// What went wrong, for the operator's next prompt.
    pub error: Option<String>,
    /// The changed regions Perception found.
    pub changed: Vec<Rect>,
}

/// Why the trajectory reflector was asked.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "trigger", rename_all = "snake_case")]
pub enum TrajectoryTrigger {
    RepeatedAction { count: u32 },
    Cycle { period: u32 },
    UnchangedScreen { steps: u32 },
    ActionErrors { count: u32 },
    Periodic { every: u32 },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryReflectionRequest {
    pub task_id: TaskId,
    pub step: u32,
    pub instruction: String,
    pub trigger: TrajectoryTrigger,
    pub recent: Vec<StepSummary>,
    pub progress: Option<String>,
    pub frames: Vec<FrameRef>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryVerdict {
    OnTrack,
    OffTrack,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryReflection {
    pub verdict: TrajectoryVerdict,
    pub advice: String,
    pub trigger: TrajectoryTrigger,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GlobalReflectionRequest {
    pub task_id: TaskId,
    pub step: u32,
    pub instruction: String,
    pub history: Vec<StepSummary>,
    pub progress: Option<String>,
    /// The last few after-frames, oldest first.
    pub frames: Vec<FrameRef>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GlobalVerdict {
    Done,
    NotDone,
    Uncertain,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GlobalReflection {
    pub verdict: GlobalVerdict,
    pub reason: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReflectionLevel {
    Action,
    Trajectory,
    Global,
}

impl ReflectionLevel {
    pub fn as_str(self) -> &'static str {
        match self {
            ReflectionLevel::Action => "action",
            ReflectionLevel::Trajectory => "trajectory",
            ReflectionLevel::Global => "global",
        }
    }

    /// The service role that answers this level.
    pub fn role(self) -> Role {
        match self {
            ReflectionLevel::Action => Role::ActionReflector,
            ReflectionLevel::Trajectory => Role::TrajectoryReflector,
            ReflectionLevel::Global => Role::GlobalReflector,
        }
    }
}

/// The result of one reflection, or why none was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "result", rename_all = "snake_case")]
pub enum ReflectionOutcome {
    Action(ActionReflection),
    Trajectory(TrajectoryReflection),
    Global(GlobalReflection),
    Skipped { reason: String },
}

/// Published on `task/{task_id}/step/{n}/reflection/{level}`. Reflector services reply
/// with this too.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReflectionRecord {
    pub task_id: TaskId,
    pub step: u32,
    pub level: ReflectionLevel,
    pub outcome: ReflectionOutcome,
    pub usage: Option<ModelUsage>,
    /// The model call behind the outcome (prompt text and reply), for the run record. The
    /// operator moves it into a [`crate::ModelCallRecord`] before it publishes this record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub call: Option<super::ModelCall>,
    /// From the request's arrival at the reflector until its model request left: fetching
    /// the frames, Perception, drawing and encoding the images (0 from reflectors that
    /// predate it, and for outcomes without a model call).
    #[serde(default)]
    pub prepare_ms: u32,
}
