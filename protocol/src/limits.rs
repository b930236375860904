//! How big a message may be: one table of byte limits per message kind, checked before a
//! payload is decoded, and the field limits checked on a served request after it decoded.
//!
//! A payload over its kind's limit is refused without reading a byte of it: [`Bus::serve`]
//! answers `BadRequest` with the limit and what it got, [`codec::decode`] (and so
//! [`Subscription::recv`] and query replies) returns [`DecodeError::TooLarge`], and a
//! [`Watch`] refuses any sample over [`MAX_PUBLISHED_BYTES`]. The limits sit well above what
//! real use sends: a global reflection or progress request carries the whole history of a
//! task, so theirs fits [`MAX_HISTORY_STEPS`] long steps; frames travel only in replies
//! (`device/{serial}/frame/{id}`), never inside a request. ARCHITECTURE.md ("Limits") prints
//! the same table.
//!
//! [`Bus::serve`]: crate::Bus::serve
//! [`codec::decode`]: crate::codec::decode
//! [`Subscription::recv`]: crate::Subscription::recv
//! [`Watch`]: crate::Watch
//! [`DecodeError::TooLarge`]: crate::DecodeError::TooLarge

use crate::messages::*;

pub const KIB: usize = 1024;
pub const MIB: usize = 1024 * 1024;

/// The longest task instruction, in characters (also in knowledge queries, reflection and
/// progress requests, which repeat it).
pub const MAX_INSTRUCTION_CHARS: usize = 8 * 1024;
/// The longest text of one `type` action, in characters. The bridge splits it into as many
/// adb requests as it needs.
pub const MAX_TYPE_TEXT_CHARS: usize = 16 * 1024;
/// The longest app name, key name or other short name in a request, in characters.
pub const MAX_NAME_CHARS: usize = 256;
/// The most steps a task may have, and so the longest history a request carries.
pub const MAX_HISTORY_STEPS: usize = 500;
/// The most frames a reflection request may name (each is fetched from its bridge).
pub const MAX_FRAME_REFS: usize = 16;
/// The largest sample of any kind that is published (not a query or reply): what a
/// [`crate::Watch`], which does not know the kind before decoding, accepts.
pub const MAX_PUBLISHED_BYTES: usize = MIB;
/// The limit of a kind missing from [`MESSAGE_LIMITS`] (a test keeps the table complete).
pub const DEFAULT_MAX_BYTES: usize = 64 * KIB;

/// The byte limit of one message kind, with what to do when it is hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    pub kind: &'static str,
    /// The type's name, for messages a person reads.
    pub name: &'static str,
    /// The largest encoded envelope accepted, in bytes.
    pub max_bytes: usize,
    /// What the sender can do about it.
    pub advice: &'static str,
}

const fn limit<T: Message>(max_bytes: usize, advice: &'static str) -> Limit {
    Limit {
        kind: T::KIND,
        name: T::NAME,
        max_bytes,
        advice,
    }
}

