//! Run records end to end: the Groceries task on the simulated phone through the real stack
//! (router, bridge, operator, recorder, `mobileuse run`), the recorder SIGKILLed mid-run and
//! started again; the record is complete. Its HTML report opened in headless Chromium with
//! the network off; `mobileuse replay` of it on a fresh phone and on a changed one.

use std::path::{Path, PathBuf};
use std::time::Duration;

use mobileuse_e2e::groceries::{groceries_notes, run_task, slow_groceries_model, INSTRUCTION};
use mobileuse_e2e::webdriver::{missing_browser, Browser};
use mobileuse_e2e::{
    finish, spawn_operator, spawn_recorder, within, PhoneRig, Proc, Router, TaskEvents, TempDir,
};
use mobileuse_protocol::{
    Action, ReflectionLevel, Role, RunItem, StepExecution, TaskEventKind, TaskOutcome,
};
use mobileuse_recorder::record::Record;

/// The one record under `runs`, once it holds the finished task with `steps` step records.
async fn finished_record(runs: &Path, steps: usize) -> Record {
    within(60, "the record is complete", async {
        loop {
            if let Some(r) = Record::list(runs).unwrap().pop() {
                if r.result().is_some() && r.steps().len() == steps && r.calls().len() >= steps {
                    return r;
                }
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    })
    .await
}

/// Waits for the operator to announce `StepFinished { step }`.
async fn step_finished(events: &TaskEvents, step: u32) {
    events
        .first(120, "a step finishes", |e| {
            (e.event == TaskEventKind::StepFinished { step }).then_some(())
        })
        .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_recorder_killed_mid_run_still_leaves_a_whole_record_a_report_and_a_replay() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    // Each reply takes a while, so the run is still going when the recorder dies.
    let model = slow_groceries_model(300).await;
    let runs = TempDir::new("runs");
    let journal = TempDir::new("journal");
    let mut first = spawn_recorder(&router, runs.path());
    router.wait_for_role(Role::Recorder).await;
    let _operator = spawn_operator(&router, &model.base_url(), journal.path());
    router.wait_for_role(Role::Operator).await;

    let events = router.task_events("watcher").await;
    let mut run = run_task(&router, &rig.serial);
    step_finished(&events, 2).await;
    assert!(
        mobileuse_runtime::process::kill(first.pid()),
        "SIGKILL the recorder"
    );
    let _ = within(10, "the recorder dies", first.child.wait()).await;
    step_finished(&events, 5).await;
    let _second = spawn_recorder(&router, runs.path());
    let status = within(180, "the task", run.child.wait()).await.unwrap();
    assert!(status.success(), "mobileuse run exits 0 on success");

    let record = finished_record(runs.path(), 9).await;
    check_record(&record);
    let html = report(&record, runs.path()).await;
    match missing_browser() {
        None => check_in_browser(&record, &html).await,
        Some(why) if std::env::var_os("CI").is_some() => panic!("CI needs a browser: {why}"),
        Some(why) => eprintln!("SKIPPED the browser part of this test: {why}"),
    }
    replay_on_fresh_and_changed_phones(&router, &record, runs.path()).await;
    runs_commands(&record, runs.path()).await;
}

/// What `mobileuse runs --runs-dir DIR ARGS` printed; it must succeed.
async fn runs_output(runs: &Path, args: &[&str]) -> String {
    let mut command = vec!["runs", "--runs-dir", runs.to_str().unwrap()];
    command.extend_from_slice(args);
    mobileuse_output(&command).await
}

/// What `mobileuse ARGS` printed; it must succeed.
async fn mobileuse_output(args: &[&str]) -> String {
    let mut p = Proc::spawn("mobileuse", args);
    let (code, lines) = finish(&mut p, 30).await;
    assert_eq!(code, Some(0), "mobileuse {args:?}: {lines:?}");
    lines.join("\n")
}

/// `mobileuse runs list|show|rm`, and what each printed.
async fn runs_commands(record: &Record, runs: &Path) {
    let list = runs_output(runs, &["list"]).await;
    assert!(
        list.contains(&record.name) && list.contains("success") && list.contains("9 steps"),
        "{list}"
    );
    // Without --runs-dir: where the config file sends the recorder (`[recorder] runs_dir`),
    // and --runs-dir still wins over it.
    let config_dir = TempDir::new("config");
    let config = config_dir.path().join("mobileuse.toml");
    std::fs::write(&config, format!("[recorder]\nruns_dir = {runs:?}\n")).unwrap();
    let config = config.to_str().unwrap();
    let listed = mobileuse_output(&["--config", config, "runs", "list"]).await;
    assert!(listed.contains(&record.name), "{listed}");
    let empty = TempDir::new("no-runs");
    let elsewhere = mobileuse_output(&[
        "--config",
        config,
        "runs",
        "--runs-dir",
        empty.path().to_str().unwrap(),
        "list",
    ])
    .await;
    assert!(
        !elsewhere.contains(&record.name) && elsewhere.contains("no run records"),
        "{elsewhere}"
    );
    let show = runs_output(runs, &["show", &record.name]).await;
    assert!(
        show.contains("step 8: Finish") && show.contains("model call 8: operator"),
        "{show}"
    );
    runs_output(runs, &["rm", &record.name]).await;
    assert!(!record.dir.exists(), "runs rm deleted the record");
}

/// Every step, outcome, frame and model call is in the record, nothing twice.
fn check_record(record: &Record) {
    let request = record.request.as_ref().expect("run.json");
    assert_eq!(request.instruction, INSTRUCTION);
    assert_eq!(record.result().unwrap().outcome, TaskOutcome::Success);
    let views = record.steps();
    assert_eq!(views.len(), 9, "9 steps");
    for (n, view) in views.iter().enumerate() {
        assert_eq!(view.step, n as u32);
        let step = view
            .record
            .unwrap_or_else(|| panic!("step {n} has its step record"));
        let outcome = view
            .outcome
            .unwrap_or_else(|| panic!("step {n} has its outcome"));
        assert_eq!(outcome.action_id, step.action_id);
        assert!(
            !outcome.model_action.is_empty(),
            "the model's own action is kept"
        );
        for frame in [&outcome.frame_before, &outcome.frame_after] {
            let png = record.frame_png(&frame.frame_id);
            assert!(
                png.is_some_and(|p| p.starts_with(b"\x89PNG")),
                "step {n} frame {}",
                frame.frame_id
            );
        }
        if step.action.runs_on_device() {
            assert_eq!(step.execution, StepExecution::Executed);
            assert!(
                outcome.timings.act_ms > 0 && outcome.timings.model_ms >= 300,
                "{:?}",
                outcome.timings
            );
        }
        // No reflector runs here: each decision is recorded as skipped, with why.
        let levels: Vec<_> = view.reflections.iter().map(|r| r.level).collect();
        if step.action.runs_on_device() {
            assert!(
                levels.contains(&ReflectionLevel::Action),
                "step {n}: {levels:?}"
            );
        }
        if n == 8 {
            assert!(
                levels.contains(&ReflectionLevel::Global),
                "the terminate's check: {levels:?}"
            );
        }
        assert!(view.progress.is_some(), "step {n}'s progress record");
    }
    let calls = record.calls();
    assert_eq!(calls.len(), 9, "one operator call per step");
    for (n, call) in calls.iter().enumerate() {
        assert_eq!(
            (call.seq, call.step, call.role),
            (n as u32, n as u32, Role::Operator)
        );
        assert!(call.call.prompt.contains(INSTRUCTION) && call.call.prompt.contains("[image]"));
        assert!(
            !call.call.prompt.contains("base64"),
            "no image data in the prompt text"
        );
        assert!(call.call.reply.contains("tool_call") && call.call.latency_ms >= 300);
        assert!(call.call.prompt_tokens > 0);
    }
    let lines = std::fs::read_to_string(record.dir.join("records.jsonl")).unwrap();
    assert_eq!(
        lines.lines().count(),
        record.lines.len(),
        "every line reads"
    );
    let steps = record
        .items()
        .filter(|i| matches!(i, RunItem::Step(_)))
        .count();
    assert_eq!(steps, 9, "no step recorded twice");
}

/// `mobileuse report` of the record: one self-contained file.
async fn report(record: &Record, runs: &Path) -> PathBuf {
    let out = runs.join("report.html");
    let html = write_report(&[&record.name], runs, &out).await;
    assert_eq!(html.matches("<section class=\"step\"").count(), 9);
    for external in ["http://", "https://", "//cdn", "<script", "<link"] {
        assert!(!html.contains(external), "the report names {external}");
    }
    // Two runs side by side (here the same one twice): two columns of 9 cards.
    let both = write_report(&[&record.name, &record.name], runs, &runs.join("ab.html")).await;
    assert!(both.contains("class=\"runs two\""));
    assert_eq!(both.matches("<section class=\"step\"").count(), 18);
    out
}

/// `mobileuse report RUNS.. -o out`; the HTML it wrote.
async fn write_report(names: &[&str], runs: &Path, out: &Path) -> String {
    let mut args = vec!["report"];
    args.extend_from_slice(names);
    args.extend([
        "--runs-dir",
        runs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let mut p = Proc::spawn("mobileuse", &args);
    let status = within(60, "report", p.child.wait()).await.unwrap();
    assert!(status.success(), "mobileuse report {names:?}");
    std::fs::read_to_string(out).unwrap()
}

/// The page in headless Chromium with the network off: 9 step cards with loaded images, the
/// tap markers on the recorded pixels; a PNG of the page is written.
async fn check_in_browser(record: &Record, html: &Path) {
    let browser = Browser::start().await;
    browser.open(html).await;
    let page = browser
        .eval(
            "return {steps: [...document.querySelectorAll('section.step')].map(s => ({
                step: +s.dataset.step,
                images: [...s.querySelectorAll('img.frame')].map(i => i.complete && i.naturalWidth > 0),
                taps: [...s.querySelectorAll('figure.before circle.tap')].map(c => {
                    const img = c.closest('figure').querySelector('img').getBoundingClientRect();
                    const r = c.getBoundingClientRect();
                    return {cx: +c.getAttribute('cx'), cy: +c.getAttribute('cy'),
                        x: (r.left + r.width / 2 - img.left) / img.width,
                        y: (r.top + r.height / 2 - img.top) / img.height};
                }),
            })),
            resources: performance.getEntriesByType('resource').map(e => e.name)};",
        )
        .await;
    let steps = page["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), 9, "9 step cards: {page}");
    let mut taps = 0;
    for (view, card) in record.steps().iter().zip(steps) {
        let images = card["images"].as_array().unwrap();
        assert!(
            !images.is_empty() && images.iter().all(|i| i == true),
            "step {} images load: {card}",
            view.step
        );
        let outcome = view.outcome.unwrap();
        let (w, h) = (
            outcome.frame_before.width as f64,
            outcome.frame_before.height as f64,
        );
        if let Action::Click { coordinate } = view.record.unwrap().action {
            let tap = &card["taps"][0];
            assert_eq!(
                (tap["cx"].as_i64(), tap["cy"].as_i64()),
                (Some(coordinate.x.into()), Some(coordinate.y.into()))
            );
            let (x, y) = (
                tap["x"].as_f64().unwrap() * w,
                tap["y"].as_f64().unwrap() * h,
            );
            assert!((x - coordinate.x as f64).abs() < 4.0 && (y - coordinate.y as f64).abs() < 4.0,
                "step {}: the marker is drawn at ({x:.0}, {y:.0}) on the screenshot, the tap was at {coordinate:?}", view.step);
            taps += 1;
        }
    }
    assert_eq!(taps, 4, "four taps in the Groceries run");
    let fetched = page["resources"].as_array().unwrap();
    assert!(
        fetched.iter().all(|r| r
            .as_str()
            .is_some_and(|u| u.starts_with("data:") || u.starts_with("file:"))),
        "{fetched:?}"
    );
    let png = browser.screenshot().await;
    assert!(png.starts_with(b"\x89PNG"));
    let shot = std::env::temp_dir().join("mobileuse-report.png");
    std::fs::write(&shot, &png).unwrap();
    eprintln!("the report page as Chromium shows it: {}", shot.display());
    if std::env::var_os("MOBILEUSE_UPDATE_DOCS").is_some() {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/report.png");
        std::fs::write(docs, &png).unwrap();
    }
}

/// `mobileuse replay` makes the note again on a fresh phone, and stops at the first step on
/// a phone whose Notes app holds other notes.
async fn replay_on_fresh_and_changed_phones(router: &Router, record: &Record, runs: &Path) {
    let replay = |serial: &str| {
        Proc::spawn(
            "mobileuse",
            &[
                "--connect",
                &router.endpoint,
                "replay",
                &record.name,
                "--device",
                serial,
                "--runs-dir",
                runs.to_str().unwrap(),
            ],
        )
    };
    let fresh = PhoneRig::start(router).await;
    let mut p = replay(&fresh.serial);
    assert!(
        within(120, "replay", p.child.wait())
            .await
            .unwrap()
            .success(),
        "the replay matches"
    );
    let notes = groceries_notes(&fresh.state().await);
    assert_eq!(notes.len(), 1, "the replay made the note: {notes:?}");
    assert_eq!(notes[0]["body"], "milk and eggs");

    let changed = PhoneRig::start(router).await;
    let state = runs.join("changed-state.json");
    std::fs::write(
        &state,
        r#"{"notes": [{"title": "Old list", "body": "bread"}]}"#,
    )
    .unwrap();
    let loaded = changed
        .adb
        .shell(&changed.serial, &format!("simctl load {}", state.display()))
        .await;
    assert!(loaded.contains("loaded"), "{loaded}");
    let mut p = replay(&changed.serial);
    let line = p.wait_for_line("replay stopped at step", 120).await;
    assert!(line.contains("step 0") && line.contains("open"), "{line}");
    let status = within(30, "replay exits", p.child.wait()).await.unwrap();
    assert!(!status.success(), "a divergent replay exits non-zero");
    assert!(
        groceries_notes(&changed.state().await).is_empty(),
        "stopped before making a note"
    );
}
