//! Every message of the system. Names follow the role they play: `...Request` is sent to a
//! service, `...Reply` comes back, `...Event`/`...Record` are published for anyone to see.
//!
//! Field names are part of the wire format (MessagePack maps with named fields); renaming
//! one is a breaking change and the golden tests say so. Coordinates in [`Action`] are
//! always device pixels: model-space coordinates are mapped by the model client before an
//! action is built.

use serde::{Deserialize, Serialize};

use crate::ids::{ActionId, DeviceSerial, FrameId, InstanceId, KnowledgeId, TaskId};
use crate::role::Role;

/// Implemented by every type that travels on the bus as an envelope body. `KIND` names the
/// type on the wire so a decoder can refuse a body of the wrong type. Every kind also has a
/// byte limit and field limits in [`crate::limits`].
pub trait Message: Serialize + for<'de> Deserialize<'de> + crate::limits::FieldLimits {
    const KIND: &'static str;
}

macro_rules! messages {
    ($($ty:ident => $kind:literal),* $(,)?) => {
        $(impl Message for $ty { const KIND: &'static str = $kind; })*
        /// Every message kind, for tools that list or check them.
        pub const ALL_KINDS: &[&str] = &[$($kind),*];
    };
}

messages! {
    TaskRequest => "task.request",
    TaskAccepted => "task.accepted",
    TaskEvent => "task.event",
    TaskStatusRequest => "task.status.request",
    TaskStatusReply => "task.status.reply",
    StepRecord => "task.step",
    ActionRequest => "device.act.request",
    ActionOutcome => "device.act.outcome",
    CaptureRequest => "device.capture.request",
    FrameMeta => "device.frame.meta",
    FrameRequest => "device.frame.request",
    Frame => "device.frame",
    DeviceInfo => "device.info",
    ActionReflectionRequest => "reflect.action.request",
    TrajectoryReflectionRequest => "reflect.trajectory.request",
    GlobalReflectionRequest => "reflect.global.request",
    ReflectionRecord => "reflect.record",
    ProgressRequest => "progress.request",
    ProgressRecord => "progress.record",
    KnowledgeQuery => "knowledge.query",
    KnowledgeReply => "knowledge.reply",
    ExploreRequest => "explore.request",
    ExploreReport => "explore.report",
    ServiceError => "service.error",
    Heartbeat => "heartbeat",
}

// ---------------------------------------------------------------------------------------
// Geometry and actions

/// A point in device pixels, origin top left.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Point {
    pub x: i32,
    pub y: i32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Size {
    pub width: u32,
    pub height: u32,
}

/// An axis-aligned box in device pixels, `x`/`y` its top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SystemButton {
    Back,
    Home,
    Menu,
    Enter,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TerminateStatus {
    Success,
    Failure,
}

/// The paper's action space (DESIGN.md section 6), with coordinates in device pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum Action {
    /// A key event: a name (`volume_up`, `KEYCODE_VOLUME_UP`) or a key code number.
    Key {
        text: String,
    },
    Click {
        coordinate: Point,
    },
    LongPress {
        coordinate: Point,
        time_ms: u32,
    },
    Swipe {
        coordinate: Point,
        coordinate2: Point,
    },
    Type {
        text: String,
    },
    ClearText,
    SystemButton {
        button: SystemButton,
    },
    /// Open an app by its label ("Clock") or package name.
    Open {
        text: String,
    },
    Wait {
        time_ms: u32,
    },
    TakeNote {
        text: String,
    },
    Answer {
        text: String,
    },
    Terminate {
        status: TerminateStatus,
    },
}

impl Action {
    /// The action's type as the model spells it (`click`, `long_press`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Action::Key { .. } => "key",
            Action::Click { .. } => "click",
            Action::LongPress { .. } => "long_press",
            Action::Swipe { .. } => "swipe",
            Action::Type { .. } => "type",
            Action::ClearText => "clear_text",
            Action::SystemButton { .. } => "system_button",
            Action::Open { .. } => "open",
            Action::Wait { .. } => "wait",
            Action::TakeNote { .. } => "take_note",
            Action::Answer { .. } => "answer",
            Action::Terminate { .. } => "terminate",
        }
    }

    /// Whether the device bridge executes this action (the rest stay in the operator).
    pub fn runs_on_device(&self) -> bool {
        !matches!(
            self,
            Action::TakeNote { .. } | Action::Answer { .. } | Action::Terminate { .. }
        )
    }
}

