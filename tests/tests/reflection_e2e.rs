//! Hierarchical reflection end to end: a Zenoh router, the device bridge, the operator, the
//! three reflectors and the progressor as real processes, the simulated phone behind the real
//! adb server, and the scripted model server answering every role from its `Role:` line.
//! Each test asserts what a user would notice: the phone's state after the task, and what the
//! operator's model was told.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use mobileuse_e2e::script::reply;
use mobileuse_e2e::{finish, within, PhoneRig, Proc, Router};
use mobileuse_protocol::{
    Message, ReflectionLevel, ReflectionOutcome, ReflectionRecord, Role, StepOutcomeRecord,
    WorkerPool,
};
use mobileuse_test_support::{Exhausted, Script, ScriptEntry, ScriptedModel};
use serde_json::json;

const NOTE_TASK: &str = "Create a note titled Groceries with milk and eggs";
const BLUETOOTH_TASK: &str = "Turn on Bluetooth";

fn open_notes() -> ScriptEntry {
    reply(
        "I need the Notes app.",
        "Open the Notes app",
        json!({"action": "open", "text": "Notes"}),
    )
}
fn new_note() -> ScriptEntry {
    reply(
        "The + button makes a new note.",
        "Tap the + button",
        json!({"action": "click", "coordinate": [948, 2136]}),
    )
}
fn tap_title() -> ScriptEntry {
    reply(
        "Focus the title field.",
        "Tap the title field",
        json!({"action": "click", "coordinate": [540, 375]}),
    )
}
fn clear_title() -> ScriptEntry {
    reply(
        "The title still holds the default text; clear it.",
        "Clear the title",
        json!({"action": "clear_text"}),
    )
}
fn type_title() -> ScriptEntry {
    reply(
        "Type the title.",
        "Type Groceries",
        json!({"action": "type", "text": "Groceries"}),
    )
}
fn tap_body() -> ScriptEntry {
    reply(
        "Now the body.",
        "Tap the note body",
        json!({"action": "click", "coordinate": [540, 700]}),
    )
}
fn type_body() -> ScriptEntry {
    reply(
        "Type the body.",
        "Type the items",
        json!({"action": "type", "text": "milk and eggs"}),
    )
}
fn save() -> ScriptEntry {
    reply(
        "Save it.",
        "Tap Save",
        json!({"action": "click", "coordinate": [920, 160]}),
    )
}
fn done() -> ScriptEntry {
    reply(
        "The task is complete.",
        "Finish",
        json!({"action": "terminate", "status": "success"}),
    )
}

/// The whole note task done right: 8 device steps and a terminate.
fn note_steps() -> Vec<ScriptEntry> {
    vec![
        open_notes(),
        new_note(),
        tap_title(),
        clear_title(),
        type_title(),
        tap_body(),
        type_body(),
        save(),
        done(),
    ]
}

fn ok(text: &str) -> ScriptEntry {
    ScriptEntry::reply(text)
}
fn action_ok() -> ScriptEntry {
    ok("Verdict: success\nError: none")
}
fn on_track() -> ScriptEntry {
    ok("Verdict: on_track\nAdvice: none")
}
fn really_done() -> ScriptEntry {
    ok("Verdict: done\nReason: everything asked is on the screen and saved")
}

/// A script whose reflectors and progressor keep answering with their last entry.
fn script(
    operator: Vec<ScriptEntry>,
    action: Vec<ScriptEntry>,
    trajectory: Vec<ScriptEntry>,
    global: Vec<ScriptEntry>,
) -> Script {
    let mut script = Script::for_role("operator", operator)
        .with_role("action_reflector", action)
        .with_role("trajectory_reflector", trajectory)
        .with_role("global_reflector", global)
        .with_role(
            "progressor",
            vec![ok("Progress: The agent is working through the task.")],
        );
    script.when_exhausted = Exhausted::RepeatLast;
    script
}

/// A script whose reflectors all approve: every action checked fine, the trajectory on
/// track, the task really done.
fn approving(operator: Vec<ScriptEntry>) -> Script {
    script(
        operator,
        vec![action_ok()],
        vec![on_track()],
        vec![really_done()],
    )
}

