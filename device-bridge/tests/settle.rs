//! The settle after an action, against a simulated phone with animations on (screen
//! transitions, a loading spinner, a blinking caret), through the real adb server: the
//! after-frame is never a mid-transition frame, a spinner or a caret does not hold the
//! settle until its cap, and a still screen costs two captures and one short pause.

mod common;

use std::time::Duration;

use common::{assert_executed, center_of, Rig, STEP};
use mobileuse_device_bridge::config::SpinnerPolicy;
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionRequest, DeviceSerial, ImageFormat, SettleOptions,
    SettleReport, SystemButton,
};
use simphone::phone::state::Screen;
use simphone::phone::Animations;
use simphone::{PhoneConfig, SimPhone, SimPhoneConfig};

const TRANSITION_MS: u32 = 300;
/// The operator's cap (`SettleOptions::default`).
const CAP_MS: u32 = 3000;

async fn animated_phone() -> SimPhone {
    let config = SimPhoneConfig {
        phone: PhoneConfig {
            animations: Animations {
                on: true,
                transition_ms: TRANSITION_MS,
            },
            ..PhoneConfig::default()
        },
        ..SimPhoneConfig::default()
    };
    SimPhone::spawn(config).await.expect("simphone")
}

/// Acts with the operator's settle options.
async fn act(rig: &Rig, serial: &str, action: Action) -> (ActionOutcome, SettleReport) {
    let serial = DeviceSerial::new(serial).unwrap();
    let request = ActionRequest {
        action_id: ActionId::random(),
        action,
        settle: SettleOptions::default(),
        then_encode: None,
    };
    let outcome = rig
        .bus
        .query::<ActionRequest, ActionOutcome>(&rig.bus.keys().act(&serial), request, STEP)
        .await
        .expect("act reply")
        .body;
    assert_executed(&outcome);
    let report = outcome.settle.clone().expect("a settle report");
    (outcome, report)
}

async fn click(rig: &Rig, phone: &SimPhone, id: &str) -> (ActionOutcome, SettleReport) {
    let coordinate = center_of(phone, id);
    act(rig, &phone.serial(), Action::Click { coordinate }).await
}

/// The after-frame's pixels, as the bridge serves them.
async fn after_pixels(rig: &Rig, serial: &str, outcome: &ActionOutcome) -> Vec<u8> {
    let png = rig.frame(serial, outcome, ImageFormat::Png, None).await;
    image::load_from_memory(&png.bytes)
        .expect("png")
        .to_rgba8()
        .into_raw()
}