// ---------------------------------------------------------------------------------------
// Tasks

/// Per-task switches. Every reflector and the progressor can be turned off for one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskOptions {
    pub max_steps: u32,
    pub action_reflector: bool,
    pub trajectory_reflector: bool,
    pub global_reflector: bool,
    pub progressor: bool,
    pub knowledge: bool,
    /// Reflection-on-Demand threshold: the Action Reflector runs when the operator's
    /// confidence (mean log-probability of the action type's tokens) is <= theta.
    /// 0 reflects on every step.
    pub theta: f64,
}

impl Default for TaskOptions {
    fn default() -> Self {
        Self {
            max_steps: 30,
            action_reflector: true,
            trajectory_reflector: true,
            global_reflector: true,
            progressor: true,
            knowledge: true,
            theta: -0.001,
        }
    }
}

/// Sent to an operator instance's service key to start a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskRequest {
    pub task_id: TaskId,
    pub instruction: String,
    pub device: DeviceSerial,
    pub options: TaskOptions,
}

/// The operator's reply to a [`TaskRequest`]: it owns the task from now on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskAccepted {
    pub task_id: TaskId,
    pub operator: InstanceId,
    /// True when the task was already known (a resubmission or a resumed journal).
    pub resumed: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskOutcome {
    Success,
    Failure,
    /// The step budget ran out.
    StepBudgetExhausted,
    /// The task could not run (device missing, model unreachable, ...); see `reason`.
    Error,
    Cancelled,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    pub outcome: TaskOutcome,
    /// The answer for question-style tasks (`answer` action).
    pub answer: Option<String>,
    pub steps: u32,
    pub reason: String,
    pub counters: TaskCounters,
}

/// Per-task counters, kept by the operator and reported with the result.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskCounters {
    pub operator_calls: u32,
    pub action_reflections: u32,
    pub action_reflections_skipped: u32,
    pub trajectory_reflections: u32,
    pub trajectory_reflections_skipped: u32,
    pub global_reflections: u32,
    pub progress_updates: u32,
    pub parse_retries: u32,
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
}

/// The lifecycle of a task, published on `task/{task_id}/event`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum TaskEventKind {
    Accepted {
        instruction: String,
        device: DeviceSerial,
        operator: InstanceId,
    },
    Resumed {
        from_step: u32,
    },
    StepStarted {
        step: u32,
    },
    StepFinished {
        step: u32,
    },
    Paused {
        reason: String,
    },
    Finished {
        result: TaskResult,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskEvent {
    pub task_id: TaskId,
    pub event: TaskEventKind,
}

/// Sent to `svc/operator/{instance}/status`: how does this task stand?
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskStatusRequest {
    pub task_id: TaskId,
}

/// Where a task stands, as the operator that owns it knows from its journal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum TaskStatus {
    /// Running (or waiting to resume from its journal) at step `step`, counted from 0.
    Running {
        step: u32,
    },
    Finished {
        result: TaskResult,
    },
    /// This operator does not know the task.
    Unknown,
}

/// The operator's reply to a [`TaskStatusRequest`]. `mobileuse run` takes a task's result
/// from this reply of the operator that accepted the task, not from a `Finished` event,
/// which anyone able to publish could fake.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskStatusReply {
    pub task_id: TaskId,
    pub status: TaskStatus,
}

/// Tokens one model call used (OpenTelemetry `gen_ai.usage.*`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelUsage {
    pub model: String,
    pub prompt_tokens: u32,
    pub completion_tokens: u32,
}

/// What happened to the action of a step on the device.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum StepExecution {
    /// Executed on the device; the after-frame is `frame_after`.
    Executed,
    /// Handled by the operator itself (`take_note`, `answer`, `terminate`).
    Internal,
    Failed {
        error: String,
    },
}

/// One step of a task, published on `task/{task_id}/step/{n}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    pub task_id: TaskId,
    pub step: u32,
    pub thought: String,
    pub description: String,
    pub action: Action,
    pub action_id: ActionId,
    /// Mean log-probability of the tokens of the action type; `None` when the server
    /// returned no log-probabilities (then the step counts as low confidence).
    pub confidence: Option<f64>,
    pub frame_before: FrameId,
    pub frame_after: Option<FrameId>,
    pub execution: StepExecution,
    pub knowledge_used: Vec<KnowledgeId>,
    pub usage: ModelUsage,
}

// ---------------------------------------------------------------------------------------
// Device bridge

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    Png,
    Jpeg,
    Webp,
    /// RGBA, 8 bits a channel, row-major, no header.
    Rgba8,
}

