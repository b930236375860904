//! One representative message of every kind, with fixed envelopes. The golden tests pin
//! their bytes, the Python reader test publishes them, and they document the wire format by
//! example.

use crate::codec::{self, Envelope, SchemaVersion, Sender, TraceContext};
use crate::ids::{ActionId, DeviceSerial, FrameId, InstanceId, KnowledgeId, TaskId};
use crate::keys::Keys;
use crate::messages::*;
use crate::role::Role;

/// One encoded sample: its kind, the key it would be published on, and its bytes.
#[derive(Debug, Clone)]
pub struct Sample {
    pub kind: &'static str,
    pub key: String,
    pub bytes: Vec<u8>,
}

fn envelope<T: Message>(role: Role, body: T) -> Vec<u8> {
    codec::encode(&Envelope {
        schema: SchemaVersion::CURRENT,
        kind: T::KIND.to_owned(),
        sender: Sender {
            role,
            instance: InstanceId::new("golden-1").expect("valid"),
        },
        sent_at_ms: 1_765_000_000_000,
        trace: TraceContext {
            traceparent: Some("00-4bf92f3577b34da6a3ce929d0e0e4736-00f067aa0ba902b7-01".into()),
        },
        body,
    })
    .expect("samples encode")
}

fn sample<T: Message>(key: String, role: Role, body: T) -> Sample {
    Sample {
        kind: T::KIND,
        key,
        bytes: envelope(role, body),
    }
}

