//! Tests of the shell: operators, and each tool printing what Android prints.

use std::sync::Arc;

use base64::Engine as _;

use super::*;
use crate::phone::{PhoneConfig, ADB_IME};

fn with_shell<T>(f: impl FnOnce(&mut Shell<'_>) -> T) -> T {
    with_config_shell(PhoneConfig::default(), f)
}

fn with_config_shell<T>(config: PhoneConfig, f: impl FnOnce(&mut Shell<'_>) -> T) -> T {
    let faults = Arc::new(Faults::new());
    let mut phone = Phone::new(config, Arc::clone(&faults)).expect("phone");
    let mut sh = Shell {
        phone: &mut phone,
        faults: &faults,
    };
    f(&mut sh)
}

fn stdout(sh: &mut Shell<'_>, line: &str) -> String {
    let o = sh.run_line(line);
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn a_phone_without_the_adb_keyboard_neither_lists_nor_enables_it() {
    let keyboard = "package:com.android.adbkeyboard\n";
    assert!(with_shell(|sh| stdout(sh, "pm list packages")).contains(keyboard));
    let config = PhoneConfig {
        adb_keyboard: false,
        ..PhoneConfig::default()
    };
    with_config_shell(config, |sh| {
        assert!(!stdout(sh, "pm list packages").contains(keyboard));
        assert!(!stdout(sh, "cmd package list packages -3").contains(keyboard));
        assert!(!stdout(sh, "ime list -a -s").contains(ADB_IME));
        let o = sh.run_line(&format!("ime enable {ADB_IME}"));
        assert_eq!(o.exit_code, 1);
        assert!(String::from_utf8_lossy(&o.stderr).contains("Unknown input method"));
    });
}

#[test]
fn unknown_command_is_127() {
    with_shell(|sh| {
        let o = sh.run_line("frobnicate --x");
        assert_eq!(o.exit_code, 127);
        assert_eq!(
            String::from_utf8_lossy(&o.stderr),
            "/system/bin/sh: frobnicate: not found\n"
        );
        let o = sh.run_line("frobnicate || echo fallback");
        assert_eq!(String::from_utf8_lossy(&o.stdout), "fallback\n");
        assert_eq!(o.exit_code, 0);
    });
}

#[test]
fn system_tools_print_like_android() {
    with_shell(|sh| {
        assert_eq!(stdout(sh, "wm size"), "Physical size: 1080x2400\n");
        assert_eq!(stdout(sh, "wm density"), "Physical density: 420\n");
        assert_eq!(stdout(sh, "getprop ro.build.version.sdk"), "34\n");
        assert_eq!(stdout(sh, "getprop ro.product.model"), "SimPhone 8\n");
        assert!(stdout(sh, "pm list packages")
            .lines()
            .any(|l| l == "package:com.android.settings"));
        let third = stdout(sh, "pm list packages -3");
        assert!(
            third.contains("package:com.simphone.notes") && !third.contains("com.android.settings")
        );
        assert_eq!(
            stdout(sh, "cmd package resolve-activity --brief com.android.settings"),
            "priority=0 preferredOrder=0 match=0x108000 specificIndex=-1 isDefault=false\ncom.android.settings/.Settings\n"
        );
        assert_eq!(
            stdout(sh, "am start -n com.android.settings/.Settings"),
            "Starting: Intent { cmp=com.android.settings/.Settings }\n"
        );
        assert_eq!(
            stdout(sh, "dumpsys window | grep mCurrentFocus").trim(),
            format!(
                "mCurrentFocus=Window{{{} u0 com.android.settings/com.android.settings.Settings}}",
                dumpsys::window_hash("com.android.settings/com.android.settings.Settings")
            )
        );
        let o = sh.run_line("am start -n com.android.settings/.Nope");
        assert!(String::from_utf8_lossy(&o.stderr).contains("does not exist"));
        assert!(stdout(
            sh,
            "monkey -p com.android.contacts -c android.intent.category.LAUNCHER 1"
        )
        .contains("Events injected: 1"));
        assert_eq!(sh.phone.state().foreground, "com.android.contacts");
        assert_eq!(
            stdout(
                sh,
                "am start -a android.intent.action.VIEW -d https://example.org"
            ),
            "Starting: Intent { act=android.intent.action.VIEW dat=https://example.org }\n"
        );
        assert_eq!(sh.phone.state().browser.url, "https://example.org");
        stdout(sh, "am force-stop com.android.chrome");
        assert_eq!(sh.phone.state().foreground, crate::phone::LAUNCHER_PACKAGE);
        assert_eq!(stdout(sh, "date"), "Mon Jun  2 09:30:00 UTC 2025\n");
        stdout(sh, "simctl clock 14:05");
        assert_eq!(stdout(sh, "date +%H:%M"), "14:05\n");
        // A day of its own, for date-relative tasks; `%s%z` is what the bridge reads.
        assert_eq!(
            stdout(sh, "simctl clock 2026-12-15 08:45"),
            "clock 2026-12-15 08:45\n"
        );
        assert_eq!(stdout(sh, "date"), "Tue Dec 15 08:45:00 UTC 2026\n");
        assert_eq!(stdout(sh, "date +%A,%B,%j"), "Tuesday,December,349\n");
        assert_eq!(stdout(sh, "date +%s%z"), "1797324300+0000\n");
        let bad = sh.run_line("simctl clock 2026-02-30 08:45");
        assert!(String::from_utf8_lossy(&bad.stderr).contains("bad date"));
    });
}

#[test]
fn uiautomator_dump_writes_the_file() {
    with_shell(|sh| {
        stdout(sh, "am start -n com.android.settings/.Settings");
        assert_eq!(
            stdout(sh, "uiautomator dump"),
            "UI hierchary dumped to: /sdcard/window_dump.xml\n"
        );
        let xml = stdout(sh, "cat /sdcard/window_dump.xml");
        assert!(xml.starts_with(
            "<?xml version='1.0' encoding='UTF-8' standalone='yes' ?><hierarchy rotation=\"0\">"
        ));
        assert!(xml.contains("resource-id=\"com.android.settings:id/switch_wifi\" class=\"android.widget.Switch\" package=\"com.android.settings\""));
        assert!(xml.contains("text=\"Wi-Fi\""));
    });
}

#[test]
fn adb_keyboard_works_only_when_selected() {
    with_shell(|sh| {
        stdout(sh, "am start -n com.simphone.notes/.NotesActivity");
        let fab = sh
            .phone
            .layout()
            .app
            .find_id("fab")
            .expect("fab")
            .bounds
            .center();
        sh.phone.tap(fab.0, fab.1);
        let body = sh
            .phone
            .layout()
            .app
            .find_id("body_input")
            .expect("body")
            .bounds
            .center();
        sh.phone.tap(body.0, body.1);
        let b64 = base64::engine::general_purpose::STANDARD.encode("牛奶和鸡蛋");
        let line = format!("am broadcast -a ADB_INPUT_B64 --es msg {b64}");
        assert_eq!(stdout(sh, &line), "Broadcasting: Intent { act=ADB_INPUT_B64 flg=0x400000 (has extras) }\nBroadcast completed: result=0\n");
        assert_eq!(
            sh.phone.state().ui.note_body,
            "",
            "Latin IME is current: no receiver"
        );
        let o = sh.run_line(&format!("ime set {ADB_IME}"));
        assert!(String::from_utf8_lossy(&o.stderr).contains("cannot be selected"));
        assert_eq!(
            stdout(sh, &format!("ime enable {ADB_IME}")),
            format!("Input method {ADB_IME}: now enabled\n")
        );
        assert_eq!(
            stdout(sh, &format!("ime set {ADB_IME}")),
            format!("Input method {ADB_IME} selected for user #0\n")
        );
        assert!(stdout(sh, "ime list -s").contains(ADB_IME));
        stdout(sh, &line);
        assert_eq!(sh.phone.state().ui.note_body, "牛奶和鸡蛋");
        stdout(sh, "am broadcast -a ADB_CLEAR_TEXT");
        assert_eq!(sh.phone.state().ui.note_body, "");
        stdout(sh, "input text 'a%sb'");
        stdout(sh, "input text 牛x");
        assert_eq!(
            sh.phone.state().ui.note_body,
            "a bx",
            "input text drops non-ASCII like a real phone"
        );
    });
}

#[test]
fn simctl_state_reset_and_faults() {
    with_shell(|sh| {
        let v: serde_json::Value = serde_json::from_str(&stdout(sh, "simctl state")).expect("json");
        assert_eq!(v["settings"]["wifi"], true);
        assert_eq!(v["foreground"], crate::phone::LAUNCHER_PACKAGE);
        stdout(sh, r#"simctl set '{"settings":{"wifi":false}}'"#);
        assert!(!sh.phone.state().settings.wifi);
        stdout(sh, "simctl reset");
        assert!(sh.phone.state().settings.wifi);
        stdout(sh, "simctl fault delay 20; simctl fault freeze");
        assert_eq!(sh.faults.delay_ms(), 20);
        assert!(sh.faults.frozen());
        stdout(sh, "simctl fault clear");
        assert!(!sh.faults.frozen());
    });
}

#[test]
fn screencap_raw_and_png() {
    with_shell(|sh| {
        let raw = sh.run_line("screencap").stdout;
        assert_eq!(raw.len(), 16 + 1080 * 2400 * 4);
        assert_eq!(
            &raw[..16],
            &[0x38, 4, 0, 0, 0x60, 9, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]
        );
        let png = sh.run_line("screencap -p").stdout;
        assert_eq!(&png[..4], b"\x89PNG");
        sh.run_line("screencap -p /sdcard/s.png");
        assert_eq!(sh.phone.read_file("/sdcard/s.png"), Some(&png[..]));
    });
}

#[test]
fn surface_flinger_names_the_display() {
    with_shell(|sh| {
        let line = stdout(sh, "dumpsys SurfaceFlinger --display-id");
        assert_eq!(
            line,
            format!(
                "Display {} (HWC display 0): port=0 pnpId=GGL displayName=\"SimPhone 8\"\n",
                dumpsys::DISPLAY_ID
            )
        );
        let id = line.split_whitespace().nth(1).expect("id");
        let png = sh.run_line(&format!("screencap -p -d {id}")).stdout;
        assert_eq!(&png[..4], b"\x89PNG", "screencap takes the id it names");
        assert!(stdout(sh, "dumpsys").contains("SurfaceFlinger"));
    });
}

#[test]
fn settings_get_put_list_delete() {
    with_shell(|sh| {
        assert_eq!(stdout(sh, "settings get global zen_mode"), "0\n");
        stdout(
            sh,
            "settings put global zen_mode 1; settings put secure ui_night_mode 2",
        );
        stdout(sh, "settings put system screen_off_timeout 120000");
        let s = sh.phone.state().settings;
        assert!(s.do_not_disturb && s.dark_theme);
        assert_eq!(s.screen_timeout_s, 120);
        assert_eq!(
            stdout(sh, "settings get system screen_off_timeout"),
            "120000\n"
        );
        assert_eq!(
            stdout(sh, "settings get global stay_on_while_plugged_in"),
            "null\n"
        );
        stdout(sh, "settings put global stay_on_while_plugged_in 3");
        assert_eq!(
            stdout(sh, "settings get global stay_on_while_plugged_in"),
            "3\n"
        );
        let list = stdout(sh, "settings list global");
        assert!(
            list.contains("stay_on_while_plugged_in=3\n") && list.contains("wifi_on=1\n"),
            "{list}"
        );
        assert_eq!(
            stdout(sh, "settings delete global stay_on_while_plugged_in"),
            "Deleted 1 rows\n"
        );
        assert_eq!(
            stdout(sh, "settings get global stay_on_while_plugged_in"),
            "null\n"
        );
        assert_eq!(sh.run_line("settings get bogus x").exit_code, 255);
    });
}

#[test]
fn content_query_contacts_and_sms() {
    with_shell(|sh| {
        let rows = stdout(
            sh,
            "content query --uri content://com.android.contacts/data/phones --projection display_name:number --where \"display_name='Bob Chen'\"",
        );
        assert_eq!(rows, "Row: 0 display_name=Bob Chen, number=+1 555-0102\n");
        let inbox = stdout(
            sh,
            "content query --uri content://sms/inbox --projection address:body",
        );
        assert!(
            inbox.starts_with(
                "Row: 0 address=+1 555-0101, body=Are we still on for lunch tomorrow?\n"
            ),
            "{inbox}"
        );
        assert!(
            !inbox.contains("Yes! 12:30"),
            "sent messages are not in the inbox"
        );
        let sent = stdout(
            sh,
            "content query --uri content://sms/sent --where \"body LIKE '%12:30%'\"",
        );
        assert!(
            sent.contains("type=2") && sent.contains("date=1748802300000"),
            "{sent}"
        );
        assert_eq!(
            stdout(
                sh,
                "content query --uri content://sms --where \"address='nobody'\""
            ),
            "No result found.\n"
        );
        let o = sh.run_line("content query --uri content://nope/x");
        assert!(String::from_utf8_lossy(&o.stderr).contains("Unknown URI"));
    });
}

#[test]
fn simctl_switches_distractions() {
    with_shell(|sh| {
        let pkg = "com.google.android.apps.messaging";
        assert_eq!(
            stdout(sh, &format!("simctl distraction permission {pkg} on")),
            format!("permission dialog for {pkg} on\n")
        );
        stdout(
            sh,
            "simctl distraction slow org.tasks 4; simctl distraction toasts on",
        );
        stdout(sh, "simctl distraction keyboard-covers on");
        let d = sh.phone.state().distractions;
        assert_eq!(d.permission, vec![pkg.to_owned()]);
        assert_eq!(d.slow.get("org.tasks"), Some(&4));
        assert!(d.toasts && d.keyboard_covers);
        let json: serde_json::Value =
            serde_json::from_str(&stdout(sh, "simctl distraction")).expect("json");
        assert_eq!(json["slow"]["org.tasks"], 4);
        stdout(sh, &format!("monkey -p {pkg} 1"));
        assert!(matches!(
            sh.phone.state().ui.dialog,
            Some(crate::phone::Dialog::Permission { .. })
        ));
        stdout(sh, "simctl distraction slow org.tasks off");
        assert!(sh.phone.state().distractions.slow.is_empty());
        assert_eq!(
            sh.run_line("simctl distraction rating x maybe").exit_code,
            1
        );
    });
}

#[test]
fn simctl_animations_switch_on_and_off_and_show_in_the_state() {
    with_shell(|sh| {
        assert!(stdout(sh, "simctl animations").contains(r#""on":false"#));
        assert!(stdout(sh, "simctl animations on --transition-ms 200").contains("200 ms"));
        let state = stdout(sh, "simctl state");
        assert!(state.contains(r#""transition_ms": 200"#), "{state}");
        stdout(sh, "simctl animations off");
        assert!(stdout(sh, "simctl animations").contains(r#""on":false"#));
        assert_eq!(
            sh.run_line("simctl animations on --transition-ms soon")
                .exit_code,
            1
        );
    });
}
