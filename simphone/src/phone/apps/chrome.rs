//! Chrome (`com.android.chrome`): an address bar and a simulated page that shows the URL
//! (`am start -a VIEW -d URL` opens one).

use super::super::state::Field;
use super::super::widgets::{Node, Widgets};
use crate::ui::{Align, Color, Paint};

/// The package.
pub const PACKAGE: &str = "com.android.chrome";

/// The browser screen.
pub fn screen(w: &Widgets<'_>) -> Node {
    let w = w.with_package(PACKAGE);
    let (g, st) = (w.g, w.st);
    let mut root = w.page().paint(Paint::Fill(Color::WHITE));
    let url_r = g.r(30.0, 20.0, 1050.0, 150.0);
    let mut url = w.field(
        url_r,
        Field::BrowserUrl,
        "Search or type web address",
        "url_bar",
    );
    if st.ui.focus != Some(Field::BrowserUrl) {
        // The address bar shows the page's URL until it is edited.
        url.text = st.browser.url.clone();
    }
    root.push(url);
    let (title, body) = if st.browser.url.is_empty() {
        ("New tab", "Type a web address above.")
    } else {
        (
            st.browser.url.as_str(),
            "This page is simulated. Nothing else loads here.",
        )
    };
    let title_r = g.r(48.0, 240.0, 1032.0, 340.0);
    root.push(
        w.text(title_r, title, 50.0, Color::TEXT)
            .id(w.id("page_title")),
    );
    let body_r = g.r(48.0, 360.0, 1032.0, 600.0);
    root.push(
        w.text(body_r, body, 38.0, Color::TEXT_DIM)
            .align(Align::Wrap),
    );
    root
}
