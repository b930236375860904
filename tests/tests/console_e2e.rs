//! The web console end to end, in headless Chromium: the real stack (router, simulated phone
//! behind a real adb server, bridge, operator, recorder, `mobileuse console`, the scripted
//! model). The Groceries task started from the page's form shows its steps while it runs,
//! then success and the note on the phone; its report opens from the run history with its
//! step cards; a second task is cancelled from the page and stops, and a third, started by
//! `mobileuse run`, is followed live and cancelled from its row in the run history. The form's bad input gets
//! the console's own error; knowledge search finds a stored tip. A PNG of the page is written (`docs/console.png` with
//! `MOBILEUSE_UPDATE_DOCS=1`).

use std::path::Path;
use std::time::Duration;

use mobileuse_e2e::groceries::{groceries_notes, note_steps, run_instruction, INSTRUCTION};
use mobileuse_e2e::script::reply;
use mobileuse_e2e::webdriver::{missing_browser, Browser};
use mobileuse_e2e::{
    console_url, spawn_operator, spawn_recorder, within, PhoneRig, Proc, Router, TempDir,
};
use mobileuse_protocol::Role;
use mobileuse_recorder::record::Record;
use mobileuse_test_support::{Script, ScriptedModel};
use serde_json::json;

/// A console on a free loopback port, with these environment variables; its address.
async fn console(router: &Router, runs: &Path, env: &[(&str, &str)]) -> (Proc, String) {
    let mut console = Proc::spawn_with_env(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "console",
            "--listen",
            "127.0.0.1:0",
            "--runs-dir",
            runs.to_str().unwrap(),
        ],
        env,
    );
    let line = console.wait_for_line("console on http://", 30).await;
    (console, console_url(&line))
}

