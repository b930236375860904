//! Every action of DESIGN.md section 6 through the bridge's `act` queryable, on a simulated
//! phone behind the real adb server, with its effect checked in the phone's state.

mod common;

use common::{assert_executed, center_of, Rig};
use mobileuse_protocol::{
    Action, ActionStatus, CaptureRequest, DeviceSerial, FrameMeta, ImageFormat, Point,
    SystemButton, TerminateStatus,
};
use simphone::phone::state::{Dialog, ScrollKey};

const LATIN: &str = "com.google.android.inputmethod.latin/com.android.inputmethod.latin.LatinIME";

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn every_action_has_its_effect_on_the_phone() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("actest", &[&phone], |_| {}).await;
    let info = rig.wait_online(&serial).await;
    assert_eq!(info.model, "SimPhone 8");
    assert_eq!((info.screen.width, info.screen.height), (1080, 2400));
    assert_eq!(info.density, 420);
    assert_eq!(info.sdk, 34);
    assert_eq!(info.capture_method, "screencap-raw");
    let notes = info
        .apps
        .iter()
        .find(|a| a.package == "com.simphone.notes")
        .expect("notes listed");
    assert_eq!(notes.label.as_deref(), Some("Notes"));
    assert_eq!(notes.launch_activity.as_deref(), Some(".NotesActivity"));

    // open by label, then a toggle flips.
    let o = rig
        .act(
            &serial,
            Action::Open {
                text: "settings".into(),
            },
        )
        .await;
    assert_executed(&o);
    assert_eq!(phone.state().foreground, "com.android.settings");
    let wifi_before = phone.state().settings.wifi;
    let o = rig
        .act(
            &serial,
            Action::Click {
                coordinate: center_of(&phone, "switch_wifi"),
            },
        )
        .await;
    assert_executed(&o);
    assert_eq!(
        phone.state().settings.wifi,
        !wifi_before,
        "wifi toggle flipped"
    );

    // The after-frame is served by id, lossless PNG and downscaled JPEG.
    let png = rig.frame(&serial, &o, ImageFormat::Png, None).await;
    let decoded = image::load_from_memory(&png.bytes).expect("png").to_rgba8();
    assert_eq!((decoded.width(), decoded.height()), (1080, 2400));
    let raw = phone.with_phone(|p| p.screencap_raw().expect("raw"));
    assert_eq!(
        decoded.as_raw().as_slice(),
        &raw[16..],
        "PNG equals the phone's pixels"
    );
    let jpeg = rig.frame(&serial, &o, ImageFormat::Jpeg, Some(600)).await;
    assert_eq!(&jpeg.bytes[..2], &[0xff, 0xd8]);
    assert_eq!((jpeg.meta.width, jpeg.meta.height), (270, 600));
    assert_eq!(jpeg.meta.capture_method, "screencap-raw");

    // Outside the screen: rejected, nothing tapped.
    let before = phone.state();
    let o = rig
        .act(
            &serial,
            Action::Click {
                coordinate: Point { x: 1080, y: 100 },
            },
        )
        .await;
    assert!(
        matches!(&o.status, ActionStatus::Rejected { error } if error.contains("outside the 1080x2400 screen")),
        "{o:?}"
    );
    let o = rig
        .act(
            &serial,
            Action::Swipe {
                coordinate: Point { x: 10, y: 10 },
                coordinate2: Point { x: 10, y: -1 },
            },
        )
        .await;
    assert!(matches!(o.status, ActionStatus::Rejected { .. }), "{o:?}");
    assert_eq!(phone.state(), before);
    for action in [
        Action::TakeNote { text: "x".into() },
        Action::Answer { text: "x".into() },
        Action::Terminate {
            status: TerminateStatus::Success,
        },
    ] {
        let o = rig.act(&serial, action).await;
        assert!(
            matches!(&o.status, ActionStatus::Rejected { error } if error.contains("handled by the operator")),
            "{o:?}"
        );
    }

    // system_button Home, then open by other labels.
    assert_executed(
        &rig.act(
            &serial,
            Action::SystemButton {
                button: SystemButton::Home,
            },
        )
        .await,
    );
    assert_eq!(phone.state().foreground, "com.android.launcher3");
    assert_executed(
        &rig.act(
            &serial,
            Action::Open {
                text: "Clock".into(),
            },
        )
        .await,
    );
    assert_eq!(phone.state().foreground, "com.android.deskclock");
    assert_executed(
        &rig.act(
            &serial,
            Action::Open {
                text: "Google Chrome".into(),
            },
        )
        .await,
    );
    assert_eq!(phone.state().foreground, "com.android.chrome");
    assert_executed(
        &rig.act(
            &serial,
            Action::Open {
                text: "contacts".into(),
            },
        )
        .await,
    );
    assert_eq!(phone.state().foreground, "com.android.contacts");
    let o = rig
        .act(
            &serial,
            Action::Open {
                text: "Spreadsheet Deluxe".into(),
            },
        )
        .await;
    assert!(
        matches!(&o.status, ActionStatus::Rejected { error } if error.contains("closest are")),
        "{o:?}"
    );

    // key by name: back leaves contacts.
    assert_executed(
        &rig.act(
            &serial,
            Action::Key {
                text: "KEYCODE_BACK".into(),
            },
        )
        .await,
    );
    assert_eq!(phone.state().foreground, "com.android.launcher3");
    let o = rig
        .act(
            &serial,
            Action::Key {
                text: "volum_upp".into(),
            },
        )
        .await;
    assert!(
        matches!(&o.status, ActionStatus::Rejected { error } if error.contains("volume_up")),
        "{o:?}"
    );
    assert_executed(
        &rig.act(
            &serial,
            Action::Key {
                text: "volume_up".into(),
            },
        )
        .await,
    );

    // Notes: swipe scrolls the list, long press opens the menu.
    assert_executed(
        &rig.act(
            &serial,
            Action::Open {
                text: "notes".into(),
            },
        )
        .await,
    );
    assert_eq!(phone.state().foreground, "com.simphone.notes");
    let scroll_before = phone
        .state()
        .ui
        .scroll
        .get(&ScrollKey::Notes)
        .copied()
        .unwrap_or(0);
    let o = rig
        .act(
            &serial,
            Action::Swipe {
                coordinate: Point { x: 540, y: 1900 },
                coordinate2: Point { x: 540, y: 700 },
            },
        )
        .await;
    assert_executed(&o);
    let scroll_after = phone
        .state()
        .ui
        .scroll
        .get(&ScrollKey::Notes)
        .copied()
        .unwrap_or(0);
    assert!(
        scroll_after > scroll_before,
        "list scrolled: {scroll_before} -> {scroll_after}"
    );
    let o = rig
        .act(
            &serial,
            Action::LongPress {
                coordinate: center_of(&phone, "note_item"),
                time_ms: 800,
            },
        )
        .await;
    assert_executed(&o);
    assert!(
        matches!(phone.state().ui.dialog, Some(Dialog::NoteMenu { .. })),
        "long press opened the menu: {:?}",
        phone.state().ui.dialog
    );
    assert_executed(
        &rig.act(
            &serial,
            Action::SystemButton {
                button: SystemButton::Back,
            },
        )
        .await,
    );
    assert_eq!(phone.state().ui.dialog, None);

    // A new note: clear the pre-filled title, type shell-special text and Chinese.
    assert_executed(
        &rig.act(
            &serial,
            Action::Click {
                coordinate: center_of(&phone, "fab"),
            },
        )
        .await,
    );
    assert_executed(
        &rig.act(
            &serial,
            Action::Click {
                coordinate: center_of(&phone, "title_input"),
            },
        )
        .await,
    );
    assert_eq!(phone.state().ui.note_title, "Untitled");
    assert_executed(&rig.act(&serial, Action::ClearText).await);
    assert_eq!(
        phone.state().ui.note_title,
        "",
        "clear_text emptied the pre-filled title"
    );
    let title = r#"Milk & eggs: $5 'each' "fresh"; a|b <c> (d) `e` \f *g? ~h #i !j 100%sure"#;
    assert_executed(&rig.act(&serial, Action::Type { text: title.into() }).await);
    assert_eq!(
        phone.state().ui.note_title,
        title,
        "typed text arrives unchanged"
    );
    assert_executed(
        &rig.act(
            &serial,
            Action::Click {
                coordinate: center_of(&phone, "body_input"),
            },
        )
        .await,
    );
    assert_executed(
        &rig.act(
            &serial,
            Action::Type {
                text: "牛奶和鸡蛋 and 2 apples".into(),
            },
        )
        .await,
    );
    let state = phone.state();
    assert_eq!(state.ui.note_body, "牛奶和鸡蛋 and 2 apples");
    assert_eq!(state.ime.current, LATIN, "the user's keyboard is back");
    assert!(
        !state.ime.enabled.iter().any(|i| i.contains("adbkeyboard")),
        "ADB keyboard disabled again"
    );

    // wait, then a capture on demand.
    let o = rig.act(&serial, Action::Wait { time_ms: 300 }).await;
    assert_executed(&o);
    assert!(o.execute_ms >= 300, "{o:?}");
    let dev = DeviceSerial::new(serial.clone()).unwrap();
    let meta = rig
        .bus
        .query::<CaptureRequest, FrameMeta>(
            &rig.bus.keys().capture(&dev),
            CaptureRequest { settle: None },
            common::STEP,
        )
        .await
        .expect("capture")
        .body;
    assert_eq!(meta.device, dev);
    assert_ne!(
        Some(&meta.frame_id),
        o.frame_after.as_ref().map(|m| &m.frame_id)
    );

    rig.stop().await;
    phone.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn control_characters_are_rejected_before_the_phone_is_touched() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("actest2", &[&phone], |_| {}).await;
    let before = phone.state();
    let o = rig
        .act(
            &serial,
            Action::Type {
                text: "a\u{7}b".into(),
            },
        )
        .await;
    assert_eq!(phone.state(), before);
    assert!(
        matches!(&o.status, ActionStatus::Rejected { error } if error.contains("control characters")),
        "{o:?}"
    );
    rig.stop().await;
    phone.shutdown().await;
}

