//! The command line fails fast and says things once: every command that needs the router
//! gives up after `--wait` (default 10 s) with one error line that says how to start one,
//! and no Zenoh warnings; Ctrl-C exits 130; an error is printed once.

use std::time::{Duration, Instant};

use mobileuse_e2e::{finish, free_port, knowledge, PhoneRig, Proc, Router, TempDir};

fn error_lines(lines: &[String]) -> Vec<&String> {
    lines.iter().filter(|l| l.starts_with("error:")).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_without_a_router_give_up_within_the_wait() {
    let nothing = format!("tcp/127.0.0.1:{}", free_port());
    let shot = TempDir::new("cli-shot");
    let shot = shot.path().join("s.png");
    let commands: Vec<Vec<&str>> = vec![
        vec!["devices"],
        vec![
            "act",
            "--device",
            "emulator-5554",
            r#"{"action":"wait","time_ms":1}"#,
        ],
        vec![
            "screenshot",
            "--device",
            "emulator-5554",
            "-o",
            shot.to_str().unwrap(),
        ],
        vec!["monitor"],
        vec!["run", "Open the clock"],
        vec!["cancel", "t-1"],
        vec!["follow", "t-1"],
        vec!["explore", "--device", "emulator-5554", "--app", "Clock"],
        vec!["knowledge", "search", "--bus", "alarm"],
    ];
    let started = Instant::now();
    let mut procs: Vec<Proc> = commands
        .iter()
        .map(|command| {
            let mut args = vec!["--connect", nothing.as_str()];
            args.extend(command);
            Proc::spawn("mobileuse", &args)
        })
        .collect();
    for (command, proc) in commands.iter().zip(&mut procs) {
        let (code, lines) = finish(proc, 13).await;
        let elapsed = started.elapsed();
        assert!(
            elapsed < Duration::from_secs(12),
            "{command:?} took {elapsed:?}"
        );
        assert_eq!(code, Some(1), "{command:?}: {lines:#?}");
        let errors = error_lines(&lines);
        assert_eq!(errors.len(), 1, "{command:?}: {lines:#?}");
        assert!(
            errors[0].contains("no Zenoh router answered") && errors[0].contains("`mobileuse up`"),
            "{command:?}: {}",
            errors[0]
        );
        assert!(
            !lines
                .iter()
                .any(|l| l.contains("WARN") || l.contains("zenoh")),
            "{command:?} printed Zenoh's chatter: {lines:#?}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ctrl_c_exits_130() {
    // While waiting for a router that is not there...
    let nothing = format!("tcp/127.0.0.1:{}", free_port());
    let mut waiting = Proc::spawn("mobileuse", &["--connect", &nothing, "devices"]);
    tokio::time::sleep(Duration::from_millis(1500)).await;
    mobileuse_runtime::process::interrupt(waiting.pid());
    let (code, lines) = finish(&mut waiting, 3).await;
    assert_eq!(code, Some(130), "{lines:#?}");

    // ... and while watching one.
    let router = Router::start().await;
    let mut monitor = Proc::spawn("mobileuse", &["--connect", &router.endpoint, "monitor"]);
    monitor.wait_for_line("watching", 15).await;
    mobileuse_runtime::process::interrupt(monitor.pid());
    let (code, lines) = finish(&mut monitor, 5).await;
    assert_eq!(code, Some(130), "{lines:#?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_error_is_printed_once() {
    // Refused before anything starts: an empty instruction, `--sim` without a model.
    for (instruction, error) in [
        ("", "error: the instruction is empty"),
        ("Open the clock", "error: no model configured"),
    ] {
        let mut run = Proc::spawn("mobileuse", &["run", "--sim", instruction]);
        let (code, lines) = finish(&mut run, 20).await;
        assert_eq!(code, Some(1));
        assert_eq!(lines.len(), 1, "{lines:#?}");
        assert!(lines[0].starts_with(error), "{lines:#?}");
    }

    // A broken import file is named, once.
    let dir = TempDir::new("cli-import");
    let broken = dir.path().join("broken-tips.json");
    std::fs::write(&broken, "{\"Notes\": ").unwrap();
    let db = dir.path().join("k.sqlite");
    let mut import = knowledge(&db, &["import", broken.to_str().unwrap()]);
    let (code, lines) = finish(&mut import, 20).await;
    assert_eq!(code, Some(1));
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert_eq!(
        lines[0].matches("broken-tips.json").count(),
        1,
        "{lines:#?}"
    );

    // An operator without a model refuses the task; its reason comes through the operator
    // pool's error chain, and is said once.
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let journal = TempDir::new("cli-journal");
    let _operator = Proc::spawn(
        "mobileuse-operator",
        &[
            "--connect",
            &router.endpoint,
            "--journal-dir",
            journal.path().to_str().unwrap(),
        ],
    );
    router
        .wait_for_role(mobileuse_protocol::Role::Operator)
        .await;
    let mut run = Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "run",
            "--device",
            &rig.serial,
            "Open the clock",
        ],
    );
    let (code, lines) = finish(&mut run, 60).await;
    assert_eq!(code, Some(1));
    let errors = error_lines(&lines);
    assert_eq!(errors.len(), 1, "{lines:#?}");
    assert_eq!(
        errors[0].matches("no model configured").count(),
        1,
        "{}",
        errors[0]
    );
}
