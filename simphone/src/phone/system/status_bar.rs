//! The status bar (`com.android.systemui`): the clock on the left, the radio icons and the
//! battery on the right; dark over the launcher and recents, white over apps.

use super::super::state::{PhoneState, Screen};
use super::super::widgets::{Geo, Node};
use crate::ui::{Align, Color, Paint, Rect};

/// The status bar window.
pub fn window(st: &PhoneState, g: &Geo) -> Node {
    let light = matches!(st.ui.stack.last(), Some(Screen::Launcher | Screen::Recents));
    let (bg, fg) = if light {
        (Color(32, 33, 36), Color::WHITE)
    } else {
        (Color::WHITE, Color::TEXT)
    };
    let mut bar = Node::frame(Rect::new(0, 0, g.w, g.status_h()))
        .paint(Paint::Fill(bg))
        .id("com.android.systemui:id/status_bar");
    bar.swallows_touch = true;
    let clock_r = Rect::new(g.d(48.0), 0, g.d(400.0), g.status_h());
    let clock = Node::label(clock_r, st.clock.clone(), g.fs(40.0), fg);
    bar.push(clock.id("com.android.systemui:id/clock"));
    let mut icons = Vec::new();
    if st.settings.airplane_mode {
        icons.push("✈");
    }
    if st.settings.wifi {
        icons.push("Wi-Fi");
    }
    if st.settings.bluetooth {
        icons.push("BT");
    }
    icons.push("100%");
    let icons_r = Rect::new(g.d(560.0), 0, g.w - g.d(40.0), g.status_h());
    bar.push(Node::label(icons_r, icons.join("  "), g.fs(36.0), fg).align(Align::Left));
    bar
}
