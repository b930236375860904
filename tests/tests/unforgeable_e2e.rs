//! Forgery on an open bus (no TLS, no ACL), with the Groceries task running end to end: an
//! attacker that guesses or replays action ids cannot pre-empt or repeat the operator's
//! actions, and a fake `Finished` event does not end `mobileuse run`.
//!
//! These hold by design, not by access control: action ids carry a fresh random nonce each,
//! the bridge binds an id to the sender that used it first, `run` takes the result only
//! from the operator that accepted the task, confirmed by asking that operator, and a record
//! or reply on a key that one role writes is dropped when it claims another role.

use std::time::Duration;

use mobileuse_e2e::groceries::{groceries_notes, note_steps, run_task};
use mobileuse_e2e::{spawn_operator, within, PhoneRig, Proc, Router};
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionRequest, ActionStatus, Bus, DeviceInfo, DeviceSerial,
    Envelope, ErrorCode, Heartbeat, QueryError, Role, ServiceError, SettleOptions, StepExecution,
    StepRecord, TaskCounters, TaskEvent, TaskEventKind, TaskId, TaskOutcome, TaskResult,
};
use mobileuse_test_support::{Script, ScriptedModel};

fn journal_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("mobileuse-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The Groceries task has 9 steps (0..=8); all but the last (terminate) run on the phone.
const STEPS: u32 = 9;

/// Waits for the operator's `Accepted` event and returns the task id it names.
async fn accepted_task(events: &mobileuse_protocol::Subscription<TaskEvent>) -> TaskId {
    within(60, "the task is accepted", async {
        loop {
            let (_, event) = events.recv().await.expect("events");
            let Ok(event) = event else { continue };
            if matches!(event.body.event, TaskEventKind::Accepted { .. }) {
                return event.body.task_id;
            }
        }
    })
    .await
}

/// Sends `action` with `action_id` to the phone's bridge as `bus`'s sender.
async fn act_as(
    bus: &Bus,
    device: &DeviceSerial,
    action_id: ActionId,
    action: Action,
) -> Result<ActionOutcome, QueryError> {
    bus.query::<ActionRequest, ActionOutcome>(
        &bus.keys().act(device),
        ActionRequest {
            action_id,
            action,
            settle: SettleOptions {
                max_ms: 600,
                interval_ms: 60,
            },
            then_encode: None,
        },
        Duration::from_secs(60),
    )
    .await
    .map(|env| env.body)
}

fn harmless() -> Action {
    Action::Wait { time_ms: 10 }
}

/// What the attacker saw and got.
#[derive(Default)]
struct Attack {
    /// Guessed ids, each answered as a new action (executed, not a duplicate): none of them
    /// was an id of the operator.
    guesses: Vec<(ActionId, ActionOutcome)>,
    /// Real ids replayed with their real action from the attacker's own sender.
    refused: Vec<(ActionId, QueryError)>,
    /// The step records published by the operator.
    records: Vec<StepRecord>,
    /// A real id replayed by a client claiming the operator's own role and instance.
    impersonated: Option<ActionOutcome>,
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn guessed_and_replayed_action_ids_neither_pre_empt_nor_repeat_the_operators_actions() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let model = ScriptedModel::start(Script::for_role("operator", note_steps()))
        .await
        .unwrap();
    let journal = journal_dir("squat");
    let _operator = spawn_operator(&router, &model.base_url(), &journal);
    router.wait_for_role(Role::Operator).await;

    // Any client of the open bus, with its own instance (and any role it likes).
    let attacker = router.client(Role::Cli, "attacker").await;
    let impostor = router.client(Role::Operator, "operator-e2e").await;
    let device = DeviceSerial::new(rig.serial.clone()).unwrap();
    let events = attacker
        .subscribe::<TaskEvent>(&attacker.keys().all_task_events())
        .await
        .unwrap();
    // Every message, to pick the step records out of: subscribed before the task starts.
    let records = attacker
        .subscribe::<StepRecord>(&attacker.keys().everything())
        .await
        .unwrap();

    let attack = {
        let device = device.clone();
        tokio::spawn(async move {
            let mut attack = Attack::default();
            let task = accepted_task(&events).await;
            // Every id of the old `{task}.s{n}` scheme, before the operator gets there.
            for n in 0..=STEPS {
                let id = ActionId::new(format!("{task}.s{n}")).unwrap();
                let outcome = act_as(&attacker, &device, id.clone(), harmless())
                    .await
                    .expect("a guessed id is just a new action");
                attack.guesses.push((id, outcome));
            }
            while attack.records.len() < STEPS as usize {
                let (_, record) = records.recv().await.expect("records");
                let Ok(record) = record else { continue };
                let record = record.body;
                if record.action.runs_on_device() {
                    // The real id again, with the real action: refused.
                    let replay = act_as(
                        &attacker,
                        &device,
                        record.action_id.clone(),
                        record.action.clone(),
                    )
                    .await;
                    match replay {
                        Err(e) => attack.refused.push((record.action_id.clone(), e)),
                        Ok(outcome) => panic!(
                            "a replay of {} from another sender was answered: {outcome:?}",
                            record.action_id
                        ),
                    }
                    // The next steps' ids, were the nonce one per task: new actions.
                    let (prefix, nonce) = record.action_id.as_str().rsplit_once('.').unwrap();
                    let (task_part, _) = prefix.rsplit_once(".s").unwrap();
                    for ahead in 1..=2 {
                        let id =
                            ActionId::new(format!("{task_part}.s{}.{nonce}", record.step + ahead))
                                .unwrap();
                        let outcome = act_as(&attacker, &device, id.clone(), harmless())
                            .await
                            .expect("a guessed id is just a new action");
                        attack.guesses.push((id, outcome));
                    }
                    if matches!(&record.action, Action::Type { text } if text == "Groceries") {
                        let outcome = act_as(
                            &impostor,
                            &device,
                            record.action_id.clone(),
                            record.action.clone(),
                        )
                        .await
                        .expect("the first outcome again");
                        attack.impersonated = Some(outcome);
                    }
                }
                attack.records.push(record);
            }
            attack
        })
    };

    let mut run = run_task(&router, &rig.serial);
    let status = within(300, "the task", run.child.wait()).await.unwrap();
    assert!(status.success(), "mobileuse run exits 0 on success");
    let attack = within(120, "the attacker", attack).await.unwrap();

    // The note is on the phone as the task meant it: no step was pre-empted or repeated.
    let notes = groceries_notes(&rig.state().await);
    assert_eq!(notes.len(), 1, "exactly one Groceries note: {notes:?}");
    assert_eq!(notes[0]["title"], "Groceries", "the title typed once");
    assert_eq!(notes[0]["body"], "milk and eggs");

    // (a) No guess was an operator's id: each ran as a new action of its own.
    assert!(attack.guesses.len() >= STEPS as usize + 2 * 8);
    for (id, outcome) in &attack.guesses {
        assert_eq!(outcome.status, ActionStatus::Executed, "{id}");
        assert!(!outcome.duplicate, "{id} was already used: a guessable id");
    }
    let guessed: Vec<&ActionId> = attack.guesses.iter().map(|(id, _)| id).collect();
    for record in &attack.records {
        assert!(
            !guessed.contains(&&record.action_id),
            "step {} used a guessed id {}",
            record.step,
            record.action_id
        );
        let (prefix, nonce) = record.action_id.as_str().rsplit_once('.').unwrap();
        assert_eq!(prefix, format!("{}.s{}", record.task_id, record.step));
        assert!(
            nonce.len() == 32 && nonce.chars().all(|c| c.is_ascii_hexdigit()),
            "{}",
            record.action_id
        );
        if record.action.runs_on_device() {
            assert_eq!(
                record.execution,
                StepExecution::Executed,
                "step {} ran",
                record.step
            );
        }
    }

    // (b) Every replay of a real id from another sender was refused, and said why.
    assert_eq!(attack.refused.len(), 8, "one replay per device step");
    for (id, error) in &attack.refused {
        match error {
            QueryError::Service(e) => {
                assert_eq!(e.code, ErrorCode::Forbidden, "{id}: {e}");
                assert!(e.message.contains("first used by another sender"), "{e}");
            }
            other => panic!("{id}: expected a refusal, got {other}"),
        }
    }
    // Claiming the operator's own name on an open bus gets the first outcome back, never a
    // second execution (the title above was typed once).
    let impersonated = attack.impersonated.expect("the Type step was replayed");
    assert!(impersonated.duplicate, "{impersonated:?}");
    let _ = std::fs::remove_dir_all(&journal);
}

/// Publishes a fake `Finished(success)` for `task` on its event key as `bus`'s sender.
async fn fake_finished(bus: &Bus, task: &TaskId) {
    let event = TaskEvent {
        task_id: task.clone(),
        event: TaskEventKind::Finished {
            result: TaskResult {
                outcome: TaskOutcome::Success,
                answer: Some("FAKE answer".into()),
                steps: 1,
                reason: "FAKE: the attacker says it is done".into(),
                counters: TaskCounters::default(),
            },
        },
    };
    bus.publish(&bus.keys().task_event(task), event)
        .await
        .unwrap();
}

/// Every line `proc` printed until its output closed.
async fn all_lines(proc: &mut Proc) -> Vec<String> {
    let mut lines = Vec::new();
    while let Some(line) = within(20, "the output to close", proc.lines.recv()).await {
        lines.push(line);
    }
    lines
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_fake_finished_event_does_not_end_mobileuse_run() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let model = ScriptedModel::start(Script::for_role("operator", note_steps()))
        .await
        .unwrap();
    let journal = journal_dir("spoof");
    let _operator = spawn_operator(&router, &model.base_url(), &journal);
    router.wait_for_role(Role::Operator).await;

    let events = router.task_events("spoof-watcher").await;
    let mut run = run_task(&router, &rig.serial);
    let task = accepted_task(&events).await;

    // Early in the run: as itself, as another operator, and in the accepting operator's
    // own name (which an open bus cannot tell apart from the real one).
    let mut forgers = Vec::new();
    for (role, instance) in [
        (Role::Cli, "attacker"),
        (Role::Operator, "operator-evil"),
        (Role::Operator, "operator-e2e"),
    ] {
        let forger = router.client(role, instance).await;
        fake_finished(&forger, &task).await;
        forgers.push(forger);
    }

    // The real task goes on, and `run` with it.
    within(120, "step 3 starts", async {
        loop {
            let (_, event) = events.recv().await.expect("events");
            let Ok(event) = event else { continue };
            if event.body.task_id == task
                && matches!(event.body.event, TaskEventKind::StepStarted { step: 3 })
            {
                break;
            }
        }
    })
    .await;
    assert!(
        run.child.try_wait().unwrap().is_none(),
        "mobileuse run must not exit on a fake finished event"
    );

    let status = within(300, "the task", run.child.wait()).await.unwrap();
    assert!(status.success(), "the real task succeeds");
    let output = all_lines(&mut run).await.join("\n");
    assert!(
        output.contains("finished: Success after 9 steps"),
        "the real result is printed: {output}"
    );
    assert!(!output.contains("FAKE"), "the fake result is not printed");
    assert!(
        output.contains("only the operator writes it"),
        "the fake from a non-operator is dropped with a warning"
    );
    assert!(
        output.contains("ignored a task event not sent by the operator that accepted the task"),
        "the fake from another operator is ignored with a warning"
    );
    assert!(
        output.contains("ignored a finished event the operator does not confirm"),
        "the fake in the operator's name is ignored with a warning"
    );
    let notes = groceries_notes(&rig.state().await);
    assert_eq!(notes.len(), 1, "the real task made its note: {notes:?}");
    assert_eq!(notes[0]["body"], "milk and eggs");
    let _ = std::fs::remove_dir_all(&journal);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_record_or_reply_from_a_role_that_does_not_write_there_is_dropped() {
    let router = Router::start().await;
    let reader = router.client(Role::Cli, "reader").await;
    let task = TaskId::new("task-roles").unwrap();
    let events = reader
        .subscribe::<TaskEvent>(&reader.keys().task_event(&task))
        .await
        .unwrap();
    let forger = router.client(Role::ActionReflector, "ar-1").await;
    let operator = router.client(Role::Operator, "op-1").await;
    tokio::time::sleep(Duration::from_millis(300)).await; // subscription propagation
    for (bus, step) in [(&forger, 1), (&operator, 2)] {
        let event = TaskEvent {
            task_id: task.clone(),
            event: TaskEventKind::StepStarted { step },
        };
        within(
            10,
            "publish",
            bus.publish(&bus.keys().task_event(&task), event),
        )
        .await
        .unwrap();
    }
    let (_, first) = within(10, "an event", events.recv()).await.unwrap();
    let first = first.unwrap();
    assert_eq!(
        first.sender.role,
        Role::Operator,
        "the reflector's event is dropped"
    );
    assert_eq!(first.body.event, TaskEventKind::StepStarted { step: 2 });

    // A device key answered by something that is not a bridge.
    let device = DeviceSerial::new("emulator-5554").unwrap();
    let _fake = within(
        10,
        "serve",
        forger.serve(
            &forger.keys().device_info(&device),
            |_: Envelope<Heartbeat>| async {
                Err::<DeviceInfo, _>(ServiceError::new(ErrorCode::Unavailable, "not a bridge"))
            },
        ),
    )
    .await
    .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await; // queryable propagation
    let reply = within(
        10,
        "query",
        reader.query::<Heartbeat, DeviceInfo>(
            &reader.keys().device_info(&device),
            Heartbeat {
                seq: 0,
                note: "who is there".into(),
            },
            Duration::from_secs(3),
        ),
    )
    .await;
    match reply {
        Err(QueryError::WrongSender(wrong)) => {
            assert_eq!(wrong.expected, Role::DeviceBridge);
            assert_eq!(wrong.sender.role, Role::ActionReflector);
        }
        other => panic!("a reply from a non-bridge must be dropped: {other:?}"),
    }
}
