//! The Operator end to end, every part a real process but the model: a Zenoh router, the
//! device bridge, the operator, `mobileuse run`, the simulated phone behind the real adb
//! server, and the scripted model server speaking the OpenAI wire format.

use std::time::Duration;

use mobileuse_e2e::groceries::{groceries_notes, note_steps, run_task, INSTRUCTION};
use mobileuse_e2e::{spawn_operator, within, PhoneRig, Proc, Router};
use mobileuse_protocol::{Role, TaskEventKind};
use mobileuse_test_support::{Script, ScriptEntry, ScriptedModel};

fn operator(router: &Router, model: &ScriptedModel, journal: &std::path::Path) -> Proc {
    spawn_operator(router, &model.base_url(), journal)
}

fn journal_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("mobileuse-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn creates_the_note_and_the_phone_holds_it() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let model = ScriptedModel::start(Script::for_role("operator", note_steps()))
        .await
        .unwrap();
    let journal = journal_dir("note");
    let _operator = operator(&router, &model, &journal);
    router.wait_for_role(Role::Operator).await;

    let mut run = run_task(&router, &rig.serial);
    let status = within(180, "the task", run.child.wait()).await.unwrap();
    assert!(status.success(), "mobileuse run exits 0 on success");

    let notes = groceries_notes(&rig.state().await);
    assert_eq!(notes.len(), 1, "exactly one Groceries note: {notes:?}");
    assert_eq!(
        notes[0]["title"], "Groceries",
        "the pre-filled 'Untitled' was replaced"
    );
    assert_eq!(notes[0]["body"], "milk and eggs");

    // What the model was sent: a screenshot every step, the resized resolution, the history.
    let requests = model.requests_for("operator");
    assert_eq!(requests.len(), 9, "one call per step");
    for r in &requests {
        assert_eq!(r.image_urls().len(), 1, "one screenshot per call");
        // Sent as JPEG (the default `image = "jpeg:80"`), at the screen's own resolution,
        // within the 160 KB a screenshot may cost.
        let url = &r.image_urls()[0];
        let bytes = (url.len() - "data:image/jpeg;base64,".len()) * 3 / 4;
        assert!(bytes <= 160 * 1024, "{bytes} bytes per image");
        let (width, height, _) = mobileuse_e2e::jpeg_sent(url);
        assert_eq!((width, height), (1080, 2400));
        assert!(r.all_text().contains(INSTRUCTION));
        assert!(
            r.all_text().contains("1092x2408"),
            "the prompt states the smart-resized resolution"
        );
    }
    assert!(
        requests[8].all_text().contains("Type the items"),
        "history reaches the prompt"
    );
    let _ = std::fs::remove_dir_all(&journal);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn garbage_from_the_model_is_asked_again_and_never_executed() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let mut entries = vec![
        ScriptEntry::reply("I will open the notes app now, I think."),
        ScriptEntry::garbage("<html>502 Bad Gateway</html>"),
    ];
    entries.extend(note_steps());
    let model = ScriptedModel::start(Script::for_role("operator", entries))
        .await
        .unwrap();
    let journal = journal_dir("garbage");
    let _operator = operator(&router, &model, &journal);
    router.wait_for_role(Role::Operator).await;

    let mut run = run_task(&router, &rig.serial);
    let status = within(180, "the task", run.child.wait()).await.unwrap();
    assert!(status.success(), "the task still succeeds");
    let notes = groceries_notes(&rig.state().await);
    assert_eq!(notes.len(), 1);
    assert_eq!(notes[0]["body"], "milk and eggs");

    let requests = model.requests_for("operator");
    assert_eq!(
        requests.len(),
        11,
        "9 steps + a re-ask after the reply without a tool call + a retry of the garbage"
    );
    let reask = requests[1].all_text();
    assert!(
        reask.contains("tool_call"),
        "the re-ask tells the model what was wrong: {reask}"
    );
    let _ = std::fs::remove_dir_all(&journal);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn an_operator_killed_mid_action_resumes_without_acting_twice() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    // The first operator dies in step 4 (typing the title) after journaling its plan; the
    // second resumes that plan, so the script has each step's reply once.
    let model = ScriptedModel::start(Script::for_role("operator", note_steps()))
        .await
        .unwrap();
    let journal = journal_dir("resume");
    let mut first = operator(&router, &model, &journal);
    router.wait_for_role(Role::Operator).await;

    let mut run = kill_operator_in_step_4(&router, &rig, &mut first).await;
    rig.adb.shell(&rig.serial, "simctl fault clear").await;

    // Each operator instance keeps its own folder of task journals.
    let journal_text = std::fs::read_to_string(
        std::fs::read_dir(journal.join("operator-e2e"))
            .unwrap()
            .flatten()
            .next()
            .unwrap()
            .path(),
    )
    .unwrap();
    let last = journal_text.lines().last().unwrap();
    assert!(
        last.contains("\"planned\""),
        "killed between planning and finishing step 4: {last}"
    );

    let _second = operator(&router, &model, &journal);
    run.wait_for_line("resuming from step 4", 60).await;
    let status = within(180, "the resumed task", run.child.wait())
        .await
        .unwrap();
    assert!(status.success(), "the task finishes after the restart");
    let notes = groceries_notes(&rig.state().await);
    assert_eq!(notes.len(), 1, "one note: {notes:?}");
    assert_eq!(
        notes[0]["title"], "Groceries",
        "the title was typed exactly once"
    );
    assert_eq!(notes[0]["body"], "milk and eggs");
    let _ = std::fs::remove_dir_all(&journal);
}

