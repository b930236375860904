//! Synthetic but realistic 1080x2400 phone frames (RGBA): a settings list with a status bar,
//! and the changes an action typically causes. Shared by the tests and the bench.

#![allow(dead_code)]

pub const WIDTH: u32 = 1080;
pub const HEIGHT: u32 = 2400;
pub const STATUS_BAR_PX: u32 = 72;

#[derive(Clone)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Canvas {
    pub fn new(width: u32, height: u32, color: [u8; 3]) -> Self {
        let mut rgba = Vec::with_capacity((width * height * 4) as usize);
        for _ in 0..width * height {
            rgba.extend_from_slice(&[color[0], color[1], color[2], 255]);
        }
        Self {
            width,
            height,
            rgba,
        }
    }

    pub fn fill(&mut self, x: u32, y: u32, w: u32, h: u32, color: [u8; 3]) {
        for yy in y..(y + h).min(self.height) {
            for xx in x..(x + w).min(self.width) {
                let i = ((yy * self.width + xx) * 4) as usize;
                self.rgba[i..i + 3].copy_from_slice(&color);
            }
        }
    }

    /// Darkens every pixel, as a dialog's scrim does.
    pub fn dim(&mut self, percent: u32) {
        for p in self.rgba.chunks_exact_mut(4) {
            for c in &mut p[..3] {
                *c = (u32::from(*c) * percent / 100) as u8;
            }
        }
    }

    /// Pseudo-text: glyph blocks of varying width with a one-pixel anti-aliased edge, from
    /// `seed`, on a line of height `size` starting at (x, y). Returns the end x.
    pub fn text(&mut self, x: u32, y: u32, size: u32, chars: u32, seed: u32, ink: [u8; 3]) -> u32 {
        let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(12345);
        let mut cx = x;
        let edge = mix(ink, [255, 255, 255]);
        for _ in 0..chars {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let glyph_w = size / 3 + (state >> 16) % (size / 3);
            let glyph_h = size * 2 / 3 + (state >> 8) % (size / 3);
            let top = y + size - glyph_h;
            if !(state >> 24).is_multiple_of(7) {
                self.fill(cx, top, glyph_w, glyph_h, edge);
                self.fill(cx + 1, top + 1, glyph_w - 2, glyph_h - 2, ink);
            }
            cx += glyph_w + size / 8;
        }
        cx
    }
}

fn mix(a: [u8; 3], b: [u8; 3]) -> [u8; 3] {
    [0, 1, 2].map(|i| ((u32::from(a[i]) + u32::from(b[i])) / 2) as u8)
}

/// The status bar with a clock showing `minute`.
pub fn status_bar(c: &mut Canvas, minute: u32) {
    c.fill(0, 0, c.width, STATUS_BAR_PX, [32, 33, 36]);
    c.text(40, 18, 36, 2, 12, [240, 240, 240]);
    c.text(110, 18, 36, 2, minute, [240, 240, 240]);
    c.fill(c.width - 160, 24, 120, 28, [200, 200, 200]);
}

/// A settings list: status bar, app bar, rows with a title, a summary and a toggle.
pub fn settings_page(seed: u32) -> Canvas {
    page(seed, [255, 255, 255])
}

/// A settings-like list on a `background`.
pub fn page(seed: u32, background: [u8; 3]) -> Canvas {
    let mut c = Canvas::new(WIDTH, HEIGHT, background);
    status_bar(&mut c, 41);
    c.fill(0, STATUS_BAR_PX, WIDTH, 180, [26, 115, 232]);
    c.text(48, STATUS_BAR_PX + 60, 56, 8, seed, [255, 255, 255]);
    for row in 0..12 {
        let top = 300 + row * 170;
        c.text(48, top + 30, 44, 6 + row % 5, seed * 31 + row, [32, 33, 36]);
        c.text(
            48,
            top + 95,
            32,
            12 + row % 7,
            seed * 17 + row + 100,
            [95, 99, 104],
        );
        toggle(&mut c, row, row % 3 == 0);
        c.fill(48, top + 168, WIDTH - 96, 2, [232, 234, 237]);
    }
    c
}