/// Every message kind once.
pub fn all() -> Vec<Sample> {
    let k = Keys::default();
    let task = TaskId::new("task-golden").expect("valid");
    let device = DeviceSerial::new("127.0.0.1:6520").expect("valid");
    let frame = FrameId::new("frame-7").expect("valid");
    let frame2 = FrameId::new("frame-8").expect("valid");
    let operator = InstanceId::new("operator-1").expect("valid");
    let action = Action::Click {
        coordinate: Point { x: 540, y: 1200 },
    };
    let meta = FrameMeta {
        frame_id: frame2.clone(),
        device: device.clone(),
        format: ImageFormat::Png,
        width: 1080,
        height: 2400,
        captured_at_ms: 1_765_000_000_100,
        capture_method: "screencap-raw".into(),
        content_hash: Some(0x9e37_79b9_7f4a_7c15),
    };
    let reflection = ActionReflection {
        verdict: ActionVerdict::NoChange,
        error: Some("the tap landed on a banner that ignores taps".into()),
        changed: vec![Rect {
            x: 0,
            y: 300,
            width: 1080,
            height: 200,
        }],
    };
    let summary = StepSummary {
        step: 3,
        action: action.clone(),
        description: "Tap the Save button".into(),
        thought: "The note is typed; save it.".into(),
        action_reflection: Some(reflection.clone()),
        frame_after: Some(frame2.clone()),
    };
    let usage = ModelUsage {
        model: "qwen2.5-vl-72b".into(),
        prompt_tokens: 1500,
        completion_tokens: 80,
    };
    let item = KnowledgeItem {
        knowledge_id: KnowledgeId::new("kn-1").expect("valid"),
        app: "Notes".into(),
        text: "Long-press a note to delete it.".into(),
        source_run: Some("explore-1".into()),
        created_at_ms: 1_765_000_000_000,
    };
    let counters = TaskCounters {
        operator_calls: 5,
        action_reflections: 2,
        action_reflections_skipped: 3,
        trajectory_reflections: 1,
        trajectory_reflections_skipped: 4,
        global_reflections: 1,
        progress_updates: 5,
        parse_retries: 1,
        prompt_tokens: 7500,
        completion_tokens: 400,
        model_calls: 9,
    };
    let result = TaskResult {
        outcome: TaskOutcome::Success,
        answer: None,
        steps: 5,
        reason: "global reflector: done".into(),
        counters,
    };
    let request = TaskRequest {
        task_id: task.clone(),
        instruction: "Create a note called Groceries with milk and eggs".into(),
        device: device.clone(),
        options: TaskOptions::default(),
    };
    let call = ModelCall {
        model: "qwen2.5-vl-72b".into(),
        prompt: "[user]\nSummarize the progress.\n[image]".into(),
        reply: "Progress: Opened Notes.".into(),
        latency_ms: 850,
        prompt_tokens: 1500,
        completion_tokens: 80,
        retries: 1,
    };
    let outcome = StepOutcomeRecord {
        task_id: task.clone(),
        step: 3,
        device: device.clone(),
        action_id: ActionId::new("task-golden.s3.0123456789abcdef0123456789abcdef").expect("valid"),
        model_action: r#"{"action":"click","coordinate":[540,1200]}"#.into(),
        frame_before: FrameMeta {
            frame_id: frame.clone(),
            ..meta.clone()
        },
        frame_after: meta.clone(),
        execution: StepExecution::Executed,
        duplicate: false,
        timings: StepTimings {
            model_ms: 1200,
            act_ms: 640,
            execute_ms: 120,
            settle_ms: 450,
            settle_wait_ms: 105,
            image_ms: 9,
            image_bytes: 91_204,
            journal_ms: 1,
        },
    };
    vec![
        sample(
            k.service(Role::Operator, &operator),
            Role::Cli,
            request.clone(),
        ),
        sample(
            k.service(Role::Operator, &operator),
            Role::Operator,
            TaskAccepted {
                task_id: task.clone(),
                operator: operator.clone(),
                resumed: false,
            },
        ),
        sample(
            k.task_event(&task),
            Role::Operator,
            TaskEvent {
                task_id: task.clone(),
                event: TaskEventKind::Finished {
                    result: result.clone(),
                },
            },
        ),
        sample(
            k.lease(&device),
            Role::Operator,
            LeaseRequest {
                holder: task.to_string(),
                release: false,
            },
        ),
        sample(
            k.lease(&device),
            Role::DeviceBridge,
            LeaseReply {
                holder: Some(task.to_string()),
            },
        ),
        sample(
            k.operator_status(&operator),
            Role::Cli,
            TaskStatusRequest {
                task_id: task.clone(),
            },
        ),
        sample(
            k.operator_status(&operator),
            Role::Operator,
            TaskStatusReply {
                task_id: task.clone(),
                status: TaskStatus::Finished { result },
            },
        ),
        sample(
            k.operator_cancel(&operator),
            Role::Cli,
            TaskCancelRequest {
                task_id: task.clone(),
            },
        ),
        sample(
            k.operator_cancel(&operator),
            Role::Operator,
            TaskCancelReply {
                task_id: task.clone(),
                cancelling: true,
            },
        ),
        sample(
            k.step(&task, 3),
            Role::Operator,
            StepRecord {
                task_id: task.clone(),
                step: 3,
                thought: "The note is typed; save it.".into(),
                description: "Tap the Save button".into(),
                action: action.clone(),
                action_id: ActionId::new("task-golden.s3").expect("valid"),
                confidence: Some(-0.0123),
                frame_before: frame.clone(),
                frame_after: Some(frame2.clone()),
                execution: StepExecution::Executed,
                knowledge_used: vec![item.knowledge_id.clone()],
                usage: usage.clone(),
            },
        ),
        sample(
            k.act(&device),
            Role::Operator,
            ActionRequest {
                action_id: ActionId::new("task-golden.s4").expect("valid"),
                action: Action::Type {
                    text: "milk & eggs".into(),
                },
                settle: SettleOptions::default(),
                then_encode: Some(FrameRequest::jpeg(80)),
            },
        ),
        sample(
            k.act(&device),
            Role::DeviceBridge,
            ActionOutcome {
                action_id: ActionId::new("task-golden.s4").expect("valid"),
                status: ActionStatus::Executed,
                frame_after: Some(meta.clone()),
                duplicate: false,
                execute_ms: 120,
                settle_ms: 310,
                settle: Some(SettleReport {
                    stable: true,
                    wait_ms: 75,
                    captures: 3,
                }),
            },
        ),
        sample(
            k.capture(&device),
            Role::Operator,
            CaptureRequest {
                settle: Some(SettleOptions::default()),
            },
        ),
        sample(k.capture(&device), Role::DeviceBridge, meta.clone()),
        sample(
            k.frame(&device, &frame2),
            Role::ActionReflector,
            FrameRequest::jpeg(85).max_side(Some(1280)),
        ),
        sample(
            k.frame(&device, &frame2),
            Role::DeviceBridge,
            Frame {
                meta: meta.clone(),
                bytes: vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a],
            },
        ),
        sample(
            k.device_info(&device),
            Role::DeviceBridge,
            DeviceInfo {
                serial: device.clone(),
                state: DeviceState::Online,
                model: "SimPhone".into(),
                android_version: "14".into(),
                sdk: 34,
                screen: Size {
                    width: 1080,
                    height: 2400,
                },
                density: 420,
                capture_method: "screencap-raw".into(),
                apps: vec![AppInfo {
                    package: "com.android.deskclock".into(),
                    label: Some("Clock".into()),
                    launch_activity: Some("com.android.deskclock.DeskClock".into()),
                }],
                bridge: InstanceId::new("device-bridge-1").expect("valid"),
                clock: None,
                foreground: None,
            },
        ),
        sample(
            k.service(
                Role::ActionReflector,
                &InstanceId::new("ar-1").expect("valid"),
            ),
            Role::Operator,
            ActionReflectionRequest {
                task_id: task.clone(),
                step: 3,
                instruction: "Create a note called Groceries".into(),
                action: action.clone(),
                description: "Tap the Save button".into(),
                thought: "Save it.".into(),
                before: FrameRef {
                    device: device.clone(),
                    frame_id: frame.clone(),
                },
                after: FrameRef {
                    device: device.clone(),
                    frame_id: frame2.clone(),
                },
            },
        ),
        sample(
            k.service(
                Role::TrajectoryReflector,
                &InstanceId::new("tr-1").expect("valid"),
            ),
            Role::Operator,
            TrajectoryReflectionRequest {
                task_id: task.clone(),
                step: 6,
                instruction: "Turn on Wi-Fi".into(),
                trigger: TrajectoryTrigger::RepeatedAction { count: 3 },
                recent: vec![summary.clone()],
                progress: Some("Opened Settings.".into()),
                frames: vec![FrameRef {
                    device: device.clone(),
                    frame_id: frame2.clone(),
                }],
            },
        ),
        sample(
            k.service(
                Role::GlobalReflector,
                &InstanceId::new("gr-1").expect("valid"),
            ),
            Role::Operator,
            GlobalReflectionRequest {
                task_id: task.clone(),
                step: 9,
                instruction: "Create a note called Groceries".into(),
                history: vec![summary.clone()],
                progress: Some("Note created and saved.".into()),
                frames: vec![FrameRef {
                    device: device.clone(),
                    frame_id: frame2.clone(),
                }],
            },
        ),
        sample(
            k.reflection(&task, 3, ReflectionLevel::Action),
            Role::Operator,
            ReflectionRecord {
                task_id: task.clone(),
                step: 3,
                level: ReflectionLevel::Action,
                outcome: ReflectionOutcome::Action(reflection.clone()),
                usage: Some(usage.clone()),
                call: None,
                prepare_ms: 14,
            },
        ),
        sample(
            k.service(Role::Progressor, &InstanceId::new("pg-1").expect("valid")),
            Role::Operator,
            ProgressRequest {
                task_id: task.clone(),
                step: 3,
                instruction: "Create a note called Groceries".into(),
                previous: Some("Opened Notes.".into()),
                history: vec![],
                current: summary,
                reflections: vec![],
            },
        ),
        sample(
            k.progress(&task, 3),
            Role::Operator,
            ProgressRecord {
                task_id: task.clone(),
                step: 3,
                progress: Some("Opened Notes and created a note titled Groceries.".into()),
                skipped: None,
                usage: Some(usage.clone()),
                call: Some(call.clone()),
            },
        ),
        sample(
            k.model_call(&task, 4),
            Role::Operator,
            ModelCallRecord {
                task_id: task.clone(),
                seq: 4,
                step: 3,
                role: Role::Progressor,
                call: call.clone(),
            },
        ),
        sample(k.step_outcome(&task, 3), Role::Operator, outcome.clone()),
        sample(
            k.operator_log(&operator),
            Role::Recorder,
            TaskLogRequest {
                task_id: Some(task.clone()),
            },
        ),
        sample(
            k.operator_log(&operator),
            Role::Operator,
            TaskLogReply {
                tasks: vec![TaskLog {
                    request: request.clone(),
                    items: vec![
                        RunItem::Outcome(outcome),
                        RunItem::Call(ModelCallRecord {
                            task_id: task.clone(),
                            seq: 4,
                            step: 3,
                            role: Role::Progressor,
                            call,
                        }),
                    ],
                }],
            },
        ),
        sample(
            k.knowledge_query(),
            Role::Operator,
            KnowledgeQuery {
                instruction: "Delete the note Groceries".into(),
                app: Some("Notes".into()),
                limit: 5,
            },
        ),
        sample(
            k.knowledge_query(),
            Role::Knowledge,
            KnowledgeReply {
                items: vec![ScoredKnowledge {
                    item: item.clone(),
                    score: 2.5,
                }],
            },
        ),
        sample(
            k.service(Role::Explorer, &InstanceId::new("ex-1").expect("valid")),
            Role::Cli,
            ExploreRequest {
                run_id: TaskId::new("explore-1").expect("valid"),
                device: device.clone(),
                app: "Notes".into(),
                max_steps: 20,
                max_duration_ms: 600_000,
            },
        ),
        sample(
            k.service(Role::Explorer, &InstanceId::new("ex-1").expect("valid")),
            Role::Explorer,
            ExploreReport {
                run_id: TaskId::new("explore-1").expect("valid"),
                steps: 20,
                learned: vec![item],
                stopped_because: "step budget".into(),
            },
        ),
        sample(
            k.service(Role::Operator, &operator),
            Role::Operator,
            ServiceError::new(
                ErrorCode::Unavailable,
                "device 127.0.0.1:6520 is not served by any bridge",
            ),
        ),
        sample(
            k.alive(Role::Test, &InstanceId::new("golden-1").expect("valid")),
            Role::Test,
            Heartbeat {
                seq: 1,
                note: "hello".into(),
            },
        ),
    ]
}
