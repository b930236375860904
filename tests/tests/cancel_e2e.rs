//! `mobileuse follow TASK_ID` and `mobileuse cancel TASK_ID` through the real stack: the
//! Groceries task on the simulated phone (router, bridge, operator, `mobileuse run`), followed
//! from a second terminal by id alone, then cancelled by id alone; both the run and the
//! follower end cancelled and no step starts after it. Cancelling it again, or following or
//! cancelling a task no operator knows, fails with advice.

use std::time::Duration;

use mobileuse_e2e::groceries::{run_task, slow_groceries_model};
use mobileuse_e2e::{
    finish, spawn_operator, spawn_recorder, within, PhoneRig, Proc, Router, TempDir,
};
use mobileuse_protocol::{Role, TaskEventKind, TaskId, TaskOutcome};

/// `mobileuse cancel ID` against `router`: its exit code and what it printed.
async fn cancel(router: &Router, id: &str) -> (Option<i32>, String) {
    let mut p = Proc::spawn("mobileuse", &["--connect", &router.endpoint, "cancel", id]);
    let (code, lines) = finish(&mut p, 30).await;
    (code, lines.join("\n"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_running_task_is_followed_and_cancelled_by_its_id_alone() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    // Slow replies: the task is still running when it is cancelled.
    let model = slow_groceries_model(700).await;
    let journal = TempDir::new("journal");
    let runs = TempDir::new("runs");
    let _recorder = spawn_recorder(&router, runs.path());
    router.wait_for_role(Role::Recorder).await;
    let _operator = spawn_operator(&router, &model.base_url(), journal.path());
    router.wait_for_role(Role::Operator).await;
    let events = router.task_events("watcher").await;

    let mut run = run_task(&router, &rig.serial);
    let task_id: TaskId = events
        .first(120, "step 1 finishes", |e| {
            (e.event == TaskEventKind::StepFinished { step: 1 }).then(|| e.task_id.clone())
        })
        .await;

    // A second terminal follows it by id: it finds the operator, shows the steps so far from
    // the run record (step 0 was over before it started), then the next ones live.
    let mut follower = Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "follow",
            "--runs-dir",
            runs.path().to_str().unwrap(),
            task_id.as_str(),
        ],
    );
    let mut shown = Vec::new();
    within(60, "the follower shows step 0, then a later step", async {
        loop {
            let line = follower.lines.recv().await.expect("the follower's output");
            // `step   N  ACTION ...`, one line a step.
            if let Some(n) = line
                .trim_start()
                .strip_prefix("step ")
                .and_then(|rest| rest.split_whitespace().next()?.parse::<u32>().ok())
            {
                shown.push(n);
            }
            if shown.iter().any(|n| *n >= 3) {
                return;
            }
        }
    })
    .await;
    assert_eq!(
        shown.first(),
        Some(&0),
        "the recorded steps first: {shown:?}"
    );
    let mut once = shown.clone();
    once.dedup();
    assert_eq!(once, shown, "each step shown once: {shown:?}");

    // The last step begun before the cancel; one more may begin while it is on its way.
    let mut begun = 1;
    while let Ok(Some((_, Ok(event)))) =
        tokio::time::timeout(Duration::from_millis(10), events.recv()).await
    {
        if let TaskEventKind::StepStarted { step } = event.body.event {
            begun = begun.max(step);
        }
    }
    let (code, said) = cancel(&router, task_id.as_str()).await;
    assert_eq!(code, Some(0), "{said}");
    assert!(
        said.contains(&format!("task {task_id}")) && said.contains("is cancelling it"),
        "{said}"
    );

    // The run ends cancelled, and nothing starts after the finish.
    let (code, lines) = finish(&mut run, 60).await;
    assert_ne!(code, Some(0), "a cancelled run is not a success: {lines:?}");
    let ended = within(30, "the task's Finished event", async {
        loop {
            let (_, event) = events.recv().await.expect("events");
            let event = event.unwrap().body;
            if event.task_id != task_id {
                continue;
            }
            match event.event {
                TaskEventKind::Finished { result } => return (result.outcome, result.reason),
                TaskEventKind::StepStarted { step } => {
                    assert!(
                        step <= begun + 1,
                        "step {step} began after the cancel (at {begun})"
                    )
                }
                _ => {}
            }
        }
    })
    .await;
    assert_eq!(ended.0, TaskOutcome::Cancelled, "{ended:?}");
    assert!(ended.1.contains("cancelled by cli/"), "{ended:?}");
    tokio::time::sleep(Duration::from_millis(500)).await;
    while let Ok(Some((_, Ok(event)))) =
        tokio::time::timeout(Duration::from_millis(50), events.recv()).await
    {
        assert!(
            !matches!(event.body.event, TaskEventKind::StepStarted { .. }),
            "a step started after the task was cancelled: {:?}",
            event.body
        );
    }

    let (code, lines) = finish(&mut follower, 30).await;
    assert_eq!(code, Some(1), "the follower ends with the task: {lines:?}");
    assert!(lines.iter().any(|l| l.contains("cancelled")), "{lines:?}");

    // Again: nobody runs it now.
    let (code, said) = cancel(&router, task_id.as_str()).await;
    assert_eq!(code, Some(1), "{said}");
    assert!(
        said.contains("no operator is running task") && said.contains("runs show"),
        "{said}"
    );
    let (code, said) = cancel(&router, "never-submitted").await;
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("(asked 1)"), "{said}");
    let mut unknown = Proc::spawn(
        "mobileuse",
        &["--connect", &router.endpoint, "follow", "never-submitted"],
    );
    let (code, lines) = finish(&mut unknown, 30).await;
    assert_eq!(code, Some(1), "{lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("no operator knows task never-submitted")),
        "{lines:?}"
    );
    // Not a task id at all: refused before the bus.
    let (code, said) = cancel(&router, "a/b").await;
    assert_eq!(code, Some(2), "{said}");
}
