//! Every sample decodes as its own type and re-encodes to the same bytes.

use mobileuse_protocol::*;

fn round_trip<T: Message + PartialEq + std::fmt::Debug>(bytes: &[u8]) {
    let env = decode::<T>(bytes).unwrap();
    assert_eq!(
        encode(&env).unwrap(),
        bytes,
        "{} re-encodes identically",
        T::KIND
    );
}

#[test]
fn samples_round_trip_typed() {
    for s in samples::all() {
        match s.kind {
            "task.request" => round_trip::<TaskRequest>(&s.bytes),
            "task.accepted" => round_trip::<TaskAccepted>(&s.bytes),
            "task.event" => round_trip::<TaskEvent>(&s.bytes),
            "task.status.request" => round_trip::<TaskStatusRequest>(&s.bytes),
            "task.status.reply" => round_trip::<TaskStatusReply>(&s.bytes),
            "task.cancel.request" => round_trip::<TaskCancelRequest>(&s.bytes),
            "task.cancel.reply" => round_trip::<TaskCancelReply>(&s.bytes),
            "task.step" => round_trip::<StepRecord>(&s.bytes),
            "task.step.outcome" => round_trip::<StepOutcomeRecord>(&s.bytes),
            "task.model_call" => round_trip::<ModelCallRecord>(&s.bytes),
            "task.log.request" => round_trip::<TaskLogRequest>(&s.bytes),
            "task.log.reply" => round_trip::<TaskLogReply>(&s.bytes),
            "device.act.request" => round_trip::<ActionRequest>(&s.bytes),
            "device.act.outcome" => round_trip::<ActionOutcome>(&s.bytes),
            "device.capture.request" => round_trip::<CaptureRequest>(&s.bytes),
            "device.frame.meta" => round_trip::<FrameMeta>(&s.bytes),
            "device.frame.request" => round_trip::<FrameRequest>(&s.bytes),
            "device.frame" => round_trip::<Frame>(&s.bytes),
            "device.info" => round_trip::<DeviceInfo>(&s.bytes),
            "device.lease.request" => round_trip::<LeaseRequest>(&s.bytes),
            "device.lease.reply" => round_trip::<LeaseReply>(&s.bytes),
            "reflect.action.request" => round_trip::<ActionReflectionRequest>(&s.bytes),
            "reflect.trajectory.request" => round_trip::<TrajectoryReflectionRequest>(&s.bytes),
            "reflect.global.request" => round_trip::<GlobalReflectionRequest>(&s.bytes),
            "reflect.record" => round_trip::<ReflectionRecord>(&s.bytes),
            "progress.request" => round_trip::<ProgressRequest>(&s.bytes),
            "progress.record" => round_trip::<ProgressRecord>(&s.bytes),
            "knowledge.query" => round_trip::<KnowledgeQuery>(&s.bytes),
            "knowledge.reply" => round_trip::<KnowledgeReply>(&s.bytes),
            "explore.request" => round_trip::<ExploreRequest>(&s.bytes),
            "explore.report" => round_trip::<ExploreReport>(&s.bytes),
            "service.error" => round_trip::<ServiceError>(&s.bytes),
            "heartbeat" => round_trip::<Heartbeat>(&s.bytes),
            other => panic!("no typed round trip for {other}"),
        }
    }
}

#[test]
fn every_action_round_trips() {
    let p = Point { x: 1, y: 2 };
    let actions = vec![
        Action::Key {
            text: "volume_up".into(),
        },
        Action::Click { coordinate: p },
        Action::LongPress {
            coordinate: p,
            time_ms: 800,
        },
        Action::Swipe {
            coordinate: p,
            coordinate2: Point { x: 3, y: 900 },
        },
        Action::Type {
            text: "牛奶 & \"eggs\"".into(),
        },
        Action::ClearText,
        Action::SystemButton {
            button: SystemButton::Back,
        },
        Action::Open {
            text: "Clock".into(),
        },
        Action::Wait { time_ms: 1000 },
        Action::TakeNote {
            text: "price 3.50".into(),
        },
        Action::Answer { text: "42".into() },
        Action::Terminate {
            status: TerminateStatus::Success,
        },
    ];
    assert_eq!(actions.len(), 12, "the paper's twelve actions");
    let sender = Sender {
        role: Role::Operator,
        instance: InstanceId::new("op").unwrap(),
    };
    for action in actions {
        let record = ActionRequest {
            action_id: ActionId::random(),
            action: action.clone(),
            settle: SettleOptions::default(),
            then_encode: None,
        };
        let bytes = encode(&Envelope::new(sender.clone(), record)).unwrap();
        let back = decode::<ActionRequest>(&bytes).unwrap();
        assert_eq!(back.body.action, action);
        let dynamic = decode_dynamic(&bytes).unwrap();
        assert_eq!(dynamic.body["action"]["action"], action.name());
    }
}
