//! The secure profile end to end: `mobileuse secure init`, `mobileuse up --secure` (a TLS
//! router with client certificates, passwords and the access-control list, every role with
//! its own identity), the Groceries task run by the `admin` identity on the simulated phone,
//! watched by the `monitor` identity, while other identities try what they must not.

use std::path::{Path, PathBuf};
use std::time::Duration;

use mobileuse_e2e::{
    bin, free_port, isolated_env, test_adb_port, wait_for_device, within, AdbServer, Proc, TempDir,
};
use mobileuse_protocol::{
    Action, ActionOutcome, ActionRequest, Bus, DeviceSerial, InstanceId, Role, StepExecution,
    StepRecord, TaskCounters, TaskEvent, TaskEventKind, TaskOutcome, TaskResult,
};
use mobileuse_runtime::BusArgs;
use mobileuse_test_support::{Script, ScriptedModel};

const INSTRUCTION: &str = "Create a note titled Groceries with milk and eggs";

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mobileuse-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn identity(dir: &Path, name: &str) -> PathBuf {
    dir.join("identities").join(name)
}

async fn open_as(dir: &Path, name: &str, role: Role) -> Bus {
    let config = BusArgs {
        identity: Some(identity(dir, name)),
        ..BusArgs::default()
    }
    .resolve(None)
    .unwrap_or_else(|e| panic!("identity {name}: {e}"));
    within(
        20,
        "a secure client",
        Bus::open_within(
            &config,
            role,
            InstanceId::random(),
            Some(Duration::from_secs(10)),
        ),
    )
    .await
    .unwrap_or_else(|e| panic!("{name} opens: {e}"))
}

async fn phone_state(adb: &AdbServer, serial: &str) -> serde_json::Value {
    let text = adb.shell(serial, "simctl state").await;
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("simctl state ({e}): {text}"))
}

/// `mobileuse secure init DIR --port PORT`, which must succeed.
fn secure_init(dir: &Path, port: u16) -> std::process::Output {
    let home = TempDir::new("secure-init");
    let init = std::process::Command::new(bin("mobileuse"))
        .env_clear()
        .envs(isolated_env(home.path(), test_adb_port()))
        .args(["secure", "init"])
        .arg(dir)
        .args(["--port", &port.to_string()])
        .output()
        .expect("mobileuse secure init runs");
    assert!(init.status.success(), "secure init: {init:?}");
    init
}

