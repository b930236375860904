//! The input methods' windows: the on-screen keyboard (letters with a one-shot shift, and
//! a digits-and-symbols page) and the ADB keyboard's bar.

use super::super::action::{Action, KeyCap};
use super::super::state::PhoneState;
use super::super::widgets::{Geo, Node};
use crate::ui::{Align, Color, Paint, Rect, TextStyle};

/// Rows of the on-screen keyboard for the current page.
pub fn keyboard_rows(st: &PhoneState) -> Vec<Vec<KeyCap>> {
    let chars = |s: &str| s.chars().map(KeyCap::Char).collect::<Vec<_>>();
    let bottom_row = vec![
        KeyCap::Symbols,
        KeyCap::Char(','),
        KeyCap::Space,
        KeyCap::Char('.'),
        KeyCap::Enter,
    ];
    if st.ui.symbols {
        let mut r3 = chars("*\"':;!?");
        r3.push(KeyCap::Backspace);
        vec![chars("1234567890"), chars("@#$_&-+()/"), r3, bottom_row]
    } else {
        let mut r3 = vec![KeyCap::Shift];
        r3.extend(chars("zxcvbnm"));
        r3.push(KeyCap::Backspace);
        vec![chars("qwertyuiop"), chars("asdfghjkl"), r3, bottom_row]
    }
}

/// The on-screen keyboard window, above the navigation bar.
pub fn window(st: &PhoneState, g: &Geo) -> Node {
    let top = g.keyboard_top(false);
    let bottom = g.nav_top();
    let mut kb = Node::frame(Rect::new(0, top, g.w, bottom))
        .paint(Paint::Fill(Color(232, 234, 237)))
        .id("com.google.android.inputmethod.latin:id/keyboard_view");
    kb.swallows_touch = true;
    let rows = keyboard_rows(st);
    let row_h = (bottom - top - g.d(40.0)) / rows.len() as i32;
    let key_w = g.w as f32 / 10.0;
    for (ri, row) in rows.iter().enumerate() {
        let widths: Vec<f32> = row.iter().map(|k| key_width(*k)).collect();
        let total: f32 = widths.iter().sum();
        let mut x = (g.w as f32 - total * key_w) / 2.0;
        let y1 = top + g.d(20.0) + row_h * ri as i32;
        for (k, wu) in row.iter().zip(widths) {
            let x1 = x as i32;
            let x2 = (x + wu * key_w) as i32;
            x += wu * key_w;
            let b = Rect::new(
                x1 + g.d(6.0),
                y1 + g.d(8.0),
                x2 - g.d(6.0),
                y1 + row_h - g.d(8.0),
            );
            kb.push(key(st, g, *k, b));
        }
    }
    kb
}

/// Width of a key in letter-key widths.
fn key_width(k: KeyCap) -> f32 {
    match k {
        KeyCap::Space => 4.0,
        KeyCap::Shift | KeyCap::Backspace | KeyCap::Symbols | KeyCap::Enter => 1.5,
        KeyCap::Char(_) => 1.0,
    }
}

/// One key and its label.
fn key(st: &PhoneState, g: &Geo, k: KeyCap, bounds: Rect) -> Node {
    let label = match k {
        KeyCap::Char(c) if st.ui.shift => c.to_uppercase().collect(),
        KeyCap::Char(c) => c.to_string(),
        KeyCap::Shift => "⇧".to_owned(),
        KeyCap::Backspace => "⌫".to_owned(),
        KeyCap::Enter => "↵".to_owned(),
        KeyCap::Space => "space".to_owned(),
        KeyCap::Symbols => if st.ui.symbols { "ABC" } else { "?123" }.to_owned(),
    };
    let mut key = Node::new("android.widget.Button", bounds)
        .paint(Paint::Rounded(Color::WHITE, g.d(14.0) as f32))
        .tap(Action::Key(k));
    key.text = label;
    key.style = TextStyle {
        size: g.fs(48.0),
        color: Color::TEXT,
        align: Align::Center,
    };
    key
}

/// The ADB keyboard's window: a bar that only says it is on.
pub fn adb_keyboard_bar(g: &Geo) -> Node {
    let b = Rect::new(0, g.keyboard_top(true), g.w, g.nav_top());
    let mut bar = Node::frame(b)
        .paint(Paint::Fill(Color(60, 64, 67)))
        .id("com.android.adbkeyboard:id/keyboard");
    bar.swallows_touch = true;
    bar.child(Node::label(b, "ADB Keyboard {ON}", g.fs(40.0), Color::WHITE).align(Align::Center))
}
