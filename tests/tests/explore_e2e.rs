//! The Explorer end to end, every part a real process but the model: a Zenoh router, the
//! device bridge with the simulated phone, the explorer, the operator, and `mobileuse
//! explore` / `mobileuse run`, with the scripted model server for the explorer, summarizer,
//! critic and operator roles.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mobileuse_e2e::script::reply;
use mobileuse_e2e::{finish, spawn_operator, within, PhoneRig, Proc, Router};
use mobileuse_protocol::{DeviceSerial, ExploreReport, ExploreRequest, Role, TaskId, WorkerPool};
use mobileuse_test_support::{Exhausted, Script, ScriptEntry, ScriptedModel};
use serde_json::json;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mobileuse-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn explorer(router: &Router, model: &ScriptedModel, db: &Path, critic_every: &str) -> Proc {
    Proc::spawn(
        "mobileuse-explorer",
        &[
            "--connect",
            &router.endpoint,
            "--instance",
            "explorer-e2e",
            "--model-url",
            &model.base_url(),
            "--model",
            "qwen2.5-vl-scripted",
            "--knowledge-db",
            db.to_str().unwrap(),
            "--critic-every",
            critic_every,
        ],
    )
}

const NEW_NOTE_TIP: &str =
    "New notes are created with the round + button at the bottom right of the note list.";
