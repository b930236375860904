//! Lays out the whole screen: the app window (the top screen of the back stack and its
//! dialog) and the system windows above it. Positions are designed on a 1080-wide canvas
//! and scaled to the configured width.

use super::apps::{calculator, chrome, clock, contacts, generic, launcher, notes, settings};
use super::state::{Dialog, PhoneState, Screen, ADB_IME};
use super::system::{keyboard, navigation_bar, recents, status_bar};
use super::widgets::{Geo, Node, ScrollLimits, Widgets};
use crate::ui::{Color, Paint, Rect};

/// A screen laid out.
#[derive(Debug)]
pub struct Layout {
    /// The app window (what `uiautomator dump` shows).
    pub app: Node,
    /// System windows drawn above it: status bar, keyboard, navigation bar.
    pub system: Vec<Node>,
    /// Largest scroll offset (design units) for each scroll region on screen.
    pub scroll_limits: ScrollLimits,
}

/// Lays out the whole screen; `model` is the device model Settings shows.
pub fn layout(st: &PhoneState, g: &Geo, model: &str) -> Layout {
    let mut limits = ScrollLimits::new();
    let adb_ime = st.ime.current == ADB_IME;
    let keyboard = st.ui.focus.is_some();
    let bottom = if keyboard {
        g.keyboard_top(adb_ime)
    } else {
        g.nav_top()
    };
    let w = Widgets {
        g,
        st,
        bottom,
        pkg: "android",
    };
    let mut app = Node::frame(Rect::new(0, 0, g.w, g.h)).paint(Paint::Fill(Color::BACKGROUND));
    app.push(screen(&w, &st.ui.top(), model, &mut limits));
    if let Some(dialog) = &st.ui.dialog {
        app.push(dialog_window(&w, dialog));
    }
    let mut system = vec![status_bar::window(st, g)];
    if keyboard {
        system.push(if adb_ime {
            keyboard::adb_keyboard_bar(g)
        } else {
            keyboard::window(st, g)
        });
    }
    system.push(navigation_bar::window(g));
    Layout {
        app,
        system,
        scroll_limits: limits,
    }
}

/// The content of `screen`.
fn screen(w: &Widgets<'_>, screen: &Screen, model: &str, limits: &mut ScrollLimits) -> Node {
    match screen {
        Screen::Launcher => launcher::screen(w),
        Screen::Recents => recents::screen(w),
        Screen::Settings => settings::screen(w, model),
        Screen::Contacts => contacts::list(w, limits),
        Screen::ContactDetail { index } => contacts::detail(w, *index),
        Screen::ContactEditor => contacts::editor(w),
        Screen::Notes => notes::list(w, limits),
        Screen::NoteEditor { index } => notes::editor(w, *index),
        Screen::Alarms => clock::alarms(w, limits),
        Screen::AlarmPicker => clock::picker(w),
        Screen::Calculator => calculator::screen(w),
        Screen::Browser => chrome::screen(w),
        Screen::Generic { package } => generic::screen(w, package),
    }
}

/// The open dialog, its ids in the package of the screen under it.
fn dialog_window(w: &Widgets<'_>, dialog: &Dialog) -> Node {
    let pkg = match w.st.ui.stack.last() {
        Some(Screen::Settings) => settings::PACKAGE,
        Some(Screen::Notes | Screen::NoteEditor { .. }) => notes::PACKAGE,
        Some(Screen::Alarms) => clock::PACKAGE,
        _ => "android",
    };
    let w = w.with_package(pkg);
    match dialog {
        Dialog::AirplaneConfirm => settings::airplane_dialog(&w),
        Dialog::NoteMenu { index } => notes::menu_dialog(&w, *index),
        Dialog::DiscardNote => notes::discard_dialog(&w),
        Dialog::DeleteAlarm { index } => clock::delete_dialog(&w, *index),
    }
}