/// Every message kind and the largest envelope of it that is read (the whole encoded
/// payload, envelope included).
pub const MESSAGE_LIMITS: &[Limit] = &[
    // Requests a service serves.
    limit::<TaskRequest>(64 * KIB, "shorten the instruction"),
    limit::<ActionRequest>(128 * KIB, "type a long text in several actions"),
    limit::<CaptureRequest>(4 * KIB, "send only the settle options"),
    limit::<FrameRequest>(4 * KIB, "frames are named by the key; send only the format"),
    limit::<ActionReflectionRequest>(
        256 * KIB,
        "shorten the instruction, thought or description; frames go by id",
    ),
    limit::<TrajectoryReflectionRequest>(MIB, "send only the last few steps; frames go by id"),
    limit::<GlobalReflectionRequest>(
        8 * MIB,
        "shorten the steps' thoughts and descriptions; frames go by id",
    ),
    limit::<ProgressRequest>(8 * MIB, "shorten the steps' thoughts and descriptions"),
    limit::<KnowledgeQuery>(64 * KIB, "shorten the instruction"),
    limit::<ExploreRequest>(8 * KIB, "shorten the app name"),
    limit::<Heartbeat>(4 * KIB, "shorten the note"),
    limit::<TaskStatusRequest>(4 * KIB, "this is a bug in the caller"),
    limit::<TaskCancelRequest>(4 * KIB, "this is a bug in the caller"),
    limit::<LeaseRequest>(4 * KIB, "name the holder by its task id"),
    limit::<TaskLogRequest>(4 * KIB, "this is a bug in the recorder"),
    // Replies.
    limit::<TaskAccepted>(4 * KIB, "this is a bug in the operator"),
    limit::<TaskStatusReply>(256 * KIB, "shorten the answer or reason"),
    limit::<TaskCancelReply>(4 * KIB, "this is a bug in the operator"),
    limit::<ActionOutcome>(64 * KIB, "this is a bug in the bridge"),
    limit::<LeaseReply>(4 * KIB, "this is a bug in the bridge"),
    limit::<FrameMeta>(4 * KIB, "this is a bug in the bridge"),
    limit::<Frame>(64 * MIB, "ask for a PNG or JPEG, or a smaller max_side"),
    limit::<ReflectionRecord>(MIB, "shorten the reflection"),
    limit::<ProgressRecord>(MIB, "shorten the progress"),
    limit::<TaskLogReply>(64 * MIB, "ask for one task"),
    limit::<KnowledgeReply>(4 * MIB, "ask for fewer items"),
    limit::<ExploreReport>(4 * MIB, "explore in shorter runs"),
    limit::<ServiceError>(64 * KIB, "shorten the message"),
    // Published (a monitor sees these).
    limit::<TaskEvent>(256 * KIB, "shorten the answer or reason"),
    limit::<StepRecord>(256 * KIB, "shorten the thought or description"),
    limit::<StepOutcomeRecord>(64 * KIB, "this is a bug in the operator"),
    limit::<ModelCallRecord>(
        MAX_PUBLISHED_BYTES,
        "prompts and replies are cut to 256 KiB",
    ),
    limit::<DeviceInfo>(MAX_PUBLISHED_BYTES, "this phone lists too many apps"),
];

/// The limit of `kind` (the default one for a kind the table does not list).
pub fn limit_of(kind: &str) -> Limit {
    MESSAGE_LIMITS
        .iter()
        .find(|l| l.kind == kind)
        .copied()
        .unwrap_or(Limit {
            kind: "",
            name: "message",
            max_bytes: DEFAULT_MAX_BYTES,
            advice: "send a smaller message",
        })
}

/// The byte limit of message type `T`.
pub fn max_bytes<T: Message>() -> usize {
    limit_of(T::KIND).max_bytes
}

/// A message or one of its fields over its limit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LimitError {
    #[error(
        "{} {name} may be at most {max_bytes} bytes; got {got_bytes}; {advice}",
        article(name)
    )]
    TooLarge {
        name: &'static str,
        max_bytes: usize,
        got_bytes: usize,
        advice: &'static str,
    },
    #[error(
        "{} {name}'s {field} may be at most {max} {unit}; got {got}; {advice}",
        article(name)
    )]
    Field {
        name: &'static str,
        field: &'static str,
        max: usize,
        got: usize,
        unit: &'static str,
        advice: &'static str,
    },
}

/// "a" or "an", for a type name.
fn article(name: &str) -> &'static str {
    match name.chars().next() {
        Some('A' | 'E' | 'I' | 'O' | 'U' | 'a' | 'e' | 'i' | 'o' | 'u') => "an",
        _ => "a",
    }
}

/// Whether `len` bytes of kind `kind` may be read. Call before decoding.
pub fn check_size(kind: &str, len: usize) -> Result<(), LimitError> {
    let limit = limit_of(kind);
    if len > limit.max_bytes {
        return Err(LimitError::TooLarge {
            name: limit.name,
            max_bytes: limit.max_bytes,
            got_bytes: len,
            advice: limit.advice,
        });
    }
    Ok(())
}

/// Whether a sample of unknown kind (what a monitor receives) may be read.
pub fn check_published_size(len: usize) -> Result<(), LimitError> {
    if len > MAX_PUBLISHED_BYTES {
        return Err(LimitError::TooLarge {
            name: "published message",
            max_bytes: MAX_PUBLISHED_BYTES,
            got_bytes: len,
            advice: "only task records, events and device info are published; fetch large \
                     data by query",
        });
    }
    Ok(())
}