const BACK_TIP: &str = "Back from the note editor returns to the note list and keeps the note.";

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn exploration_stores_knowledge_that_a_later_task_prompt_contains() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let script = Script::for_role(
        "explorer",
        vec![
            reply(
                "The + button probably makes a note.",
                "Tap the + button",
                json!({"action": "click", "coordinate": [948, 2136]}),
            ),
            reply(
                "Go back to see whether the note stays.",
                "Go back",
                json!({"action": "system_button", "button": "Back"}),
            ),
            reply(
                "Seen enough.",
                "Finish",
                json!({"action": "terminate", "status": "success"}),
            ),
        ],
    )
    .with_role(
        "explorer_summarizer",
        vec![
            ScriptEntry::reply(format!("Knowledge:\n- {NEW_NOTE_TIP}")),
            ScriptEntry::reply(format!("Knowledge:\n- {BACK_TIP}")),
        ],
    )
    .with_role(
        "explorer_critic",
        vec![ScriptEntry::reply(
            "Advice: Try the search icon at the top next.",
        )],
    )
    .with_role(
        "operator",
        vec![reply(
            "Nothing to do here.",
            "Finish",
            json!({"action": "terminate", "status": "success"}),
        )],
    );
    let model = ScriptedModel::start(script).await.unwrap();
    let dir = temp_dir("explore");
    let db = dir.join("knowledge.sqlite");
    let mut explorer = explorer(&router, &model, &db, "2");
    explorer.wait_for_line("explorer serving", 30).await;
    router.wait_for_role(Role::Explorer).await;

    let mut explore = Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "explore",
            "--device",
            &rig.serial,
            "--app",
            "Notes",
            "--steps",
            "6",
        ],
    );
    let summary = explore.wait_for_line("learned", 120).await;
    assert!(summary.contains("in 3 steps"), "{summary}");
    assert!(summary.contains("learned 2 items"), "{summary}");
    let status = within(30, "mobileuse explore", explore.child.wait())
        .await
        .unwrap();
    assert!(status.success());

    // The explorer's model calls: temperature above 0, the screenshot, the critic's advice
    // reaching the next exploring prompt, before/after frames for the summarizer.
    let explorer_calls = model.requests_for("explorer");
    assert_eq!(explorer_calls.len(), 3);
    for call in &explorer_calls {
        let temperature = call.body["temperature"].as_f64().unwrap();
        assert!(
            (temperature - 1.0).abs() < 1e-6,
            "explores at the paper's temperature 1: {temperature}"
        );
        assert_eq!(call.image_urls().len(), 1);
        assert!(call.all_text().contains("You never uninstall apps"));
    }
    assert!(
        explorer_calls[2].all_text().contains("Try the search icon"),
        "the critic's advice reaches the next prompt"
    );
    assert!(
        explorer_calls[1].all_text().contains(NEW_NOTE_TIP),
        "what was learned is shown to the explorer"
    );
    let summarizer_calls = model.requests_for("explorer_summarizer");
    assert_eq!(summarizer_calls.len(), 2);
    assert_eq!(
        summarizer_calls[0].image_urls().len(),
        2,
        "before and after"
    );
    assert_eq!(model.requests_for("explorer_critic").len(), 1);

    // The store holds the items, with their run, as `mobileuse knowledge list` shows.
    let mut list = Proc::spawn(
        "mobileuse",
        &["knowledge", "--db", db.to_str().unwrap(), "list", "--json"],
    );
    let line = list.wait_for_line("[", 30).await;
    let items: Vec<serde_json::Value> = serde_json::from_str(&line).unwrap();
    assert_eq!(items.len(), 2, "{line}");
    assert!(items.iter().all(|i| i["app"] == "Notes"
        && i["source_run"]
            .as_str()
            .is_some_and(|r| r.starts_with("explore-"))));

    // The retrieval service answers as the operator will ask it.
    let mut search = Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "knowledge",
            "search",
            "--bus",
            "Create a note called Shopping",
        ],
    );
    let first = search.wait_for_line("[Notes]", 30).await;
    assert!(
        first.contains(NEW_NOTE_TIP) || first.contains(BACK_TIP),
        "{first}"
    );
    let status = within(30, "knowledge search", search.child.wait())
        .await
        .unwrap();
    assert!(status.success());

    // A later task: the operator's prompt contains the items, its step record names them.
    let journal = dir.join("journal");
    let _operator = spawn_operator(&router, &model.base_url(), &journal);
    router.wait_for_role(Role::Operator).await;
    let mut run = Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "run",
            "--device",
            &rig.serial,
            "--json",
            "Create a note called Shopping",
        ],
    );
    let step = run.wait_for_line("knowledge_used", 120).await;
    let record: serde_json::Value = serde_json::from_str(&step).unwrap();
    let used: Vec<&str> = record["knowledge_used"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let ids: Vec<&str> = items
        .iter()
        .map(|i| i["knowledge_id"].as_str().unwrap())
        .collect();
    assert_eq!(used.len(), 2, "{step}");
    assert!(
        ids.iter().all(|id| used.contains(id)),
        "{used:?} vs {ids:?}"
    );
    let status = within(120, "the task", run.child.wait()).await.unwrap();
    assert!(status.success());
    let operator_calls = model.requests_for("operator");
    assert_eq!(operator_calls.len(), 1);
    let prompt = operator_calls[0].all_text();
    assert!(prompt.contains(NEW_NOTE_TIP), "{prompt}");
    assert!(prompt.contains(BACK_TIP), "{prompt}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn exploration_stops_at_its_budgets_and_refuses_destructive_actions() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let mut script = Script::for_role(
        "explorer",
        vec![
            reply(
                "Let me see what the dialer offers.",
                "Open the Phone app",
                json!({"action": "open", "text": "Phone"}),
            ),
            reply(
                "Call the first contact.",
                "Press the call key",
                json!({"action": "key", "text": "KEYCODE_CALL"}),
            ),
            reply(
                "Scroll the list.",
                "Swipe up on the note list",
                json!({"action": "swipe", "coordinate": [540, 1600], "coordinate2": [540, 900]}),
            )
            .latency(200),
        ],
    )
    .with_role(
        "explorer_summarizer",
        vec![ScriptEntry::reply("Knowledge: none")],
    )
    .with_role(
        "explorer_critic",
        vec![ScriptEntry::reply(
            "Advice: Open a note and look at its menu.",
        )],
    );
    script.when_exhausted = Exhausted::RepeatLast;
    let model = ScriptedModel::start(script).await.unwrap();
    let dir = temp_dir("budget");
    let db = dir.join("knowledge.sqlite");
    let mut explorer = explorer(&router, &model, &db, "3");
    explorer.wait_for_line("explorer serving", 30).await;
    router.wait_for_role(Role::Explorer).await;
    let caller = router.client(Role::Cli, "budget-test").await;
    let pool = WorkerPool::new(&caller, Role::Explorer).await.unwrap();
    let device = DeviceSerial::new(rig.serial.clone()).unwrap();
    assert!(pool.wait_for(1, Duration::from_secs(10)).await);

    // The step budget, with two destructive proposals refused first.
    let report: ExploreReport = pool
        .request::<ExploreRequest, ExploreReport>(
            ExploreRequest {
                run_id: TaskId::new("explore-steps").unwrap(),
                device: device.clone(),
                app: "Notes".into(),
                max_steps: 4,
                max_duration_ms: 120_000,
            },
            Duration::from_secs(150),
        )
        .await
        .unwrap()
        .reply
        .body;
    assert_eq!(report.steps, 4, "{report:?}");
    assert!(report.stopped_because.contains("step budget"), "{report:?}");
    assert!(report.learned.is_empty(), "the summarizer said none");
    let state = within(30, "the phone state", rig.state()).await;
    assert_eq!(
        state["foreground"], "com.simphone.notes",
        "the Phone app was never opened: {}",
        state["foreground"]
    );
    let calls = model.requests_for("explorer");
    assert_eq!(calls.len(), 4);
    let second = calls[1].all_text();
    assert!(
        second.contains("REFUSED") && second.contains("refused and not executed"),
        "the model is told its action was refused: {second}"
    );
    assert!(calls[2].all_text().contains("calls, hangs up or powers"));
    assert_eq!(
        model.requests_for("explorer_summarizer").len(),
        2,
        "only the two executed swipes are summarized"
    );

    // The time budget, asked twice with the same run id (as a query is sent again when its
    // caller's link to the router drops) and once with another run id while it runs.
    let ask = |run: &'static str, wait_ms: u64| {
        let (pool, device) = (&pool, device.clone());
        async move {
            tokio::time::sleep(Duration::from_millis(wait_ms)).await;
            pool.request::<ExploreRequest, ExploreReport>(
                ExploreRequest {
                    run_id: TaskId::new(run).unwrap(),
                    device,
                    app: "Notes".into(),
                    max_steps: 1000,
                    max_duration_ms: 2500,
                },
                Duration::from_secs(30),
            )
            .await
        }
    };
    let started = Instant::now();
    let (first, again, other) = tokio::join!(
        ask("explore-time", 0),
        ask("explore-time", 500),
        ask("explore-other", 500)
    );
    let report = first.unwrap().reply.body;
    assert_eq!(
        again.unwrap().reply.body,
        report,
        "the repeated request gets the same exploration's report"
    );
    let refused = other
        .expect_err("another exploration waits its turn")
        .to_string();
    assert!(refused.contains("already exploring"), "{refused}");
    let elapsed = started.elapsed();
    assert!(report.stopped_because.contains("time budget"), "{report:?}");
    assert!(report.steps < 1000);
    assert!(
        elapsed < Duration::from_millis(2500 + 3000),
        "stopped near its budget: {elapsed:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `mobileuse knowledge --db DB ARGS...` and returns its standard output lines.
async fn knowledge(db: &Path, args: &[&str]) -> Vec<String> {
    let (success, lines) = knowledge_exit(db, args).await;
    assert!(success, "mobileuse knowledge {args:?}: {lines:?}");
    lines
}

/// `mobileuse knowledge --db DB ARGS`: whether it succeeded, and what it printed.
async fn knowledge_exit(db: &Path, args: &[&str]) -> (bool, Vec<String>) {
    let mut all = vec!["knowledge", "--db", db.to_str().unwrap()];
    all.extend_from_slice(args);
    let mut proc = Proc::spawn("mobileuse", &all);
    let (code, lines) = finish(&mut proc, 30).await;
    (code == Some(0), lines)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_knowledge_command_imports_the_reference_shapes_searches_and_exports() {
    let dir = temp_dir("knowledge-cli");
    let db = dir.join("knowledge.sqlite");
    let apps = dir.join("apps.json");
    std::fs::write(
        &apps,
        r#"{"Clock": "Alarms are on the Alarm tab.\nThe + button on the Alarm tab adds an alarm.",
            "Notes": "New notes start with the + button."}"#,
    )
    .unwrap();
    let tips = dir.join("tips.json");
    std::fs::write(
        &tips,
        r#"{"Turn on airplane mode in the settings": ["Airplane mode is under Network & internet."],
            "Set an alarm for 7am": ["alarms are on the alarm tab"]}"#,
    )
    .unwrap();
    let out = knowledge(&db, &["import", apps.to_str().unwrap()]).await;
    assert!(out[0].contains("imported 3 items"), "{out:?}");
    let out = knowledge(&db, &["import", tips.to_str().unwrap()]).await;
    assert!(out[0].contains("1 new, 1 merged"), "{out:?}");

    let found = knowledge(&db, &["search", "Wake me up at 6:30 with an alarm"]).await;
    assert_eq!(found.len(), 2, "the Clock items only: {found:?}");
    assert!(found.iter().all(|l| l.contains("[Clock]")), "{found:?}");
    let listed = knowledge(&db, &["list", "--app", "Settings"]).await;
    assert_eq!(listed.len(), 1, "{listed:?}");

    let export = dir.join("export.json");
    knowledge(&db, &["export", export.to_str().unwrap()]).await;
    let copy = dir.join("copy.sqlite");
    let out = knowledge(&copy, &["import", export.to_str().unwrap()]).await;
    assert!(out[0].contains("imported 4 items"), "{out:?}");
    assert_eq!(
        knowledge(&copy, &["list", "--json"]).await,
        knowledge(&db, &["list", "--json"]).await,
        "export and import keep every item as it was"
    );

    // A damaged store is reported, not replaced.
    std::fs::write(&db, b"definitely not sqlite, just text that is long enough").unwrap();
    let before = std::fs::read(&db).unwrap();
    let mut proc = Proc::spawn(
        "mobileuse",
        &["knowledge", "--db", db.to_str().unwrap(), "list"],
    );
    let line = proc.wait_for_line("not a knowledge store", 30).await;
    assert!(line.contains("mv "), "{line}");
    let status = within(30, "mobileuse knowledge", proc.child.wait())
        .await
        .unwrap();
    assert!(!status.success());
    assert_eq!(std::fs::read(&db).unwrap(), before);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reading_a_store_that_is_not_there_says_so_and_creates_nothing() {
    let dir = temp_dir("knowledge-missing");
    let db = dir.join("not/yet/knowledge.sqlite");
    for command in [&["list"][..], &["search", "set an alarm"], &["export"]] {
        let (success, lines) = knowledge_exit(&db, command).await;
        assert!(!success, "{command:?} fails: {lines:?}");
        assert!(
            lines
                .iter()
                .any(|l| l.contains("there is no knowledge store at")),
            "{command:?} says why: {lines:?}"
        );
        assert!(!dir.join("not").exists(), "{command:?} created no folder");
    }
    // A damaged file is named, with the flag of this command.
    let broken = dir.join("broken.sqlite");
    std::fs::write(&broken, "not sqlite at all").unwrap();
    let (success, lines) = knowledge_exit(&broken, &["list"]).await;
    assert!(!success);
    assert!(
        lines
            .iter()
            .any(|l| l.contains("is not a knowledge store") && l.contains("--db")),
        "{lines:?}"
    );
}

/// `--knowledge-select model`: the store's candidates go to the model, and the reply holds
/// what it picked, in its order.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_model_picks_the_knowledge_with_knowledge_select_model() {
    let router = Router::start().await;
    let dir = temp_dir("knowledge-select");
    let db = dir.join("knowledge.sqlite");
    let tips = dir.join("tips.json");
    std::fs::write(
        &tips,
        r#"{"Notes": "New notes start with the + button.\nThe note list has a search field.",
            "Clock": "Alarms are on the Alarm tab."}"#,
    )
    .unwrap();
    knowledge(&db, &["import", tips.to_str().unwrap()]).await;
    let script = Script::for_role(
        "knowledge_select",
        vec![ScriptEntry::reply("App: Notes\nItems: 2")],
    );
    let model = ScriptedModel::start(script).await.unwrap();
    let mut explorer = Proc::spawn(
        "mobileuse-explorer",
        &[
            "--connect",
            &router.endpoint,
            "--model-url",
            &model.base_url(),
            "--model",
            "qwen2.5-vl-scripted",
            "--knowledge-db",
            db.to_str().unwrap(),
            "--knowledge-select",
            "model",
        ],
    );
    explorer.wait_for_line("explorer serving", 30).await;
    router.wait_for_role(Role::Knowledge).await;
    let args = [
        "--connect",
        &router.endpoint,
        "knowledge",
        "--db",
        db.to_str().unwrap(),
        "--json",
        "search",
        "--bus",
        "Create a note called Groceries",
    ];
    let mut search = Proc::spawn("mobileuse", &args);
    let line = search.wait_for_line("\"knowledge_id\"", 30).await;
    let lines = [line];
    let reply: serde_json::Value = serde_json::from_str(lines.last().unwrap()).unwrap();
    let items = reply.as_array().unwrap();
    assert_eq!(items.len(), 1, "{reply}");
    let asked = model.requests_for("knowledge_select");
    assert_eq!(asked.len(), 1, "one selection call");
    // The model saw the candidates numbered, and its number 2 is the reply.
    let prompt = asked[0].all_text();
    let second = prompt
        .lines()
        .find(|l| l.starts_with("2. "))
        .expect("numbered candidates");
    assert!(
        second.contains(items[0]["item"]["text"].as_str().unwrap()),
        "{second}"
    );
}

