//! `mobileuse act` takes an action in the model's own spelling as well as the protocol's
//! (`[x, y]`, `Home`, UI-TARS and AutoGLM calls), read by the operator's parser, against the
//! real stack: router, bridge, adb server, simulated phone.

use mobileuse_e2e::{finish, PhoneRig, Proc, Router};

/// Runs `mobileuse act` and returns whether it exited 0 and what it printed.
async fn act(router: &Router, serial: &str, action: &str) -> (bool, String) {
    let mut proc = Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "act",
            "--device",
            serial,
            action,
        ],
    );
    // Every line, once the output is closed (the readers may still be draining the pipes
    // when the process has exited).
    let (code, lines) = finish(&mut proc, 60).await;
    (code == Some(0), lines.join("\n"))
}

async fn foreground(rig: &PhoneRig) -> String {
    rig.state().await["foreground"]
        .as_str()
        .unwrap_or_default()
        .to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn model_spelled_actions_run_on_the_phone() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;

    let (ok, out) = act(&router, &rig.serial, r#"{"action":"open","text":"Notes"}"#).await;
    assert!(ok, "{out}");
    assert!(foreground(&rig).await.contains("notes"), "Notes is open");

    // The paper's and the model's spelling: `Home`, capitalised.
    let (ok, out) = act(
        &router,
        &rig.serial,
        r#"{"action":"system_button","button":"Home"}"#,
    )
    .await;
    assert!(ok, "{out}");
    assert!(foreground(&rig).await.contains("launcher"), "home screen");

    // AutoGLM's and UI-TARS's calls, coordinates in device pixels.
    let (ok, out) = act(&router, &rig.serial, r#"do(action="Launch", app="Clock")"#).await;
    assert!(ok, "{out}");
    assert!(foreground(&rig).await.contains("clock"), "Clock is open");
    let (ok, out) = act(&router, &rig.serial, "press_back()").await;
    assert!(ok, "{out}");

    // `[x, y]` coordinates: a tap on the screen's centre is executed.
    let (ok, out) = act(
        &router,
        &rig.serial,
        r#"{"action":"click","coordinate":[540,1200]}"#,
    )
    .await;
    assert!(ok, "{out}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn an_unreadable_action_says_what_is_accepted_once() {
    let router = Router::start().await;
    let rig = PhoneRig::start(&router).await;
    let (ok, out) = act(&router, &rig.serial, r#"{"action":"fly","to":"moon"}"#).await;
    assert!(!ok, "refused");
    assert!(
        out.contains("\"fly\" is not an available action") || out.contains("unknown action `fly`"),
        "{out}"
    );
    assert!(
        out.contains("click(start_box="),
        "the accepted spellings are named: {out}"
    );
    assert_eq!(
        out.matches("is not an action").count(),
        1,
        "said once: {out}"
    );
}