/// A script that fills the form (the phone too, when given) and presses Start.
fn start_script(instruction: &str, device: Option<&str>, max_steps: &str) -> String {
    let device = device
        .map(|d| format!("document.getElementById('device').value = {};", json!(d)))
        .unwrap_or_default();
    format!(
        "document.getElementById('instruction').value = {};
         {device}
         document.getElementById('max-steps').value = {};
         document.getElementById('start').click();
         return true;",
        json!(instruction),
        json!(max_steps)
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_console_runs_groceries_live_opens_its_report_and_cancels_a_second_task() {
    if let Some(why) = missing_browser() {
        if std::env::var_os("CI").is_some() {
            panic!("CI needs a browser: {why}");
        }
        eprintln!("SKIPPED: {why}");
        return;
    }
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    // The Groceries steps, slow enough to be seen one by one; then a task that only waits,
    // slower still, to be cancelled.
    let mut steps: Vec<_> = note_steps().into_iter().map(|s| s.latency(400)).collect();
    for _ in 0..30 {
        steps.push(
            reply(
                "Still loading.",
                "Wait",
                json!({"action": "wait", "time": 1}),
            )
            .latency(1500),
        );
    }
    let model = ScriptedModel::start(Script::for_role("operator", steps))
        .await
        .unwrap();
    let runs = TempDir::new("console-runs");
    let journal = TempDir::new("console-journal");
    let _recorder = spawn_recorder(&router, runs.path());
    router.wait_for_role(Role::Recorder).await;
    let _operator = spawn_operator(&router, &model.base_url(), journal.path());
    router.wait_for_role(Role::Operator).await;
    // A knowledge store with one tip, served by an explorer, for the page's search.
    let store = TempDir::new("console-knowledge");
    let db = store.path().join("knowledge.sqlite");
    let tips = store.path().join("tips.json");
    std::fs::write(
        &tips,
        json!([{"app": "Notes", "text": NOTES_TIP}]).to_string(),
    )
    .unwrap();
    let db_arg = db.to_str().unwrap();
    let mut import = Proc::spawn(
        "mobileuse",
        &[
            "knowledge",
            "--db",
            db_arg,
            "import",
            tips.to_str().unwrap(),
        ],
    );
    let imported = within(30, "the import", import.child.wait()).await.unwrap();
    assert!(imported.success());
    let _explorer = Proc::spawn(
        "mobileuse-explorer",
        &["--connect", &router.endpoint, "--knowledge-db", db_arg],
    );
    router.wait_for_role(Role::Knowledge).await;
    let (_console, url) = console(&router, runs.path(), &[]).await;

    let browser = Browser::start().await;
    browser.open_url(&url).await;
    // The phone is listed, with its live screen.
    let serial = &rig.serial;
    browser
        .wait_for(
            30,
            "the phone in the form and its screen loaded",
            &format!(
                "const option = [...document.querySelectorAll('#device option')].some(o => o.value === {serial:?});
                 const img = document.querySelector('.phone img');
                 return option && img && img.complete && img.naturalWidth > 0;"
            ),
        )
        .await;

    // Bad input: the console's own words in the page.
    browser.eval(&start_script("   ", None, "20")).await;
    let error = browser
        .wait_for(
            10,
            "the empty-instruction error",
            "const e = document.getElementById('form-error'); return !e.hidden && e.textContent;",
        )
        .await;
    assert!(
        error.as_str().unwrap().contains("instruction is empty"),
        "{error}"
    );
    browser.eval(&start_script(INSTRUCTION, None, "0")).await;
    let error = browser
        .wait_for(10, "the max-steps error", "const e = document.getElementById('form-error'); return !e.hidden && e.textContent.includes('max steps') && e.textContent;")
        .await;
    assert!(error.as_str().unwrap().contains("from 1 to 500"), "{error}");
    assert!(
        browser
            .eval("return document.getElementById('task-section').hidden;")
            .await
            == true,
        "no task was started by bad input"
    );

    // Groceries from the form: steps appear while it runs, then success.
    browser
        .eval(&start_script(INSTRUCTION, Some(serial), "20"))
        .await;
    let live = browser
        .wait_for(
            60,
            "a step card while the task runs",
            "const n = document.querySelectorAll('#steps .step').length;
             const status = document.getElementById('task-status').textContent;
             return n > 0 && status === 'running' && {steps: n, status};",
        )
        .await;
    assert!(
        live["steps"].as_u64().unwrap() < 9,
        "seen before the end: {live}"
    );
    let task_id = browser
        .eval("return document.getElementById('task-id').textContent;")
        .await
        .as_str()
        .unwrap()
        .to_owned();
    browser
        .wait_for(
            120,
            "success in the page",
            "return document.getElementById('task-status').textContent === 'success';",
        )
        .await;
    let cards = browser
        .eval(
            "return [...document.querySelectorAll('#steps .step')].map(s => ({
                step: +s.dataset.step,
                action: s.querySelector('.action').textContent,
                image: !!s.querySelector('.shot img'),
                timings: !!s.querySelector('.timings'),
                calls: [...s.querySelectorAll('.call')].map(c => c.dataset.role),
            }));",
        )
        .await;
    let cards = cards.as_array().unwrap();
    assert_eq!(cards.len(), 9, "9 step cards: {cards:?}");
    assert_eq!(cards[0]["action"], "open \"Notes\"");
    assert!(cards.iter().all(|c| c["image"] == true), "{cards:?}");
    // Each step's model call, and the timings of each step the phone ran (the operator's
    // own terminate has none).
    assert!(
        cards.iter().all(|c| c["calls"] == json!(["operator"])),
        "{cards:?}"
    );
    assert!(cards[..8].iter().all(|c| c["timings"] == true), "{cards:?}");
    browser
        .wait_for(
            30,
            "every step's screenshot loaded",
            "return [...document.querySelectorAll('#steps .step .shot img')].every(i => i.complete && i.naturalWidth > 0);",
        )
        .await;
    let result = browser
        .eval("return document.getElementById('task-result').textContent;")
        .await;
    assert!(
        result
            .as_str()
            .unwrap()
            .starts_with("success after 9 steps"),
        "{result}"
    );
    assert_eq!(
        groceries_notes(&rig.state().await).len(),
        1,
        "the note is on the phone"
    );

    // The run history lists it once the recorder has the result; its report opens.
    let href = browser
        .wait_for(
            60,
            "the run in the history with its outcome",
            &format!(
                "document.getElementById('refresh-runs').click();
                 const row = document.querySelector('#runs tr[data-task={task_id:?}]');
                 return row && row.querySelector('.outcome').textContent === 'success'
                     && row.querySelector('a.report-link').href;"
            ),
        )
        .await;
    write_screenshot(&browser, "console.png").await;
    browser.open_url(href.as_str().unwrap()).await;
    let report = browser
        .wait_for(
            30,
            "the report's step cards",
            "const n = document.querySelectorAll('section.step').length;
             return n > 0 && {steps: n, outcome: document.querySelector('.outcome').textContent};",
        )
        .await;
    assert_eq!(report, json!({"steps": 9, "outcome": "success"}));

    // A second task, cancelled from the page.
    browser.open_url(&url).await;
    browser
        .wait_for(
            30,
            "the phone in the form",
            &format!("return [...document.querySelectorAll('#device option')].some(o => o.value === {serial:?});"),
        )
        .await;
    browser
        .eval(&start_script(
            "Wait for the app to load",
            Some(serial),
            "30",
        ))
        .await;
    browser
        .wait_for(
            60,
            "the second task's first step",
            "return document.querySelectorAll('#steps .step').length > 0 && document.getElementById('task-status').textContent === 'running';",
        )
        .await;
    let second = browser
        .eval("return document.getElementById('task-id').textContent;")
        .await
        .as_str()
        .unwrap()
        .to_owned();
    assert_ne!(second, task_id);
    browser
        .eval("document.getElementById('cancel').click(); return true;")
        .await;
    browser
        .wait_for(
            30,
            "cancelled in the page",
            "return document.getElementById('task-status').textContent === 'cancelled';",
        )
        .await;
    let steps_then = browser
        .eval("return document.querySelectorAll('#steps .step').length;")
        .await;
    assert!(
        steps_then.as_u64().unwrap() < 30,
        "stopped early: {steps_then}"
    );
    // It stays stopped: no step comes after the cancel, and the record says cancelled.
    tokio::time::sleep(Duration::from_secs(3)).await;
    assert_eq!(
        browser
            .eval("return document.querySelectorAll('#steps .step').length;")
            .await,
        steps_then
    );
    let record = finished_result(runs.path(), &second).await;
    assert_eq!(
        record.outcome,
        mobileuse_protocol::TaskOutcome::Cancelled,
        "{record:?}"
    );
    assert!(
        record.reason.contains("cancelled by cli/"),
        "{}",
        record.reason
    );

    // A third task, started outside the console (`mobileuse run`): the history lists it
    // running, with a follow button that shows its next steps live and a cancel button that
    // stops it.
    let mut outside = run_instruction(&router, serial, "Wait for the app to load", 30);
    let third = browser
        .wait_for(
            60,
            "the outside task running in the history, with a cancel button",
            &format!(
                "document.getElementById('refresh-runs').click();
                 const row = [...document.querySelectorAll('#runs tbody tr')]
                   .find(r => r.dataset.task !== {task_id:?} && r.dataset.task !== {second:?}
                              && r.querySelector('button.cancel-run'));
                 return row ? row.dataset.task : false;"
            ),
        )
        .await
        .as_str()
        .unwrap()
        .to_owned();
    // Followed once two of its steps are recorded: those come from the record at once, the
    // next ones live.
    within(60, "two steps of the outside task recorded", async {
        while Record::find(runs.path(), &third).map_or(0, |r| r.steps().len()) < 2 {
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    })
    .await;
    browser
        .eval(&format!(
            "document.querySelector('#runs tr[data-task={third:?}] button.follow-run').click(); return true;"
        ))
        .await;
    browser
        .wait_for(
            60,
            "the outside task followed: its id, its recorded steps from step 0, then a live one",
            &format!(
                "const steps = [...document.querySelectorAll('#steps .step')].map(s => s.dataset.step);
                 return document.getElementById('task-id').textContent === {third:?}
                    && document.getElementById('task-status').textContent === 'running'
                    && steps[0] === '0' && steps.length >= 3;"
            ),
        )
        .await;
    browser
        .eval(&format!(
            "document.querySelector('#runs tr[data-task={third:?}] button.cancel-run').click(); return true;"
        ))
        .await;
    browser
        .wait_for(
            30,
            "the followed task cancelled in the page",
            "return document.getElementById('task-status').textContent === 'cancelled';",
        )
        .await;
    let status = within(60, "the outside `mobileuse run` ends", outside.child.wait())
        .await
        .unwrap();
    assert!(!status.success(), "a cancelled run exits non-zero");
    let record = finished_result(runs.path(), &third).await;
    assert_eq!(
        record.outcome,
        mobileuse_protocol::TaskOutcome::Cancelled,
        "{record:?}"
    );

    // Knowledge search from the page, through the explorer's retrieval.
    let found = browser
        .wait_for(
            30,
            "the tip in the knowledge results",
            "document.getElementById('knowledge-q').value = 'create a new note';
             document.querySelector('#knowledge-form button').click();
             const items = [...document.querySelectorAll('#knowledge-results li')];
             return items.length > 0 && items.map(i => i.textContent);",
        )
        .await;
    assert!(found[0].as_str().unwrap().contains(NOTES_TIP), "{found}");
}