/// Every process of a run but `mobileuse run` itself.
struct Stack {
    router: Router,
    rig: PhoneRig,
    model: ScriptedModel,
    journal: std::path::PathBuf,
    procs: Vec<Proc>,
}

fn model_args<'a>(router: &'a Router, model: &'a str, name: &'a str) -> Vec<&'a str> {
    vec![
        "--connect",
        &router.endpoint,
        "--model-url",
        model,
        "--model",
        name,
    ]
}

impl Stack {
    /// The stack with `action_reflectors` action-reflector instances (named `ar-0`, `ar-1`, ...,
    /// each calling the model `judge-ar-N`, so the recorded requests say who served).
    async fn start(name: &str, script: Script, action_reflectors: usize) -> Stack {
        let router = Router::start().await;
        let rig = PhoneRig::start(&router).await;
        let model = ScriptedModel::start(script).await.unwrap();
        let url = model.base_url();
        let journal = std::env::temp_dir().join(format!(
            "mobileuse-reflection-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&journal);
        let mut procs = Vec::new();
        let mut args = model_args(&router, &url, "qwen2.5-vl-scripted");
        args.extend(["--instance", "operator-0", "--journal-dir"]);
        args.push(journal.to_str().unwrap());
        procs.push(Proc::spawn("mobileuse-operator", &args));
        for i in 0..action_reflectors {
            let (instance, judge) = (format!("ar-{i}"), format!("judge-ar-{i}"));
            let mut args = model_args(&router, &url, &judge);
            args.extend(["--role", "action", "--instance", &instance]);
            procs.push(Proc::spawn("mobileuse-reflector", &args));
        }
        for role in ["trajectory", "global"] {
            let mut args = model_args(&router, &url, "judge");
            args.extend(["--role", role]);
            procs.push(Proc::spawn("mobileuse-reflector", &args));
        }
        procs.push(Proc::spawn(
            "mobileuse-progressor",
            &model_args(&router, &url, "judge"),
        ));

        let caller = router.client(Role::Cli, "probe").await;
        for (role, n) in [
            (Role::Operator, 1),
            (Role::ActionReflector, action_reflectors),
            (Role::TrajectoryReflector, 1),
            (Role::GlobalReflector, 1),
            (Role::Progressor, 1),
        ] {
            let pool = WorkerPool::new(&caller, role).await.unwrap();
            assert!(
                pool.wait_for(n, Duration::from_secs(30)).await,
                "{n} {role} alive"
            );
        }
        Stack {
            router,
            rig,
            model,
            journal,
            procs,
        }
    }

    /// `mobileuse run` for `instruction` with `extra` flags; returns whether it exited 0.
    async fn run(&self, instruction: &str, extra: &[&str]) -> bool {
        let mut args = vec![
            "--connect",
            &self.router.endpoint,
            "run",
            "--device",
            &self.rig.serial,
            "--max-steps",
            "20",
        ];
        args.extend(extra);
        args.push(instruction);
        let mut run = Proc::spawn("mobileuse", &args);
        within(90, "the task", run.child.wait())
            .await
            .unwrap()
            .success()
    }

    /// `mobileuse run --json` for `instruction`: whether it exited 0, and the task's result
    /// from its final `finished` line.
    async fn run_for_result(&self, instruction: &str) -> (bool, serde_json::Value) {
        let args = [
            "--connect",
            &self.router.endpoint,
            "run",
            "--json",
            "--device",
            &self.rig.serial,
            "--max-steps",
            "20",
            instruction,
        ];
        let mut run = Proc::spawn("mobileuse", &args);
        let (code, lines) = finish(&mut run, 90).await;
        let success = code == Some(0);
        let mut result = serde_json::Value::Null;
        for line in lines {
            if let Ok(event) = serde_json::from_str::<serde_json::Value>(&line) {
                if event["event"]["event"] == "finished" {
                    result = event["event"]["result"].clone();
                }
            }
        }
        (success, result)
    }

    /// Every reflection record published on the bus from now on.
    async fn record_reflections(&self) -> Arc<Mutex<Vec<ReflectionRecord>>> {
        self.record::<ReflectionRecord>().await
    }

    /// Every message of kind `T` published on the bus from now on.
    async fn record<T: Message + Send + Sync + 'static>(&self) -> Arc<Mutex<Vec<T>>> {
        let watcher = self.router.client(Role::Cli, "record-watcher").await;
        let subscription = watcher
            .subscribe::<T>(&watcher.keys().everything())
            .await
            .unwrap();
        let seen: Arc<Mutex<Vec<T>>> = Arc::default();
        let sink = seen.clone();
        tokio::spawn(async move {
            let _watcher = watcher;
            while let Some((_, message)) = subscription.recv().await {
                if let Ok(envelope) = message {
                    sink.lock().unwrap().push(envelope.body);
                }
            }
        });
        seen
    }

    fn operator_prompts(&self) -> Vec<String> {
        self.model
            .requests_for("operator")
            .iter()
            .map(|r| r.all_text())
            .collect()
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.journal);
    }
}

