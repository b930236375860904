//! Calculator (`com.android.calculator2`): the display and the keypad, and the arithmetic
//! behind them (`+ − × ÷` with parentheses).

use super::super::action::Action;
use super::super::widgets::{Node, Widgets};
use crate::ui::{Align, Color, Paint, TextStyle};

/// The package.
pub const PACKAGE: &str = "com.android.calculator2";

/// The keypad, row by row.
const KEYS: [[&str; 4]; 5] = [
    ["C", "(", ")", "÷"],
    ["7", "8", "9", "×"],
    ["4", "5", "6", "−"],
    ["1", "2", "3", "+"],
    ["0", ".", "⌫", "="],
];

/// The calculator screen.
pub fn screen(w: &Widgets<'_>) -> Node {
    let w = w.with_package(PACKAGE);
    let g = w.g;
    let mut root = w.page();
    let mut display = Node::frame(g.r(0.0, 0.0, 1080.0, 600.0)).paint(Paint::Fill(Color::WHITE));
    let result_r = g.r(40.0, 300.0, 1040.0, 560.0);
    let result = w.text(result_r, &w.st.calculator.display, 110.0, Color::TEXT);
    display.push(result.id(w.id("result")));
    root.push(display);
    for (r, row) in KEYS.iter().enumerate() {
        for (c, k) in row.iter().enumerate() {
            let x1 = c as f32 * 270.0;
            let y1 = 640.0 + r as f32 * 250.0;
            let ch = k.chars().next().unwrap_or(' ');
            let op = c == 3 || *k == "C";
            let color = if op {
                Color(232, 240, 254)
            } else {
                Color::SURFACE
            };
            let mut key = Node::new(
                "android.widget.Button",
                g.r(x1 + 12.0, y1 + 12.0, x1 + 258.0, y1 + 238.0),
            )
            .paint(Paint::Rounded(color, g.d(60.0) as f32))
            .tap(Action::Calc(ch))
            .id(w.id(&format!("key_{r}{c}")));
            key.text = (*k).to_owned();
            key.style = TextStyle {
                size: g.fs(70.0),
                color: Color::TEXT,
                align: Align::Center,
            };
            root.push(key);
        }
    }
    root
}
/// One calculator key press on `display`.
pub fn calc_key(display: &mut String, key: char) {
    let fresh = display == "0" || display == "Error";
    match key {
        'C' => *display = "0".to_owned(),
        '⌫' => {
            display.pop();
            if display.is_empty() || fresh {
                *display = "0".to_owned();
            }
        }
        '=' => {
            *display = match eval(display) {
                Some(v) if v.is_finite() => format_number(v),
                _ => "Error".to_owned(),
            }
        }
        c if c.is_ascii_digit() || c == '(' || c == '.' => {
            if fresh && c != '.' {
                display.clear();
            }
            display.push(c);
        }
        c => {
            if display == "Error" {
                *display = "0".to_owned();
            }
            display.push(c);
        }
    }
}

fn format_number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        let s = format!("{v:.10}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

/// Evaluates `+ − × ÷` with parentheses (also accepts ASCII `- * /`).
pub fn eval(expr: &str) -> Option<f64> {
    let chars: Vec<char> = expr.chars().filter(|c| !c.is_whitespace()).collect();
    let mut pos = 0;
    let v = parse_sum(&chars, &mut pos)?;
    (pos == chars.len()).then_some(v)
}

fn parse_sum(c: &[char], pos: &mut usize) -> Option<f64> {
    let mut v = parse_product(c, pos)?;
    while let Some(&op) = c.get(*pos) {
        match op {
            '+' => {
                *pos += 1;
                v += parse_product(c, pos)?;
            }
            '−' | '-' => {
                *pos += 1;
                v -= parse_product(c, pos)?;
            }
            _ => break,
        }
    }
    Some(v)
}

fn parse_product(c: &[char], pos: &mut usize) -> Option<f64> {
    let mut v = parse_atom(c, pos)?;
    while let Some(&op) = c.get(*pos) {
        match op {
            '×' | '*' => {
                *pos += 1;
                v *= parse_atom(c, pos)?;
            }
            '÷' | '/' => {
                *pos += 1;
                v /= parse_atom(c, pos)?;
            }
            _ => break,
        }
    }
    Some(v)
}

fn parse_atom(c: &[char], pos: &mut usize) -> Option<f64> {
    match c.get(*pos)? {
        '(' => {
            *pos += 1;
            let v = parse_sum(c, pos)?;
            (c.get(*pos) == Some(&')')).then(|| *pos += 1)?;
            Some(v)
        }
        '−' | '-' => {
            *pos += 1;
            parse_atom(c, pos).map(|v| -v)
        }
        _ => {
            let start = *pos;
            while c
                .get(*pos)
                .is_some_and(|ch| ch.is_ascii_digit() || *ch == '.')
            {
                *pos += 1;
            }
            c[start..*pos].iter().collect::<String>().parse().ok()
        }
    }
}