/// The limits on a message's fields, checked on a request after it decoded. Every message
/// type implements it (most with no field limits), so a new kind cannot skip this table.
pub trait FieldLimits {
    fn check_fields(&self) -> Result<(), LimitError> {
        Ok(())
    }
}

macro_rules! no_field_limits {
    ($($ty:ty),* $(,)?) => { $(impl FieldLimits for $ty {})* };
}

no_field_limits!(
    TaskAccepted,
    TaskStatusRequest,
    TaskStatusReply,
    TaskCancelRequest,
    TaskCancelReply,
    TaskEvent,
    StepRecord,
    ActionOutcome,
    CaptureRequest,
    FrameMeta,
    FrameRequest,
    Frame,
    DeviceInfo,
    ReflectionRecord,
    ProgressRecord,
    StepOutcomeRecord,
    ModelCallRecord,
    TaskLogRequest,
    TaskLogReply,
    KnowledgeReply,
    ExploreReport,
    ServiceError,
    Heartbeat,
    LeaseReply,
);

fn chars(
    name: &'static str,
    field: &'static str,
    text: &str,
    max: usize,
    advice: &'static str,
) -> Result<(), LimitError> {
    // The byte limit of the message already bounds this count.
    count(name, field, text.chars().count(), max, "characters", advice)
}

fn count(
    name: &'static str,
    field: &'static str,
    got: usize,
    max: usize,
    unit: &'static str,
    advice: &'static str,
) -> Result<(), LimitError> {
    if got > max {
        return Err(LimitError::Field {
            name,
            field,
            max,
            got,
            unit,
            advice,
        });
    }
    Ok(())
}

fn instruction(name: &'static str, text: &str) -> Result<(), LimitError> {
    chars(
        name,
        "instruction",
        text,
        MAX_INSTRUCTION_CHARS,
        "shorten the instruction",
    )
}

fn action(name: &'static str, action: &Action) -> Result<(), LimitError> {
    match action {
        Action::Type { text } => chars(
            name,
            "type text",
            text,
            MAX_TYPE_TEXT_CHARS,
            "type a long text in several actions",
        ),
        Action::Key { text } => chars(name, "key", text, MAX_NAME_CHARS, "name one key"),
        Action::Open { text } => chars(name, "app name", text, MAX_NAME_CHARS, "name one app"),
        _ => Ok(()),
    }
}

fn steps(name: &'static str, field: &'static str, steps: &[StepSummary]) -> Result<(), LimitError> {
    count(
        name,
        field,
        steps.len(),
        MAX_HISTORY_STEPS,
        "steps",
        "a task has at most that many steps",
    )?;
    steps.iter().try_for_each(|s| action(name, &s.action))
}

fn frames(name: &'static str, frames: &[FrameRef]) -> Result<(), LimitError> {
    count(
        name,
        "frames",
        frames.len(),
        MAX_FRAME_REFS,
        "frames",
        "send only the last few after-frames",
    )
}

impl FieldLimits for TaskRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        instruction(Self::NAME, &self.instruction)?;
        count(
            Self::NAME,
            "max_steps",
            self.options.max_steps as usize,
            MAX_HISTORY_STEPS,
            "steps",
            "split the task",
        )
    }
}

impl FieldLimits for ActionRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        action(Self::NAME, &self.action)
    }
}

impl FieldLimits for ActionReflectionRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        instruction(Self::NAME, &self.instruction)?;
        action(Self::NAME, &self.action)
    }
}

impl FieldLimits for TrajectoryReflectionRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        instruction(Self::NAME, &self.instruction)?;
        steps(Self::NAME, "recent steps", &self.recent)?;
        frames(Self::NAME, &self.frames)
    }
}

impl FieldLimits for GlobalReflectionRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        instruction(Self::NAME, &self.instruction)?;
        steps(Self::NAME, "history", &self.history)?;
        frames(Self::NAME, &self.frames)
    }
}

impl FieldLimits for ProgressRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        instruction(Self::NAME, &self.instruction)?;
        steps(Self::NAME, "history", &self.history)?;
        action(Self::NAME, &self.current.action)
    }
}

impl FieldLimits for KnowledgeQuery {
    fn check_fields(&self) -> Result<(), LimitError> {
        instruction(Self::NAME, &self.instruction)?;
        match &self.app {
            Some(app) => chars(Self::NAME, "app", app, MAX_NAME_CHARS, "name one app"),
            None => Ok(()),
        }
    }
}

