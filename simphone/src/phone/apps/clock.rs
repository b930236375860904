//! Clock (`com.android.deskclock`): the alarm list with a switch per alarm, the delete
//! dialog a long press opens, and the time picker for a new alarm; and what touching them
//! does.

use super::super::action::{Action, ClockAction};
use super::super::state::{Alarm, Dialog, PhoneState, Screen, ScrollKey};
use super::super::widgets::{Confirm, List, Node, ScrollLimits, Widgets};
use crate::ui::{Align, Color, Rect};

/// The package.
pub const PACKAGE: &str = "com.android.deskclock";

/// The alarm list.
pub fn alarms(w: &Widgets<'_>, limits: &mut ScrollLimits) -> Node {
    let w = w.with_package(PACKAGE);
    let (g, st) = (w.g, w.st);
    let mut root = w.page();
    let spec = List {
        key: ScrollKey::Alarms,
        top: g.r(0.0, 160.0, 0.0, 160.0).y1,
        row_h: 220.0,
        count: st.alarms.len(),
        id: "alarm_recycler_view",
    };
    let list = w.list(spec, limits, |i, rect| {
        let a = &st.alarms[i];
        let mut row = Node::new("android.view.ViewGroup", rect)
            .long_press(Action::Clock(ClockAction::Menu(i)))
            .id(w.id("alarm_item"));
        row.swallows_touch = true;
        let color = if a.enabled {
            Color::TEXT
        } else {
            Color::TEXT_DIM
        };
        let time_r = Rect::new(g.d(48.0), rect.y1, g.d(700.0), rect.y2);
        let time = format!("{:02}:{:02}", a.hour, a.minute);
        row.push(Node::label(time_r, time, g.fs(90.0), color).id(w.id("digital_clock")));
        let switch_r = Rect::new(
            g.d(860.0),
            rect.y1 + g.d(70.0),
            g.d(1020.0),
            rect.y1 + g.d(150.0),
        );
        let toggle = Action::Clock(ClockAction::Toggle(i));
        row.push(w.switch(switch_r, a.enabled, toggle).id(w.id("onoff")));
        row.push(w.divider(rect));
        row
    });
    root.push(list);
    root.push(w.app_bar("Alarm", false, None));
    if st.alarms.is_empty() {
        root.push(w.empty_message("No alarms"));
    }
    root.push(w.fab("Add alarm", Action::Clock(ClockAction::New)));
    root
}

/// The time picker: hour and minute with a step up and down each, Cancel and OK.
pub fn picker(w: &Widgets<'_>) -> Node {
    let w = w.with_package(PACKAGE);
    let (g, ui) = (w.g, &w.st.ui);
    let mut root = w.page();
    root.push(w.app_bar("Set alarm", true, None));
    let columns = [
        (
            180.0,
            ui.alarm_hour,
            ClockAction::Hour as fn(i8) -> ClockAction,
            "hour",
        ),
        (600.0, ui.alarm_minute, ClockAction::Minute, "minute"),
    ];
    for (x, value, step, id) in columns {
        root.push(stepper(&w, x, id, step, 1));
        let value_r = g.r(x, 470.0, x + 300.0, 690.0);
        let value = w.text(value_r, &format!("{value:02}"), 160.0, Color::TEXT);
        root.push(value.align(Align::Center).id(w.id(id)));
        root.push(stepper(&w, x, id, step, -1));
    }
    let colon_r = g.r(480.0, 470.0, 600.0, 690.0);
    root.push(
        w.text(colon_r, ":", 160.0, Color::TEXT)
            .align(Align::Center),
    );
    let cancel_r = g.r(380.0, 1000.0, 680.0, 1120.0);
    root.push(w.text_button(cancel_r, "Cancel", Action::NavBack, "cancel"));
    let ok_r = g.r(720.0, 1000.0, 1000.0, 1120.0);
    root.push(w.button(ok_r, "OK", Action::Clock(ClockAction::Save), "ok"));
    root
}

/// The button of the picker column `what` at `x` that steps it by `delta`: up above the
/// value, down below it.
fn stepper(w: &Widgets<'_>, x: f32, what: &str, step: fn(i8) -> ClockAction, delta: i8) -> Node {
    let (y1, glyph, verb, suffix) = if delta > 0 {
        (300.0, "▲", "Increase", "up")
    } else {
        (700.0, "▼", "Decrease", "down")
    };
    let bounds = w.g.r(x, y1, x + 300.0, y1 + 160.0);
    let id = format!("{what}_{suffix}");
    let mut b = w.text_button(bounds, glyph, Action::Clock(step(delta)), &id);
    b.content_desc = format!("{verb} {what}");
    b.style.size = w.g.fs(70.0);
    b
}

/// "Delete alarm?" for alarm `index`.
pub fn delete_dialog(w: &Widgets<'_>, index: usize) -> Node {
    let message = if w.st.alarms.get(index).is_some() {
        "This alarm will be removed."
    } else {
        ""
    };
    w.confirm_dialog(Confirm {
        title: "Delete alarm?",
        message,
        cancel: "Cancel",
        confirm: "Delete",
        action: Action::Clock(ClockAction::Delete(index)),
    })
}

/// What a touch in Clock does.
pub fn apply(st: &mut PhoneState, action: ClockAction) {
    let ui = &mut st.ui;
    match action {
        ClockAction::New => {
            ui.alarm_hour = 8;
            ui.alarm_minute = 0;
            ui.push(Screen::AlarmPicker);
        }
        ClockAction::Toggle(i) => {
            if let Some(a) = st.alarms.get_mut(i) {
                a.enabled = !a.enabled;
            }
        }
        ClockAction::Menu(i) => ui.dialog = Some(Dialog::DeleteAlarm { index: i }),
        ClockAction::Delete(i) => {
            if i < st.alarms.len() {
                st.alarms.remove(i);
            }
            ui.dialog = None;
        }
        ClockAction::Hour(d) => {
            ui.alarm_hour = (i16::from(ui.alarm_hour) + i16::from(d)).rem_euclid(24) as u8
        }
        ClockAction::Minute(d) => {
            ui.alarm_minute = (i16::from(ui.alarm_minute) + i16::from(d)).rem_euclid(60) as u8
        }
        ClockAction::Save => {
            st.alarms.push(Alarm {
                hour: ui.alarm_hour,
                minute: ui.alarm_minute,
                enabled: true,
            });
            ui.pop();
        }
    }
}