/// An exploration that leaves its app (Home) is brought back into it, learns nothing from
/// that step, and the next proposal hears why.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn an_exploration_that_leaves_its_app_is_brought_back() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let script = Script::for_role(
        "explorer",
        vec![
            reply(
                "Let me look at the home screen.",
                "Go home",
                json!({"action": "system_button", "button": "Home"}),
            ),
            reply(
                "Back in Notes; enough.",
                "Finish",
                json!({"action": "terminate", "status": "success"}),
            ),
        ],
    )
    .with_role(
        "explorer_summarizer",
        vec![ScriptEntry::reply("Knowledge: none")],
    )
    .with_role("explorer_critic", vec![ScriptEntry::reply("Advice: none")]);
    let model = ScriptedModel::start(script).await.unwrap();
    let dir = temp_dir("explore-leave");
    let mut explorer = explorer(&router, &model, &dir.join("knowledge.sqlite"), "0");
    // Serving, not just alive: its queryable is declared after its liveliness token.
    explorer.wait_for_line("explorer serving", 30).await;
    router.wait_for_role(Role::Explorer).await;
    let caller = router.client(Role::Cli, "leave").await;
    let pool = WorkerPool::new(&caller, Role::Explorer).await.unwrap();
    assert!(
        pool.wait_for(1, Duration::from_secs(30)).await,
        "an explorer is alive"
    );
    let report = pool
        .request::<ExploreRequest, ExploreReport>(
            ExploreRequest {
                run_id: TaskId::new("explore-leave").unwrap(),
                device: DeviceSerial::new(rig.serial.clone()).unwrap(),
                app: "Notes".into(),
                max_steps: 4,
                max_duration_ms: 60_000,
            },
            Duration::from_secs(90),
        )
        .await
        .unwrap()
        .reply
        .body;
    assert_eq!(report.steps, 2, "{report:?}");
    let state = rig.state().await;
    assert_eq!(
        state["foreground"], "com.simphone.notes",
        "back in Notes: {state}"
    );
    let calls = model.requests_for("explorer");
    assert!(
        calls[1].all_text().contains("left Notes"),
        "the next proposal hears it left: {}",
        calls[1].all_text()
    );
    assert!(
        model.requests_for("explorer_summarizer").is_empty(),
        "nothing learned from leaving"
    );
}