/// The result in the record of `task` under `runs`, once the recorder has written it.
async fn finished_result(runs: &Path, task: &str) -> mobileuse_protocol::TaskResult {
    within(30, "the run's result in its record", async {
        loop {
            if let Ok(r) = Record::find(runs, task) {
                if let Some(result) = r.result() {
                    return result.clone();
                }
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    })
    .await
}

const NOTES_TIP: &str = "In Notes, the + button at the bottom right makes a new note";

/// One GET written by hand, the path as it is; the whole reply.
async fn raw_get(base: &str, path: &str, token: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let address = base.trim_start_matches("http://").trim_end_matches('/');
    let mut stream = tokio::net::TcpStream::connect(address).await.unwrap();
    let request = format!(
        "GET {path} HTTP/1.1\r\nHost: {address}\r\nAuthorization: Bearer {token}\r\n\
         Connection: close\r\n\r\n"
    );
    stream.write_all(request.as_bytes()).await.unwrap();
    let mut reply = String::new();
    within(10, "the raw reply", stream.read_to_string(&mut reply))
        .await
        .unwrap();
    reply
}

/// Writes what the window shows to the temp folder, and to `docs/` with
/// `MOBILEUSE_UPDATE_DOCS`.
async fn write_screenshot(browser: &Browser, name: &str) {
    let png = browser.screenshot().await;
    assert!(png.starts_with(b"\x89PNG"));
    let shot = std::env::temp_dir().join(format!("mobileuse-{name}"));
    std::fs::write(&shot, &png).unwrap();
    eprintln!("the console as Chromium shows it: {}", shot.display());
    if std::env::var_os("MOBILEUSE_UPDATE_DOCS").is_some() {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../docs")
            .join(name);
        std::fs::write(docs, &png).unwrap();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_a_token_every_request_needs_it_and_beyond_loopback_there_is_no_console_without_one() {
    let router = Router::start().await;
    let runs = TempDir::new("console-token-runs");
    let token = "0123456789abcdef-secret";
    let (mut console, base) =
        console(&router, runs.path(), &[("MOBILEUSE_CONSOLE_TOKEN", token)]).await;
    let http = reqwest::Client::new();
    let status = |request: reqwest::RequestBuilder| async move {
        let reply = request.send().await.unwrap();
        (reply.status().as_u16(), reply.text().await.unwrap())
    };
    let (code, text) = status(http.get(&base)).await;
    assert_eq!(code, 401, "{text}");
    assert!(text.contains("needs its token"), "{text}");
    let (code, _) = status(http.get(format!("{base}api/runs?token=wrong-{token}"))).await;
    assert_eq!(code, 401);
    let (code, text) = status(http.get(format!("{base}?token={token}"))).await;
    assert_eq!(code, 200);
    assert!(text.contains("MobileUse console"));
    let (code, text) = status(http.get(format!("{base}api/runs")).bearer_auth(token)).await;
    assert_eq!((code, text.as_str()), (200, "[]"));
    // Bad input gets the console's own advice: a phone no bridge serves, a bad theta.
    let start = |form: serde_json::Value| {
        http.post(format!("{base}api/tasks"))
            .bearer_auth(token)
            .json(&form)
    };
    let (code, text) = status(start(
        json!({"instruction": "Open Notes", "device": "nope"}),
    ))
    .await;
    assert_eq!(code, 400, "{text}");
    assert!(text.contains("no bridge serves nope"), "{text}");
    let (code, text) = status(start(
        json!({"instruction": "Open Notes", "device": "nope", "theta": "NaN"}),
    ))
    .await;
    assert_eq!(code, 400, "{text}");
    assert!(text.contains("not a number"), "{text}");
    let (code, text) = status(
        http.get(format!("{base}runs/..%2F..%2Fetc/report"))
            .bearer_auth(token),
    )
    .await;
    assert!(code == 400 || code == 404, "{code} {text}");
    // `..` as a run (sent raw: an HTTP client would normalize it away) is no task id.
    let reply = raw_get(&base, "/runs/%2E%2E/report", token).await;
    assert!(reply.starts_with("HTTP/1.1 400"), "{reply}");
    assert!(reply.contains("names a folder"), "{reply}");
    assert!(console.terminate(5).await.success());

    // Beyond loopback without a token: refused, saying what to do.
    let mut open = Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "console",
            "--listen",
            "0.0.0.0:0",
        ],
    );
    open.wait_for_line("without a token", 30).await;
    let status = within(10, "the console gives up", open.child.wait())
        .await
        .unwrap();
    assert!(!status.success());
}