impl FieldLimits for LeaseRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        chars(
            Self::NAME,
            "holder",
            &self.holder,
            MAX_NAME_CHARS,
            "name the holder by its task id",
        )
    }
}

impl FieldLimits for ExploreRequest {
    fn check_fields(&self) -> Result<(), LimitError> {
        chars(Self::NAME, "app", &self.app, MAX_NAME_CHARS, "name one app")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::{self, Envelope, Sender};
    use crate::ids::{ActionId, DeviceSerial, FrameId, InstanceId, TaskId};
    use crate::role::Role;

    fn sender() -> Sender {
        Sender {
            role: Role::Test,
            instance: InstanceId::new("limits-1").unwrap(),
        }
    }

    #[test]
    fn every_kind_has_one_limit() {
        for kind in ALL_KINDS {
            let n = MESSAGE_LIMITS.iter().filter(|l| l.kind == *kind).count();
            assert_eq!(n, 1, "{kind} must be in MESSAGE_LIMITS exactly once");
        }
        assert_eq!(MESSAGE_LIMITS.len(), ALL_KINDS.len());
    }

    #[test]
    fn every_sample_fits_its_limit() {
        for sample in crate::samples::all() {
            assert!(
                check_size(sample.kind, sample.bytes.len()).is_ok(),
                "{} sample is {} bytes",
                sample.kind,
                sample.bytes.len()
            );
        }
    }

    #[test]
    fn published_limit_covers_every_published_kind() {
        for kind in [
            TaskEvent::KIND,
            StepRecord::KIND,
            ReflectionRecord::KIND,
            ProgressRecord::KIND,
            StepOutcomeRecord::KIND,
            ModelCallRecord::KIND,
            DeviceInfo::KIND,
        ] {
            assert!(limit_of(kind).max_bytes <= MAX_PUBLISHED_BYTES, "{kind}");
        }
    }

    #[test]
    fn size_check_names_the_limit_and_what_came() {
        let max = max_bytes::<KnowledgeQuery>();
        assert!(check_size(KnowledgeQuery::KIND, max).is_ok());
        let err = check_size(KnowledgeQuery::KIND, max + 1).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "a KnowledgeQuery may be at most {max} bytes; got {}; shorten the instruction",
                max + 1
            )
        );
    }

    fn summary(step: u32, thought: &str) -> StepSummary {
        StepSummary {
            step,
            action: Action::Type {
                text: "milk and eggs".into(),
            },
            description: "Type the list into the note body".into(),
            thought: thought.into(),
            action_reflection: Some(ActionReflection {
                verdict: ActionVerdict::WrongPage,
                error: Some("The tap opened the settings page instead of the note".into()),
                changed: vec![Rect {
                    x: 0,
                    y: 0,
                    width: 1080,
                    height: 2400,
                }],
            }),
            frame_after: Some(FrameId::new(format!("frame-{step:06}")).unwrap()),
        }
    }

    /// A history as long as a task may be, each step with a long thought, fits the global
    /// reflection and progress limits with room to spare.
    #[test]
    fn a_long_task_history_fits() {
        let thought = "I see the note editor with the title filled in. ".repeat(40); // ~2 KB
        let history: Vec<StepSummary> = (0..MAX_HISTORY_STEPS as u32)
            .map(|s| summary(s, &thought))
            .collect();
        let device = DeviceSerial::new("emulator-5554").unwrap();
        let frames: Vec<FrameRef> = (0..MAX_FRAME_REFS)
            .map(|i| FrameRef {
                device: device.clone(),
                frame_id: FrameId::new(format!("frame-{i:06}")).unwrap(),
            })
            .collect();
        let instruction = "x".repeat(MAX_INSTRUCTION_CHARS);
        let global = GlobalReflectionRequest {
            task_id: TaskId::new("task-long").unwrap(),
            step: MAX_HISTORY_STEPS as u32,
            instruction: instruction.clone(),
            history: history.clone(),
            progress: Some("p".repeat(4000)),
            frames,
        };
        assert!(global.check_fields().is_ok());
        let bytes = codec::encode(&Envelope::new(sender(), global)).unwrap();
        assert!(
            bytes.len() * 4 < max_bytes::<GlobalReflectionRequest>(),
            "{} bytes",
            bytes.len()
        );
        let progress = ProgressRequest {
            task_id: TaskId::new("task-long").unwrap(),
            step: MAX_HISTORY_STEPS as u32,
            instruction,
            previous: Some("p".repeat(4000)),
            current: history[0].clone(),
            history,
            reflections: Vec::new(),
        };
        assert!(progress.check_fields().is_ok());
        let bytes = codec::encode(&Envelope::new(sender(), progress)).unwrap();
        assert!(bytes.len() * 4 < max_bytes::<ProgressRequest>());
    }

    #[test]
    fn the_longest_fields_fit_their_messages() {
        // Four-byte characters everywhere: the worst case in bytes.
        let wide = |n: usize| "😀".repeat(n);
        let act = ActionRequest {
            action_id: ActionId::new("task.s1").unwrap(),
            action: Action::Type {
                text: wide(MAX_TYPE_TEXT_CHARS),
            },
            settle: SettleOptions::default(),
            then_encode: None,
        };
        assert!(act.check_fields().is_ok());
        let bytes = codec::encode(&Envelope::new(sender(), act)).unwrap();
        assert!(bytes.len() <= max_bytes::<ActionRequest>());

        let query = KnowledgeQuery {
            instruction: wide(MAX_INSTRUCTION_CHARS),
            app: Some(wide(MAX_NAME_CHARS)),
            limit: 5,
        };
        assert!(query.check_fields().is_ok());
        let bytes = codec::encode(&Envelope::new(sender(), query)).unwrap();
        assert!(bytes.len() <= max_bytes::<KnowledgeQuery>());

        let task = TaskRequest {
            task_id: TaskId::new("t".repeat(128)).unwrap(),
            instruction: wide(MAX_INSTRUCTION_CHARS),
            device: DeviceSerial::new("emulator-5554").unwrap(),
            options: TaskOptions::default(),
        };
        let bytes = codec::encode(&Envelope::new(sender(), task)).unwrap();
        assert!(bytes.len() <= max_bytes::<TaskRequest>());
    }

    #[test]
    fn field_limits_say_the_limit() {
        let at = KnowledgeQuery {
            instruction: "é".repeat(MAX_INSTRUCTION_CHARS),
            app: None,
            limit: 5,
        };
        assert!(at.check_fields().is_ok(), "the limit counts characters");
        let over = KnowledgeQuery {
            instruction: "a".repeat(MAX_INSTRUCTION_CHARS + 1),
            ..at
        };
        assert_eq!(
            over.check_fields().unwrap_err().to_string(),
            format!(
                "a KnowledgeQuery's instruction may be at most {MAX_INSTRUCTION_CHARS} \
                 characters; got {}; shorten the instruction",
                MAX_INSTRUCTION_CHARS + 1
            )
        );

        let typed = ActionRequest {
            action_id: ActionId::new("task.s1").unwrap(),
            action: Action::Type {
                text: "a".repeat(MAX_TYPE_TEXT_CHARS + 1),
            },
            settle: SettleOptions::default(),
            then_encode: None,
        };
        let err = typed.check_fields().unwrap_err().to_string();
        assert!(
            err.starts_with("an ActionRequest's type text may be at most 16384 characters"),
            "{err}"
        );

        let mut task = TaskRequest {
            task_id: TaskId::new("t1").unwrap(),
            instruction: "Create a note".into(),
            device: DeviceSerial::new("emulator-5554").unwrap(),
            options: TaskOptions::default(),
        };
        assert!(task.check_fields().is_ok());
        task.options.max_steps = MAX_HISTORY_STEPS as u32 + 1;
        assert!(task
            .check_fields()
            .unwrap_err()
            .to_string()
            .contains("max_steps"));

        let trajectory = TrajectoryReflectionRequest {
            task_id: TaskId::new("t1").unwrap(),
            step: 5,
            instruction: "Create a note".into(),
            trigger: TrajectoryTrigger::Periodic { every: 5 },
            recent: Vec::new(),
            progress: None,
            frames: vec![
                FrameRef {
                    device: DeviceSerial::new("emulator-5554").unwrap(),
                    frame_id: FrameId::new("f1").unwrap(),
                };
                MAX_FRAME_REFS + 1
            ],
        };
        let err = trajectory.check_fields().unwrap_err().to_string();
        assert!(err.contains("frames may be at most 16 frames"), "{err}");
    }
}