/// How the bridge waits for the screen after an action.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SettleOptions {
    /// Give up waiting for two equal consecutive frames after this long.
    pub max_ms: u32,
    /// Pause between the captures that are compared.
    pub interval_ms: u32,
}

impl Default for SettleOptions {
    fn default() -> Self {
        Self {
            max_ms: 3000,
            interval_ms: 150,
        }
    }
}

/// Sent to `device/{serial}/act`: execute one action, then capture the settled screen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionRequest {
    pub action_id: ActionId,
    pub action: Action,
    pub settle: SettleOptions,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum ActionStatus {
    Executed,
    /// Refused before touching the device (e.g. a coordinate outside the screen).
    Rejected {
        error: String,
    },
    /// The device failed or dropped off while acting.
    Failed {
        error: String,
    },
}

/// The bridge's reply to an [`ActionRequest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionOutcome {
    pub action_id: ActionId,
    pub status: ActionStatus,
    /// The settled screen after the action.
    pub frame_after: Option<FrameMeta>,
    /// True when this action id had been executed before and this is the first outcome again.
    pub duplicate: bool,
    pub execute_ms: u32,
    pub settle_ms: u32,
}

/// Sent to `device/{serial}/capture`: take a fresh screenshot now.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureRequest {
    pub settle: Option<SettleOptions>,
}

/// What a captured screenshot is, without its pixels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameMeta {
    pub frame_id: FrameId,
    pub device: DeviceSerial,
    pub format: ImageFormat,
    pub width: u32,
    pub height: u32,
    pub captured_at_ms: u64,
    /// How it was captured, e.g. `screencap-raw` or `screencap-png`.
    pub capture_method: String,
    /// A hash of the pixels below the status bar (whose clock changes on its own), filled by
    /// the bridge: equal hashes mean the same screen, although frame ids differ per capture.
    /// `None` from bridges that predate it.
    #[serde(default)]
    pub content_hash: Option<u64>,
}

/// Sent to `device/{serial}/frame/{frame_id}`: the encoding the caller wants.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRequest {
    pub format: ImageFormat,
    /// Downscale so that the longer side is at most this many pixels (never upscale).
    pub max_side: Option<u32>,
}

/// A screenshot with its pixels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frame {
    pub meta: FrameMeta,
    #[serde(with = "serde_bytes")]
    pub bytes: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AppInfo {
    pub package: String,
    pub label: Option<String>,
    pub launch_activity: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviceState {
    Online,
    Offline,
    Unauthorized,
}

/// Published (and queryable) on `device/{serial}/info`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DeviceInfo {
    pub serial: DeviceSerial,
    pub state: DeviceState,
    pub model: String,
    pub android_version: String,
    pub sdk: u32,
    pub screen: Size,
    pub density: u32,
    pub capture_method: String,
    pub apps: Vec<AppInfo>,
    /// The bridge instance serving this device.
    pub bridge: InstanceId,
}

// ---------------------------------------------------------------------------------------
// Reflection and progress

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
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressRequest {
    pub task_id: TaskId,
    pub step: u32,
    pub instruction: String,
    pub previous: Option<String>,
    pub history: Vec<StepSummary>,
    pub current: StepSummary,
    pub reflections: Vec<ReflectionRecord>,
}

/// Published on `task/{task_id}/step/{n}/progress`; the progressor replies with it too.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressRecord {
    pub task_id: TaskId,
    pub step: u32,
    /// `None` when the progressor was skipped; `skipped` says why.
    pub progress: Option<String>,
    pub skipped: Option<String>,
    pub usage: Option<ModelUsage>,
}

// ---------------------------------------------------------------------------------------
// Knowledge and exploration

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

// ---------------------------------------------------------------------------------------
// Services

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The request could not be decoded (e.g. sent by a newer version).
    BadRequest,
    /// The service understood but cannot do it (device missing, app unknown, ...).
    Unavailable,
    /// The work failed inside the service (model error, adb error, ...).
    Internal,
    Timeout,
    /// The caller may not do this, e.g. use an action id another sender used first.
    Forbidden,
}

/// A service's error reply. `message` says what the user can do about it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("{code:?}: {message}")]
pub struct ServiceError {
    pub code: ErrorCode,
    pub message: String,
}

impl ServiceError {
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

/// A small message with no content, used by tests and health checks.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Heartbeat {
    pub seq: u64,
    pub note: String,
}