/// A `type` text longer than one adb request carries is split, not refused: 3,000 characters
/// of shell-special text, the longest text an action may hold (16,384 quotes, whose escaped
/// form alone is over the adb server's 65,535-byte request limit), and
/// non-ASCII text through several ADB keyboard broadcasts all arrive whole.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_long_text_takes_several_requests_and_arrives_whole() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("actest3", &[&phone], |_| {}).await;
    let open = Action::Open {
        text: "notes".into(),
    };
    assert_executed(&rig.act(&serial, open).await);
    // Each view is looked up on the screen the previous action left.
    for id in ["fab", "body_input"] {
        let click = Action::Click {
            coordinate: center_of(&phone, id),
        };
        assert_executed(&rig.act(&serial, click).await);
    }
    let piece = r#"it's 100%sure: milk & eggs; "bread" $5 (x2) `now` \ a|b <c> *g? ~h #i !j "#;
    let long: String = piece.chars().cycle().take(3000).collect();
    assert_executed(&rig.act(&serial, Action::Type { text: long.clone() }).await);
    assert_eq!(
        phone.state().ui.note_body,
        long,
        "3,000 characters arrive unchanged"
    );

    assert_executed(&rig.act(&serial, Action::ClearText).await);
    // 16,384 quotes are 65,536 bytes escaped: no single adb request could carry them.
    let quotes: String = "'".repeat(mobileuse_protocol::limits::MAX_TYPE_TEXT_CHARS);
    assert_executed(
        &rig.act(
            &serial,
            Action::Type {
                text: quotes.clone(),
            },
        )
        .await,
    );
    assert_eq!(
        phone.state().ui.note_body,
        quotes,
        "the longest text arrives unchanged"
    );

    assert_executed(&rig.act(&serial, Action::ClearText).await);
    let chinese: String = "牛奶和鸡蛋, 2 apples; "
        .chars()
        .cycle()
        .take(2000)
        .collect();
    assert_executed(
        &rig.act(
            &serial,
            Action::Type {
                text: chinese.clone(),
            },
        )
        .await,
    );
    let state = phone.state();
    assert_eq!(
        state.ui.note_body, chinese,
        "non-ASCII text arrives unchanged"
    );
    assert_eq!(state.ime.current, LATIN, "the user's keyboard is back");
    rig.stop().await;
    phone.shutdown().await;
}