/// What the phone shows once everything has stopped moving.
async fn still_pixels(phone: &SimPhone) -> Vec<u8> {
    tokio::time::sleep(Duration::from_millis(u64::from(TRANSITION_MS) * 2)).await;
    phone.with_phone(|p| p.frame().expect("frame").rgba.clone())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn after_a_transition_the_frame_is_the_final_screen_never_a_mid_transition_one() {
    let phone = animated_phone().await;
    let serial = phone.serial();
    let rig = Rig::start("settle1", &[&phone], |_| {}).await;
    let open = Action::Open {
        text: "Settings".into(),
    };
    let (o, _) = act(&rig, &serial, open).await;
    assert_eq!(
        after_pixels(&rig, &serial, &o).await,
        still_pixels(&phone).await
    );
    for round in 0..3 {
        // Into the Internet page and back: a 300 ms slide each way.
        for step in ["in", "back"] {
            let (o, report) = if step == "in" {
                click(&rig, &phone, "internet").await
            } else {
                let back = Action::SystemButton {
                    button: SystemButton::Back,
                };
                act(&rig, &serial, back).await
            };
            eprintln!(
                "transition {round} {step}: execute {} ms, settle {} ms ({} ms waiting, {} captures)",
                o.execute_ms, o.settle_ms, report.wait_ms, report.captures
            );
            assert!(report.stable, "{o:?}");
            // The slide starts when the phone takes the touch, during the action.
            assert!(
                o.execute_ms + o.settle_ms >= TRANSITION_MS,
                "settled before the transition ended: {o:?}"
            );
            assert!(o.settle_ms >= TRANSITION_MS / 2, "{o:?}");
            assert!(o.settle_ms < CAP_MS / 2, "well under the cap: {o:?}");
            assert!(
                report.captures >= 3 && report.wait_ms < o.settle_ms,
                "{o:?}"
            );
            let after = after_pixels(&rig, &serial, &o).await;
            assert!(
                after == still_pixels(&phone).await,
                "round {round} {step}: the after-frame is not the final screen"
            );
        }
    }
    rig.stop().await;
    phone.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_loading_spinner_does_not_hold_the_settle_until_its_cap() {
    let phone = animated_phone().await;
    let serial = phone.serial();
    phone
        .load_state_json(r#"{"distractions":{"slow":{"com.simphone.notes":100000}}}"#)
        .expect("state");
    let rig = Rig::start("settle2", &[&phone], |_| {}).await;
    let open = Action::Open {
        text: "Notes".into(),
    };
    let (o, report) = act(&rig, &serial, open.clone()).await;
    eprintln!(
        "spinner, ignored: settle {} ms ({} ms waiting, {} captures)",
        o.settle_ms, report.wait_ms, report.captures
    );
    assert!(matches!(
        phone.state().ui.stack.last(),
        Some(Screen::Loading { .. })
    ));
    assert!(report.stable, "{o:?}");
    assert!(
        o.settle_ms < CAP_MS / 2,
        "returned long before the cap: {o:?}"
    );
    rig.stop().await;

    // The same spinner with `--settle-spinner wait` holds the settle to its cap: it really
    // keeps changing.
    let rig = Rig::start("settle3", &[&phone], |c| {
        c.settle_spinner = SpinnerPolicy::Wait
    })
    .await;
    let home = Action::SystemButton {
        button: SystemButton::Home,
    };
    act(&rig, &serial, home).await;
    let (o, report) = act(&rig, &serial, open).await;
    eprintln!(
        "spinner, waited for: settle {} ms ({} ms waiting, {} captures)",
        o.settle_ms, report.wait_ms, report.captures
    );
    assert!(!report.stable && o.settle_ms >= CAP_MS, "{o:?}");
    rig.stop().await;
    phone.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_blinking_caret_does_not_hold_the_settle() {
    let phone = animated_phone().await;
    let serial = phone.serial();
    let rig = Rig::start("settle4", &[&phone], |_| {}).await;
    act(
        &rig,
        &serial,
        Action::Open {
            text: "Notes".into(),
        },
    )
    .await;
    click(&rig, &phone, "fab").await;
    click(&rig, &phone, "title_input").await;
    assert!(phone.state().keyboard_visible);
    let mut settles = Vec::new();
    // Over 3 s the caret blinks six times; every settle returns at its first agreement.
    for _ in 0..12 {
        let (o, report) = click(&rig, &phone, "title_input").await;
        assert!(report.stable, "{o:?}");
        settles.push((o.settle_ms, report.captures));
        tokio::time::sleep(Duration::from_millis(150)).await;
    }
    eprintln!("caret: (settle ms, captures) {settles:?}");
    assert!(
        settles
            .iter()
            .all(|&(ms, captures)| ms < 500 && captures <= 3),
        "{settles:?}"
    );
    rig.stop().await;
    phone.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_still_screen_settles_in_two_captures_and_one_short_pause() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("settle5", &[&phone], |_| {}).await;
    act(
        &rig,
        &serial,
        Action::Open {
            text: "Settings".into(),
        },
    )
    .await;
    let mut settle_ms = Vec::new();
    for _ in 0..10 {
        let (o, report) = click(&rig, &phone, "switch_wifi").await;
        assert_eq!(report.captures, 2, "{o:?}");
        assert!(report.stable && (30..60).contains(&report.wait_ms), "{o:?}");
        let after = after_pixels(&rig, &serial, &o).await;
        assert!(after == phone.with_phone(|p| p.frame().expect("frame").rgba.clone()));
        settle_ms.push(o.settle_ms);
    }
    settle_ms.sort_unstable();
    eprintln!("still screen: settle ms sorted {settle_ms:?}");
    // Two captures 150 ms apart cost about 264 ms per action before.
    assert!(settle_ms[5] < 200, "median settle {} ms", settle_ms[5]);
    rig.stop().await;
    phone.shutdown().await;
}

#[test]
fn the_cap_here_is_the_operators() {
    assert_eq!(SettleOptions::default().max_ms, CAP_MS);
}