/// Exactly-once across a bridge restart: the operator dies while its typing action is in
/// flight, the bridge dies right after executing it; both come back, the operator re-sends
/// the journaled action id, and the restarted bridge answers from its record instead of
/// typing again.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_bridge_and_an_operator_killed_mid_action_still_type_the_title_once() {
    let router = Router::start().await;
    let mut rig = PhoneRig::start(&router).await;
    let model = ScriptedModel::start(Script::for_role("operator", note_steps()))
        .await
        .unwrap();
    let journal = journal_dir("bridge-restart");
    let mut first = operator(&router, &model, &journal);
    router.wait_for_role(Role::Operator).await;
    let mut run = kill_operator_in_step_4(&router, &rig, &mut first).await;
    // The bridge finishes the typing it was doing, records it, and is killed.
    within(60, "the bridge executes the typing", async {
        while !rig
            .bridge
            .wait_for_line("executed", 60)
            .await
            .contains("\"type\"")
        {}
    })
    .await;
    rig.adb.shell(&rig.serial, "simctl fault clear").await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    rig.restart_bridge(&router).await;

    let mut second = operator(&router, &model, &journal);
    run.wait_for_line("resuming from step 4", 60).await;
    second
        .wait_for_line("the bridge had executed this action already", 60)
        .await;
    let status = within(180, "the resumed task", run.child.wait())
        .await
        .unwrap();
    assert!(status.success(), "the task finishes after both restarts");
    let notes = groceries_notes(&rig.state().await);
    assert_eq!(notes.len(), 1, "one note: {notes:?}");
    assert_eq!(
        notes[0]["title"], "Groceries",
        "the title was typed exactly once across the bridge's restart"
    );
    let _ = std::fs::remove_dir_all(&journal);
}

/// Starts the Groceries task on `first` and SIGKILLs that operator while step 4 (typing the
/// title) is in flight: when the step starts the phone is slowed (`simctl fault delay`, left
/// on for the caller to clear), so the action is still running when the operator dies.
/// Returns the task's `mobileuse run`.
async fn kill_operator_in_step_4(router: &Router, rig: &PhoneRig, first: &mut Proc) -> Proc {
    let events = router.task_events("watcher").await;
    let run = run_task(router, &rig.serial);
    events
        .first(120, "step 4 starts", |e| {
            matches!(e.event, TaskEventKind::StepStarted { step: 4 }).then_some(())
        })
        .await;
    rig.adb.shell(&rig.serial, "simctl fault delay 1500").await;
    tokio::time::sleep(Duration::from_millis(2500)).await;
    assert!(
        mobileuse_runtime::process::kill(first.pid()),
        "SIGKILL the operator"
    );
    let _ = within(10, "the operator dies", first.child.wait()).await;
    run
}