pub fn toggle(c: &mut Canvas, row: u32, on: bool) {
    let (x, y) = (WIDTH - 180, 300 + row * 170 + 55);
    c.fill(
        x,
        y,
        110,
        56,
        if on { [138, 180, 248] } else { [189, 193, 198] },
    );
    let knob_x = if on { x + 58 } else { x + 4 };
    c.fill(
        knob_x,
        y + 4,
        48,
        48,
        if on { [26, 115, 232] } else { [255, 255, 255] },
    );
}

pub struct Case {
    pub name: &'static str,
    pub before: Canvas,
    pub after: Canvas,
}

pub fn no_change() -> Case {
    let before = settings_page(1);
    Case {
        name: "no change",
        after: before.clone(),
        before,
    }
}

/// One summary line's last two characters change (a counter ticking).
pub fn small_text_change() -> Case {
    let before = settings_page(1);
    let mut after = before.clone();
    after.fill(400, 300 + 4 * 170 + 95, 70, 32, [255, 255, 255]);
    after.text(400, 300 + 4 * 170 + 95, 32, 2, 999, [95, 99, 104]);
    Case {
        name: "small text change",
        before,
        after,
    }
}

pub fn toggle_flip() -> Case {
    let before = settings_page(1);
    let mut after = before.clone();
    toggle(&mut after, 4, true);
    Case {
        name: "toggle flips",
        before,
        after,
    }
}

/// The soft keyboard slides up over the bottom 860 px and a cursor appears in a field.
pub fn keyboard_appears() -> Case {
    let before = settings_page(1);
    let mut after = before.clone();
    let top = HEIGHT - 860;
    after.fill(0, top, WIDTH, 860, [232, 234, 237]);
    for r in 0..4 {
        for k in 0..10 {
            let (x, y) = (12 + k * 106, top + 90 + r * 170);
            after.fill(x, y, 96, 140, [255, 255, 255]);
            after.text(x + 34, y + 45, 40, 1, r * 10 + k, [32, 33, 36]);
        }
    }
    after.fill(48, 300 + 30, 4, 52, [26, 115, 232]);
    Case {
        name: "keyboard appears",
        before,
        after,
    }
}

/// A dialog card appears without a scrim.
pub fn dialog_appears() -> Case {
    let before = settings_page(1);
    let mut after = before.clone();
    after.fill(86, 850, 908, 640, [120, 120, 120]);
    after.fill(90, 854, 900, 632, [255, 255, 255]);
    after.text(140, 920, 52, 9, 7, [32, 33, 36]);
    after.text(140, 1040, 34, 20, 8, [95, 99, 104]);
    after.text(140, 1100, 34, 16, 9, [95, 99, 104]);
    after.text(700, 1380, 40, 6, 10, [26, 115, 232]);
    Case {
        name: "dialog appears",
        before,
        after,
    }
}

/// A dialog with a scrim: every pixel darkens.
pub fn dimmed_dialog() -> Case {
    let mut case = dialog_appears();
    case.name = "dimmed dialog (whole screen)";
    let mut after = case.before.clone();
    after.dim(40);
    after.fill(90, 854, 900, 632, [255, 255, 255]);
    after.text(140, 920, 52, 9, 7, [32, 33, 36]);
    case.after = after;
    case
}

/// Another app: a different list on another background under the same status bar.
pub fn full_screen_change() -> Case {
    let before = settings_page(1);
    let mut after = page(2, [248, 249, 250]);
    after.fill(0, STATUS_BAR_PX, WIDTH, 180, [52, 168, 83]);
    after.text(48, STATUS_BAR_PX + 60, 56, 5, 77, [255, 255, 255]);
    for row in 0..12 {
        after.fill(0, 300 + row * 170, 40, 160, [241, 243, 244]);
    }
    Case {
        name: "full-screen change",
        before,
        after,
    }
}

/// Only the clock in the status bar changes.
pub fn status_bar_only() -> Case {
    let before = settings_page(1);
    let mut after = before.clone();
    status_bar(&mut after, 42);
    Case {
        name: "status bar only",
        before,
        after,
    }
}

pub fn all() -> Vec<Case> {
    vec![
        no_change(),
        small_text_change(),
        toggle_flip(),
        keyboard_appears(),
        dialog_appears(),
        dimmed_dialog(),
        full_screen_change(),
        status_bar_only(),
    ]
}
