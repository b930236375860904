//! Every other launchable app (Phone, Messages, Gmail, ...): a plain page with its label.

use super::super::packages::find_app;
use super::super::widgets::{Node, Widgets};
use crate::ui::{Align, Color};

/// The page of `package`.
pub fn screen(w: &Widgets<'_>, package: &str) -> Node {
    let w = w.with_package(package);
    let g = w.g;
    let label = find_app(package).map_or(package, |a| a.label);
    let mut root = w.page();
    root.push(w.app_bar(label, false, None));
    let label_r = g.r(0.0, 700.0, 1080.0, 820.0);
    root.push(
        w.text(label_r, label, 64.0, Color::TEXT)
            .align(Align::Center),
    );
    let line_r = g.r(0.0, 830.0, 1080.0, 920.0);
    let line = w.text(line_r, "Nothing to see here yet", 40.0, Color::TEXT_DIM);
    root.push(line.align(Align::Center));
    root
}
