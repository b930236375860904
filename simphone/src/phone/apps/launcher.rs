//! The home screen (`com.android.launcher3`): a decorative search bar, pages of app icons in
//! launcher order and the page dots.

use super::super::action::Action;
use super::super::packages::{App, APPS, LAUNCHER_PACKAGE};
use super::super::widgets::{Node, Widgets};
use crate::ui::{Align, Color, Paint, TextStyle};

/// Icons per launcher page.
pub const ICONS_PER_PAGE: usize = 16;

/// How many launcher pages there are.
pub fn page_count() -> usize {
    APPS.len().div_ceil(ICONS_PER_PAGE)
}

/// The home screen.
pub fn screen(w: &Widgets<'_>) -> Node {
    let w = w.with_package(LAUNCHER_PACKAGE);
    let g = w.g;
    let mut root = w
        .page()
        .paint(Paint::Fill(Color(32, 33, 36)))
        .id(w.id("workspace"));
    let pages = page_count();
    let page = w.st.ui.launcher_page.min(pages.saturating_sub(1));
    // A search bar that is only decoration: taps on it go nowhere.
    let mut search = Node::frame(g.r(60.0, 40.0, 1020.0, 170.0))
        .paint(Paint::Rounded(Color(60, 64, 67), g.d(65.0) as f32))
        .id(w.id("search_container"));
    search.swallows_touch = true;
    let hint_r = g.r(120.0, 40.0, 1000.0, 170.0);
    search.push(w.text(hint_r, "Search", 42.0, Color(189, 193, 198)));
    root.push(search);
    let on_page = APPS.iter().skip(page * ICONS_PER_PAGE).take(ICONS_PER_PAGE);
    for (slot, app) in on_page.enumerate() {
        root.push(icon(&w, slot, app));
    }
    for p in 0..pages {
        root.push(page_dot(&w, p, page, pages));
    }
    root
}

/// The icon in grid cell `slot` (four columns): a coloured disc with the initial, the label
/// under it.
fn icon(w: &Widgets<'_>, slot: usize, app: &App) -> Node {
    let g = w.g;
    let col = (slot % 4) as f32;
    let row = (slot / 4) as f32;
    let x1 = 20.0 + col * 260.0;
    let y1 = 260.0 + row * 400.0;
    let cell = g.r(x1, y1, x1 + 260.0, y1 + 340.0);
    let mut icon = Node::new("android.widget.TextView", cell)
        .tap(Action::Launch(app.package.to_owned()))
        .desc(app.label);
    icon.text = app.label.to_owned();
    icon.resource_id = w.id("icon");
    icon.style = TextStyle {
        size: 0.0,
        color: Color::WHITE,
        align: Align::Center,
    };
    let (r, gg, b) = app.color;
    let circle = g.r(x1 + 50.0, y1 + 20.0, x1 + 210.0, y1 + 180.0);
    let initial = app
        .label
        .chars()
        .next()
        .map(String::from)
        .unwrap_or_default();
    icon.push(w.badge(circle, Color(r, gg, b), &initial, 80.0));
    let label_r = g.r(x1, y1 + 200.0, x1 + 260.0, y1 + 270.0);
    icon.push(
        w.text(label_r, app.label, 36.0, Color::WHITE)
            .align(Align::Center),
    );
    icon
}

/// The dot of page `p`; white for the page shown.
fn page_dot(w: &Widgets<'_>, p: usize, page: usize, pages: usize) -> Node {
    let cx = 540.0 + (p as f32 - (pages as f32 - 1.0) / 2.0) * 60.0;
    let color = if p == page {
        Color::WHITE
    } else {
        Color(128, 134, 139)
    };
    let mut dot = Node::frame(w.g.r(cx - 14.0, 1900.0, cx + 14.0, 1928.0))
        .paint(Paint::Circle(color))
        .tap(Action::LauncherPage(p));
    dot.selected = p == page;
    dot.content_desc = format!("Page {} of {}", p + 1, pages);
    dot
}
