//! The overview of recent apps (`com.android.systemui`): a card per recent app, most recent
//! first, and "Clear all".

use super::super::action::Action;
use super::super::packages::find_app;
use super::super::widgets::{Node, Widgets};
use crate::ui::{Align, Color, Paint};

/// The overview screen.
pub fn screen(w: &Widgets<'_>) -> Node {
    let w = w.with_package("com.android.systemui");
    let g = w.g;
    let mut root = w
        .page()
        .paint(Paint::Fill(Color(60, 64, 67)))
        .id(w.id("overview"));
    if w.st.ui.recents.is_empty() {
        let r = g.r(0.0, 800.0, 1080.0, 900.0);
        root.push(
            w.text(r, "No recent items", 44.0, Color::WHITE)
                .align(Align::Center),
        );
        return root;
    }
    for (i, package) in w.st.ui.recents.iter().take(6).enumerate() {
        let label = find_app(package).map_or(package.as_str(), |a| a.label);
        let y1 = 60.0 + i as f32 * 260.0;
        let card = Node::frame(g.r(90.0, y1, 990.0, y1 + 220.0))
            .paint(Paint::Rounded(Color::WHITE, g.d(30.0) as f32))
            .tap(Action::RecentsOpen(package.clone()))
            .desc(label)
            .id(w.id("task"));
        let title_r = g.r(140.0, y1, 940.0, y1 + 220.0);
        root.push(card.child(w.text(title_r, label, 50.0, Color::TEXT)));
    }
    let clear_r = g.r(340.0, 1700.0, 740.0, 1820.0);
    root.push(w.text_button(clear_r, "Clear all", Action::RecentsClear, "clear_all"));
    root
}