fn notes_titled(state: &serde_json::Value, title: &str) -> Vec<serde_json::Value> {
    state["notes"]
        .as_array()
        .expect("notes in the phone state")
        .iter()
        .filter(|n| n["title"] == title)
        .cloned()
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_action_reflector_catches_typing_into_a_prefilled_field() {
    // The planted mistake: the title field still holds "Untitled" when the name is typed.
    const ERROR: &str = "The title now reads UntitledGroceries: the default text Untitled was \
        not cleared. Clear the title field and type Groceries again.";
    let operator = vec![
        open_notes(),
        new_note(),
        tap_title(),
        type_title(), // -> "UntitledGroceries"
        clear_title(),
        type_title(),
        tap_body(),
        type_body(),
        save(),
        done(),
    ];
    let action = vec![
        action_ok(),
        action_ok(),
        action_ok(),
        ok(&format!("Verdict: wrong_page\nError: {ERROR}")),
        action_ok(),
    ];
    let stack = Stack::start(
        "planted",
        script(operator, action, vec![on_track()], vec![really_done()]),
        1,
    )
    .await;
    let reflections = stack.record_reflections().await;
    let outcomes = stack.record::<StepOutcomeRecord>().await;
    assert!(
        stack.run(NOTE_TASK, &[]).await,
        "mobileuse run exits 0 on success"
    );

    let state = stack.rig.state().await;
    let right = notes_titled(&state, "Groceries");
    assert_eq!(right.len(), 1, "one note titled Groceries: {state}");
    assert_eq!(right[0]["body"], "milk and eggs");
    assert!(notes_titled(&state, "UntitledGroceries").is_empty());

    let prompts = stack.operator_prompts();
    assert_eq!(prompts.len(), 10, "one operator call per step");
    assert!(
        prompts[1].contains("The agent is working through the task."),
        "the progressor's record reaches the next prompt"
    );
    let progress = stack.model.requests_for("progressor");
    assert_eq!(progress.len(), 10, "progress after every step");
    assert!(
        progress[3].all_text().contains("UntitledGroceries"),
        "the progressor sees the step's reflection"
    );
    assert!(
        prompts[4].contains("A check of your last action found a problem")
            && prompts[4].contains("UntitledGroceries"),
        "the reflector's error reaches the next prompt: {}",
        prompts[4]
    );
    assert!(
        !prompts[3].contains("UntitledGroceries"),
        "and not before the mistake"
    );
    let checks = stack.model.requests_for("action_reflector");
    assert_eq!(checks.len(), 9, "every device step was reflected on");
    assert_eq!(
        checks[3].image_urls().len(),
        2,
        "before and after screenshots"
    );
    assert!(checks[3].all_text().contains("Type Groceries"));
    let text = checks[3].all_text();
    let boxes = text
        .split_once("boxed in red): ")
        .unwrap_or_else(|| panic!("the model is told where Perception found changes: {text}"))
        .1;
    // The first box, `[x1,y1][x2,y2]`: its top edge is drawn in red on both frames the
    // model sees, which the bridge served as raw pixels and the reflector encoded once.
    let corners: Vec<u32> = boxes
        .split(['[', ']', ','])
        .filter_map(|n| n.trim().parse().ok())
        .take(4)
        .collect();
    let [x1, y1, x2, _] = corners[..] else {
        panic!("no box in {boxes}");
    };
    for url in checks[3].image_urls() {
        let bytes = (url.len() - "data:image/jpeg;base64,".len()) * 3 / 4;
        assert!(bytes <= 160 * 1024, "{bytes} bytes per image");
        let (width, height, rgb) = mobileuse_e2e::jpeg_sent(&url);
        assert_eq!((width, height), (1080, 2400), "the screen's own size");
        let at = ((y1 + 1) * width + (x1 + x2) / 2) as usize * 3;
        let (r, g, b) = (rgb[at], rgb[at + 1], rgb[at + 2]);
        assert!(
            r > 180 && g < 90 && b < 90,
            "the box's edge is red: {r},{g},{b}"
        );
    }
    // What each step and check cost outside the model, as the records say.
    let actions: Vec<ReflectionRecord> = reflections
        .lock()
        .unwrap()
        .iter()
        .filter(|r| matches!(r.outcome, ReflectionOutcome::Action(_)))
        .cloned()
        .collect();
    assert_eq!(actions.len(), 9, "{actions:?}");
    assert!(
        actions
            .iter()
            .all(|r| r.prepare_ms > 0 && r.prepare_ms < 10_000),
        "each check says how long it took before its model call: {:?}",
        actions.iter().map(|r| r.prepare_ms).collect::<Vec<_>>()
    );
    let outcomes = outcomes.lock().unwrap().clone();
    assert_eq!(outcomes.len(), 10, "one outcome per step");
    for o in &outcomes {
        let t = &o.timings;
        // A fetch of a form the bridge encoded ahead can take under a millisecond; the
        // first step's includes a settled capture (no frame exists yet), so it cannot.
        assert!(
            (t.image_ms > 0 || o.step > 0)
                && t.image_ms < 10_000
                && t.image_bytes > 20_000
                && t.image_bytes <= 160 * 1024,
            "step {}: the screenshot's fetch and size are recorded: {t:?}",
            o.step
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_trajectory_reflector_breaks_a_loop_on_a_banner_that_ignores_taps() {
    // The same tap three times: the repeated-action trigger.
    banner_loop(
        "loop",
        [540; 3],
        "the same action was taken 3 times in a row",
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn three_taps_that_change_nothing_fire_the_unchanged_screen_trigger() {
    // Three different spots of the banner: no repeat, no cycle, but the bridge's content
    // hash shows the screen stayed the same for three steps.
    banner_loop(
        "unchanged",
        [200, 540, 880],
        "the screen did not change for 3 steps",
    )
    .await;
}

/// The model taps the banner that ignores taps at `xs` (y = 350) three times, the trajectory
/// reflector is called for `trigger` and advises the Bluetooth switch, the task succeeds.
async fn banner_loop(name: &str, xs: [i32; 3], trigger: &str) {
    const ADVICE: &str = "The banner at the top ignores taps. Stop tapping it and tap the \
        Bluetooth switch on the right of the Bluetooth row.";
    let banner = |x: i32| {
        reply(
            "The banner should lead to Bluetooth.",
            "Tap the suggestion banner",
            json!({"action": "click", "coordinate": [x, 350]}),
        )
    };
    let operator = vec![
        reply(
            "Bluetooth is in Settings.",
            "Open Settings",
            json!({"action": "open", "text": "Settings"}),
        ),
        banner(xs[0]),
        banner(xs[1]),
        banner(xs[2]),
        reply(
            "Use the Bluetooth switch.",
            "Tap the Bluetooth switch",
            json!({"action": "click", "coordinate": [940, 750]}),
        ),
        done(),
    ];
    let action = vec![
        action_ok(),
        ok("Verdict: no_change\nError: Nothing changed after the tap."),
        ok("Verdict: no_change\nError: Nothing changed after the tap."),
        ok("Verdict: no_change\nError: Nothing changed after the tap."),
        action_ok(),
    ];
    let trajectory = vec![ok(&format!("Verdict: off_track\nAdvice: {ADVICE}"))];
    let stack = Stack::start(
        name,
        script(operator, action, trajectory, vec![really_done()]),
        1,
    )
    .await;
    let reflections = stack.record_reflections().await;
    assert!(stack.run(BLUETOOTH_TASK, &[]).await, "the task succeeds");

    let state = stack.rig.state().await;
    assert_eq!(
        state["settings"]["bluetooth"], true,
        "Bluetooth is on: {state}"
    );
    let reviews = stack.model.requests_for("trajectory_reflector");
    assert_eq!(reviews.len(), 1, "one review, after the third tap");
    assert!(
        reviews[0].all_text().contains(trigger),
        "the review says why it was called: {}",
        reviews[0].all_text()
    );
    assert_eq!(
        reviews[0].image_urls().len(),
        4,
        "the after-frames of the last steps"
    );
    let checks = stack.model.requests_for("action_reflector");
    assert_eq!(checks.len(), 5, "every device step was checked");
    for check in &checks[1..4] {
        assert!(
            check.all_text().contains("No visible change"),
            "the model is told a banner tap changed nothing: {}",
            check.all_text()
        );
    }
    let prompts = stack.operator_prompts();
    assert!(
        prompts[4].contains(ADVICE),
        "the advice reaches the next prompt: {}",
        prompts[4]
    );
    assert!(!prompts[3].contains(ADVICE));
    let published = reflections.lock().unwrap().clone();
    assert!(
        published.iter().any(|r| r.step == 3
            && matches!(&r.outcome, ReflectionOutcome::Trajectory(t) if t.advice == ADVICE)),
        "monitors see the review: {published:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_global_reflector_catches_an_early_terminate() {
    const LEFT: &str = "The note has its title and body but was never saved: tap Save.";
    let operator = vec![
        open_notes(),
        new_note(),
        tap_title(),
        clear_title(),
        type_title(),
        tap_body(),
        type_body(),
        done(), // too early: not saved
        save(),
        done(),
    ];
    let global = vec![
        ok(&format!("Verdict: not_done\nReason: {LEFT}")),
        really_done(),
    ];
    let stack = Stack::start(
        "early",
        script(operator, vec![action_ok()], vec![on_track()], global),
        1,
    )
    .await;
    assert!(stack.run(NOTE_TASK, &[]).await, "the task succeeds");

    let state = stack.rig.state().await;
    let saved = notes_titled(&state, "Groceries");
    assert_eq!(
        saved.len(),
        1,
        "the last sub-goal (saving) was done: {state}"
    );
    assert_eq!(saved[0]["body"], "milk and eggs");
    let prompts = stack.operator_prompts();
    assert_eq!(
        prompts.len(),
        10,
        "the task went on after the first terminate"
    );
    assert!(
        prompts[8].contains(LEFT),
        "the final check's reason reaches the next prompt: {}",
        prompts[8]
    );
    assert_eq!(
        stack.model.requests_for("global_reflector").len(),
        1,
        "the second terminate ends the task without another check"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn reflection_on_demand_follows_theta() {
    // Confident actions: the action type's tokens at -0.0001.
    let confident = |entries: Vec<ScriptEntry>| -> Vec<ScriptEntry> {
        entries
            .into_iter()
            .map(|e| e.with_action_logprob(-0.0001))
            .collect()
    };
    let mut operator = confident(note_steps());
    operator.extend(confident(note_steps()));
    let stack = Stack::start("theta", approving(operator), 1).await;
    let reflections = stack.record_reflections().await;

    assert!(stack.run(NOTE_TASK, &[]).await, "first run succeeds");
    assert_eq!(
        stack.model.requests_for("action_reflector").len(),
        0,
        "theta -0.001: confident steps are not reflected on"
    );
    let skipped = reflections
        .lock()
        .unwrap()
        .iter()
        .filter(|r| {
            r.level == ReflectionLevel::Action
                && matches!(&r.outcome, ReflectionOutcome::Skipped { reason } if reason.contains("confident"))
        })
        .count();
    assert_eq!(skipped, 8, "each device step published why it was skipped");

    assert!(
        stack.run(NOTE_TASK, &["--theta", "0"]).await,
        "second run succeeds"
    );
    assert_eq!(
        stack.model.requests_for("action_reflector").len(),
        8,
        "theta 0: one action reflection per device step"
    );
    assert_eq!(notes_titled(&stack.rig.state().await, "Groceries").len(), 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_action_reflectors_share_a_run_and_a_sigkill_costs_no_step() {
    let slow_ok = action_ok().latency(700);
    let mut stack = Stack::start(
        "scale",
        script(
            note_steps(),
            vec![slow_ok],
            vec![on_track()],
            vec![really_done()],
        ),
        2,
    )
    .await;
    let reflections = stack.record_reflections().await;
    let run = {
        let mut args = vec![
            "--connect".to_owned(),
            stack.router.endpoint.clone(),
            "run".into(),
            "--device".into(),
            stack.rig.serial.clone(),
        ];
        args.push(NOTE_TASK.into());
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        Proc::spawn("mobileuse", &args)
    };
    let mut run = run;

    // Once both instances have served, SIGKILL ar-0 while it holds a request.
    let served_by = |model: &ScriptedModel, judge: &str| {
        model
            .requests_for("action_reflector")
            .iter()
            .filter(|r| r.model() == Some(judge))
            .count()
    };
    within(60, "both instances serving, then ar-0 busy", async {
        loop {
            let (a, b) = (
                served_by(&stack.model, "judge-ar-0"),
                served_by(&stack.model, "judge-ar-1"),
            );
            // ar-0 has just taken its second request and is still thinking (700 ms).
            if a >= 2 && b >= 1 {
                break;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    let victim = stack
        .procs
        .iter_mut()
        .find(|p| p.name.contains("ar-0"))
        .unwrap();
    assert!(
        mobileuse_runtime::process::kill(victim.pid()),
        "SIGKILL ar-0"
    );
    let _ = within(10, "ar-0 dies", victim.child.wait()).await;
    let before_kill = served_by(&stack.model, "judge-ar-1");

    let status = within(90, "the task", run.child.wait()).await.unwrap();
    assert!(status.success(), "the task succeeds after the kill");
    let notes = notes_titled(&stack.rig.state().await, "Groceries");
    assert_eq!(notes.len(), 1);
    assert_eq!(notes[0]["body"], "milk and eggs");

    assert!(
        served_by(&stack.model, "judge-ar-1") > before_kill,
        "the surviving instance took over"
    );
    let records = reflections.lock().unwrap().clone();
    for step in 0..8 {
        let action: Vec<&ReflectionRecord> = records
            .iter()
            .filter(|r| r.step == step && r.level == ReflectionLevel::Action)
            .collect();
        assert_eq!(
            action.len(),
            1,
            "step {step}: one action record: {action:?}"
        );
        assert!(
            matches!(action[0].outcome, ReflectionOutcome::Action(_)),
            "step {step} was reflected on, not skipped: {:?}",
            action[0]
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn without_a_model_the_services_stay_up_and_say_how_to_configure_one() {
    use mobileuse_protocol::{
        Action, ActionReflectionRequest, DeviceSerial, ErrorCode, FrameId, FrameRef, PoolError,
        ProgressRecord, ProgressRequest, QueryError, StepSummary, TaskId,
    };
    let router = Router::start().await;
    let mut reflector = Proc::spawn(
        "mobileuse-reflector",
        &["--connect", &router.endpoint, "--role", "action"],
    );
    let mut progressor = Proc::spawn("mobileuse-progressor", &["--connect", &router.endpoint]);
    // The liveliness token comes up just before the queryable: wait until both serve.
    reflector.wait_for_line("reflector serving", 30).await;
    progressor.wait_for_line("progressor serving", 30).await;
    let caller = router.client(Role::Cli, "probe").await;
    let task_id = TaskId::new("task-unconfigured").unwrap();
    let frame = FrameRef {
        device: DeviceSerial::new("127.0.0.1:6520").unwrap(),
        frame_id: FrameId::new("f-1").unwrap(),
    };
    let action = Action::Wait { time_ms: 100 };
    let unavailable = |e: PoolError, table: &str| match e {
        PoolError::Query {
            error: QueryError::Service(e),
            ..
        } => {
            assert_eq!(e.code, ErrorCode::Unavailable);
            assert!(e.message.contains("MOBILEUSE_MODEL_URL"), "{}", e.message);
            assert!(
                e.message.contains(&format!("[{table}.model]")),
                "{}",
                e.message
            );
        }
        other => panic!("expected a service error, got {other}"),
    };

    let pool = WorkerPool::new(&caller, Role::ActionReflector)
        .await
        .unwrap();
    assert!(pool.wait_for(1, Duration::from_secs(30)).await);
    let request = ActionReflectionRequest {
        task_id: task_id.clone(),
        step: 0,
        instruction: "x".into(),
        action: action.clone(),
        description: "wait".into(),
        thought: String::new(),
        before: frame.clone(),
        after: frame,
    };
    let error = within(
        20,
        "the action reflector answers",
        pool.request::<_, ReflectionRecord>(request, Duration::from_secs(10)),
    )
    .await
    .unwrap_err();
    unavailable(error, "action-reflector");

    let pool = WorkerPool::new(&caller, Role::Progressor).await.unwrap();
    assert!(pool.wait_for(1, Duration::from_secs(30)).await);
    let step = StepSummary {
        step: 0,
        action,
        description: "wait".into(),
        thought: String::new(),
        action_reflection: None,
        frame_after: None,
    };
    let request = ProgressRequest {
        task_id,
        step: 0,
        instruction: "x".into(),
        previous: None,
        history: Vec::new(),
        current: step,
        reflections: Vec::new(),
    };
    let error = within(
        20,
        "the progressor answers",
        pool.request::<_, ProgressRecord>(request, Duration::from_secs(10)),
    )
    .await
    .unwrap_err();
    unavailable(error, "progressor");
}

/// DESIGN.md section 1 / the reference: `answer` ends a question-answering task, and a
/// question that ends in success without one gets an answer step.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_question_ends_with_its_answer() {
    const QUESTION: &str = "What is the alarm time set for tomorrow?";
    let open_clock = || {
        reply(
            "Alarms are in the Clock app.",
            "Open Clock",
            json!({"action": "open", "text": "Clock"}),
        )
    };
    let answer = reply(
        "The only enabled alarm is 07:00.",
        "Answer 07:00",
        json!({"action": "answer", "text": "07:00"}),
    );
    let stack = Stack::start("qa", approving(vec![open_clock(), answer]), 1).await;
    // "Tomorrow" is the phone's tomorrow: the operator is told the phone's date and time.
    let rig = &stack.rig;
    rig.adb
        .shell(&rig.serial, "simctl clock 2026-12-15 08:45")
        .await;
    let (success, result) = stack.run_for_result(QUESTION).await;
    assert!(success, "the task succeeds: {result}");
    assert_eq!(result["answer"], "07:00", "{result}");
    assert_eq!(result["steps"], 2, "the answer ended the task: {result}");
    let prompts = stack.operator_prompts();
    assert!(
        prompts[0].contains("Tuesday, 15 December 2026, 08:4"),
        "the phone's date and time reach the prompt: {}",
        prompts[0]
    );
    assert!(stack.model.requests_for("global_reflector").is_empty());
    drop(stack);

    // A success with no answer: the answer step writes one from the run.
    let terminate = reply(
        "The alarm list shows 07:00 enabled.",
        "Done",
        json!({"action": "terminate", "status": "success"}),
    );
    let mut script =
        approving(vec![open_clock(), terminate]).with_role("answer", vec![ok("Answer: 07:00")]);
    script.when_exhausted = Exhausted::RepeatLast;
    let stack = Stack::start("qa-step", script, 1).await;
    let (success, result) = stack.run_for_result(QUESTION).await;
    assert!(success, "{result}");
    assert_eq!(result["answer"], "07:00", "{result}");
    let asked = stack.model.requests_for("answer");
    assert_eq!(asked.len(), 1, "one answer step");
    assert!(asked[0].all_text().contains(QUESTION));
    assert_eq!(asked[0].image_urls().len(), 1, "with the last screenshot");
}

/// The reference's cool-down: a tap the model repeats on every step fires the Trajectory
/// Reflector once (on the 4th step), not on every step after it.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_persistent_loop_fires_the_trajectory_reflector_once() {
    let banner = || {
        reply(
            "The banner should lead to Bluetooth.",
            "Tap the suggestion banner",
            json!({"action": "click", "coordinate": [540, 350]}),
        )
    };
    let mut operator = vec![reply(
        "Bluetooth is in Settings.",
        "Open Settings",
        json!({"action": "open", "text": "Settings"}),
    )];
    operator.extend((0..5).map(|_| banner()));
    operator.push(reply(
        "Use the Bluetooth switch.",
        "Tap the Bluetooth switch",
        json!({"action": "click", "coordinate": [940, 750]}),
    ));
    operator.push(done());
    let stack = Stack::start("cooldown", approving(operator), 1).await;
    let reflections = stack.record_reflections().await;
    assert!(stack.run(BLUETOOTH_TASK, &[]).await);
    let reviews = stack.model.requests_for("trajectory_reflector");
    assert_eq!(reviews.len(), 1, "one review for a loop of five taps");
    let published = reflections.lock().unwrap().clone();
    let asked: Vec<u32> = published
        .iter()
        .filter(|r| matches!(r.outcome, ReflectionOutcome::Trajectory(_)))
        .map(|r| r.step)
        .collect();
    assert_eq!(asked, vec![3], "on the 4th step (step 3 counted from 0)");
}

/// Only wrong-page and no-change verdicts reach the operator; an uncertain one, or a reply
/// the reflector cannot read, never does.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn an_uncertain_verdict_never_reaches_the_next_prompt() {
    const UNSURE: &str = "UNSURE-MARKER the save leaves no trace";
    const GARBLED: &str = "GARBLED-MARKER lorem ipsum";
    let action = vec![
        action_ok(),
        action_ok(),
        ok(&format!("Verdict: uncertain\nError: {UNSURE}")),
        ok(GARBLED),
        ok("Verdict: no_change\nError: NOCHANGE-MARKER the tap missed"),
        action_ok(),
    ];
    let stack = Stack::start(
        "uncertain",
        script(note_steps(), action, vec![on_track()], vec![really_done()]),
        1,
    )
    .await;
    assert!(stack.run(NOTE_TASK, &[]).await);
    let prompts = stack.operator_prompts();
    for (i, prompt) in prompts.iter().enumerate() {
        assert!(!prompt.contains("UNSURE-MARKER"), "prompt {i}: {prompt}");
        assert!(!prompt.contains("GARBLED-MARKER"), "prompt {i}: {prompt}");
    }
    assert!(
        prompts[5].contains("NOCHANGE-MARKER") && prompts[5].contains("may ignore"),
        "a no-change verdict does reach the next prompt, as advice: {}",
        prompts[5]
    );
}

/// One driver per phone: while a task drives the phone, a second task on it is refused at
/// once, saying which task has it, and the first goes on to succeed.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_second_task_on_a_busy_phone_is_refused_while_the_first_succeeds() {
    let stack = Stack::start("lease", approving(note_steps()), 1).await;
    let args = [
        "--connect",
        &stack.router.endpoint,
        "run",
        "--device",
        &stack.rig.serial,
        NOTE_TASK,
    ];
    let mut first = Proc::spawn("mobileuse", &args);
    first.wait_for_line("step   1", 60).await;
    let (success, result) = stack.run_for_result(BLUETOOTH_TASK).await;
    assert!(!success, "the second task is refused: {result}");
    let reason = result["reason"].as_str().unwrap_or_default();
    assert!(
        reason.contains("busy") && reason.contains("task-"),
        "{reason}"
    );
    assert_eq!(result["steps"], 0, "it did nothing: {result}");
    let status = within(120, "the first task", first.child.wait())
        .await
        .unwrap();
    assert!(status.success(), "the first task succeeds");
    let state = stack.rig.state().await;
    assert_eq!(notes_titled(&state, "Groceries").len(), 1, "{state}");
    // Its lease is given back: a third task gets the phone.
    let (_, third) = stack.run_for_result(BLUETOOTH_TASK).await;
    let reason = third["reason"].as_str().unwrap_or_default();
    assert!(!reason.contains("busy"), "the phone is free again: {third}");
}