fn forged_result() -> TaskResult {
    TaskResult {
        outcome: TaskOutcome::Failure,
        answer: None,
        steps: 1,
        reason: "forged".into(),
        counters: TaskCounters::default(),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_groceries_task_runs_under_the_secure_profile_and_nobody_else_drives_the_phone() {
    let dir = temp_dir("secure");
    let port = free_port();
    let init = secure_init(&dir, port);
    let printed = String::from_utf8_lossy(&init.stdout);
    assert!(!printed.contains("PRIVATE KEY"), "keys are never printed");

    let adb = AdbServer::start().await;
    let serial = format!("127.0.0.1:{}", free_port());
    let mut phone = Proc::spawn("simphone", &["--listen", &serial]);
    phone.wait_for_line("listening", 20).await;
    let script_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/examples/groceries-script.json");
    let script: Script =
        serde_json::from_str(&std::fs::read_to_string(&script_path).unwrap()).unwrap();
    let model = ScriptedModel::start(script).await.unwrap();
    let work = temp_dir("secure-work");
    std::fs::create_dir_all(&work).unwrap();
    let journal = work.join("journal");
    let knowledge = work.join("knowledge.sqlite");
    let model_url = model.base_url();
    let adb_address = adb.address();
    let mut up = Proc::spawn_with_env(
        "mobileuse",
        &[
            "up",
            "--secure",
            dir.to_str().unwrap(),
            "--console-listen",
            "127.0.0.1:0",
        ],
        &[
            ("MOBILEUSE_MODEL_URL", &model_url),
            ("MOBILEUSE_MODEL", "scripted"),
            ("MOBILEUSE_ADB_SERVER", &adb_address),
            ("MOBILEUSE_ADB_CONNECT", &serial),
            ("MOBILEUSE_JOURNAL_DIR", journal.to_str().unwrap()),
            ("MOBILEUSE_KNOWLEDGE_DB", knowledge.to_str().unwrap()),
        ],
    );
    let console = up.wait_for_line("console on http://", 120).await;
    up.wait_for_line("every role joined the bus", 120).await;
    // The console, on its own `console` identity, sees the phone through the ACL.
    let console = mobileuse_e2e::console_url(&console);
    within(30, "the console lists the phone", async {
        loop {
            let devices: serde_json::Value = reqwest::get(format!("{console}api/devices"))
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if devices
                .as_array()
                .is_some_and(|d| d.iter().any(|d| d["serial"] == serial.as_str()))
            {
                return;
            }
            tokio::time::sleep(std::time::Duration::from_millis(300)).await;
        }
    })
    .await;

    // A monitor identity watches the whole run.
    let mut monitor = Proc::spawn(
        "mobileuse",
        &[
            "--identity",
            identity(&dir, "monitor").to_str().unwrap(),
            "monitor",
            "--json",
            "mobileuse/task/**",
        ],
    );
    monitor.wait_for_line("watching", 30).await;

    let admin = open_as(&dir, "admin", Role::Cli).await;
    let events = admin
        .subscribe::<TaskEvent>(&admin.keys().all_task_events())
        .await
        .unwrap();
    let steps = admin
        .subscribe::<StepRecord>(&format!("{}/task/*/step/*", admin.keys().root()))
        .await
        .unwrap();
    let monitor_bus = open_as(&dir, "monitor", Role::Operator).await;
    let reflector = open_as(&dir, "action-reflector", Role::Operator).await;

    // The phone is served: wait until the bridge answers for it (admin may query info).
    wait_for_device(&admin, &serial).await;
    let device = DeviceSerial::new(serial.clone()).unwrap();

    let mut run = Proc::spawn(
        "mobileuse",
        &[
            "--identity",
            identity(&dir, "admin").to_str().unwrap(),
            "run",
            "--device",
            &serial,
            "--max-steps",
            "20",
            INSTRUCTION,
        ],
    );

    // As soon as the task is accepted, the monitor and a reflector forge its end and a step.
    let task_id = within(60, "the task is accepted", async {
        loop {
            let (_, event) = events.recv().await.expect("events");
            let event = event.expect("decodes");
            if matches!(event.body.event, TaskEventKind::Accepted { .. }) {
                return event.body.task_id;
            }
        }
    })
    .await;
    let keys = admin.keys().clone();
    for forger in [&monitor_bus, &reflector] {
        forger
            .publish(
                &keys.task_event(&task_id),
                TaskEvent {
                    task_id: task_id.clone(),
                    event: TaskEventKind::Finished {
                        result: forged_result(),
                    },
                },
            )
            .await
            .unwrap();
        forger
            .publish(
                &keys.step(&task_id, 50),
                StepRecord {
                    task_id: task_id.clone(),
                    step: 50,
                    thought: "forged".into(),
                    description: "forged".into(),
                    action: Action::ClearText,
                    action_id: mobileuse_protocol::ActionId::random(),
                    confidence: None,
                    frame_before: mobileuse_protocol::FrameId::random(),
                    frame_after: None,
                    execution: StepExecution::Internal,
                    knowledge_used: vec![],
                    usage: Default::default(),
                },
            )
            .await
            .unwrap();
    }

    let status = within(180, "the task", run.child.wait()).await.unwrap();
    assert!(
        status.success(),
        "mobileuse run exits 0: the real result, not the forged one"
    );

    let state = phone_state(&adb, &serial).await;
    let notes: Vec<&serde_json::Value> = state["notes"]
        .as_array()
        .expect("notes")
        .iter()
        .filter(|n| n["title"] == "Groceries")
        .collect();
    assert_eq!(notes.len(), 1, "one Groceries note: {state}");
    assert_eq!(notes[0]["body"], "milk and eggs");

    // What admin saw: the real steps, never a forged one or a forged end.
    let mut seen_steps = Vec::new();
    while let Ok(Some((_, Ok(step)))) =
        tokio::time::timeout(Duration::from_millis(200), steps.recv()).await
    {
        seen_steps.push(step.body.step);
    }
    assert!(
        seen_steps.len() >= 9,
        "the real steps arrived: {seen_steps:?}"
    );
    assert!(
        !seen_steps.contains(&50),
        "a forged step arrived: {seen_steps:?}"
    );
    while let Ok(Some((_, Ok(event)))) =
        tokio::time::timeout(Duration::from_millis(200), events.recv()).await
    {
        if let TaskEventKind::Finished { result } = event.body.event {
            assert_ne!(result.reason, "forged", "a forged end arrived");
        }
    }

    // The monitor decoded the whole task: steps and reflections, nothing forged.
    let mut lines = Vec::new();
    while let Ok(Some(line)) =
        tokio::time::timeout(Duration::from_millis(500), monitor.lines.recv()).await
    {
        lines.push(line);
    }
    let kinds = |kind: &str| {
        lines
            .iter()
            .filter(|l| l.contains(&format!("\"kind\":\"{kind}\"")))
            .count()
    };
    assert!(kinds("task.step") >= 9, "monitor saw the steps: {lines:?}");
    assert!(kinds("reflect.record") >= 1, "monitor saw reflections");
    assert!(
        !lines.iter().any(|l| l.contains("forged")),
        "nothing forged reached the monitor"
    );

    // Neither the monitor nor a reflector may act; the phone stays as it is.
    let before = phone_state(&adb, &serial).await;
    let home = TempDir::new("monitor-act");
    let act = within(
        30,
        "monitor's act",
        tokio::process::Command::new(bin("mobileuse"))
            .env_clear()
            .envs(isolated_env(home.path(), test_adb_port()))
            .args(["--identity", identity(&dir, "monitor").to_str().unwrap()])
            .args([
                "act",
                "--device",
                &serial,
                r#"{"action":"open","text":"Clock"}"#,
            ])
            .output(),
    )
    .await
    .unwrap();
    assert!(!act.status.success(), "the monitor's act must fail");
    let denied = reflector
        .query::<ActionRequest, ActionOutcome>(
            &keys.act(&device),
            ActionRequest {
                action_id: mobileuse_protocol::ActionId::random(),
                action: Action::Open {
                    text: "Clock".into(),
                },
                settle: Default::default(),
                then_encode: None,
            },
            Duration::from_secs(3),
        )
        .await;
    assert!(denied.is_err(), "a reflector must not act: {denied:?}");
    let after = phone_state(&adb, &serial).await;
    assert_eq!(
        before["foreground"], after["foreground"],
        "the phone did not move"
    );

    let status = up.terminate(15).await;
    assert!(status.code().is_some(), "up stopped");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&work);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn up_names_the_role_whose_identity_the_router_refuses() {
    let dir = temp_dir("secure-refused");
    let port = free_port();
    secure_init(&dir, port);
    // The progressor's password no longer matches the router's dictionary.
    let file = identity(&dir, "progressor").join("identity.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let line = text.lines().find(|l| l.starts_with("password")).unwrap();
    std::fs::write(&file, text.replace(line, "password = \"stale\"")).unwrap();

    let work = temp_dir("secure-refused-work");
    let journal = work.join("journal");
    let knowledge = work.join("knowledge.sqlite");
    std::fs::create_dir_all(&work).unwrap();
    let mut up = Proc::spawn_with_env(
        "mobileuse",
        &[
            "up",
            "--secure",
            dir.to_str().unwrap(),
            "--join-timeout-s",
            "60",
            "--console-listen",
            "127.0.0.1:0",
        ],
        &[
            ("MOBILEUSE_JOURNAL_DIR", journal.to_str().unwrap()),
            ("MOBILEUSE_KNOWLEDGE_DB", knowledge.to_str().unwrap()),
        ],
    );
    let refused = up.wait_for_line("authentication failed", 60).await;
    assert!(refused.contains("progressor"), "{refused}");
    up.wait_for_line("progressor exited", 30).await;
    let status = within(30, "up gives up", up.child.wait()).await.unwrap();
    assert!(!status.success(), "up must not claim the stack is up");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&work);
}
