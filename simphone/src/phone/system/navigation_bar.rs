//! The navigation bar (`com.android.systemui`): back, home and overview buttons.

use super::super::action::Action;
use super::super::widgets::{Geo, Node};
use crate::ui::{Align, Color, Paint, Rect, TextStyle};

/// The navigation bar window.
pub fn window(g: &Geo) -> Node {
    let top = g.nav_top();
    let mut bar = Node::frame(Rect::new(0, top, g.w, g.h))
        .paint(Paint::Fill(Color(32, 33, 36)))
        .id("com.android.systemui:id/navigation_bar");
    bar.swallows_touch = true;
    let buttons = [
        ("◀", "Back", Action::NavBack),
        ("●", "Home", Action::NavHome),
        ("■", "Overview", Action::NavRecents),
    ];
    for (i, (glyph, desc, action)) in buttons.into_iter().enumerate() {
        let cx = g.w * (2 * i as i32 + 1) / 6;
        let half = g.d(110.0);
        let b = Rect::new(cx - half, top, cx + half, g.h);
        let mut n = Node::new("android.widget.ImageView", b)
            .tap(action)
            .desc(desc);
        n.text = glyph.to_owned();
        n.style = TextStyle {
            size: g.fs(56.0),
            color: Color::WHITE,
            align: Align::Center,
        };
        bar.push(n);
    }
    bar
}
