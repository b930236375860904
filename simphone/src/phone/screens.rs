//! Layouts: turns [`PhoneState`] into view trees, one function per screen, plus the system
//! chrome (status bar, navigation bar, keyboard). Positions are designed on a 1080-wide
//! canvas and scaled to the configured width.

use std::collections::BTreeMap;

use super::state::{Dialog, Field, PhoneState, Screen, ScrollKey, ADB_IME, APPS};
use super::{Action, KeyCap};
use crate::ui::{Align, Color, Node, Paint, Rect, TextStyle};

/// Icons per launcher page.
pub const ICONS_PER_PAGE: usize = 16;

/// Screen geometry in px, with the design-unit scale.
#[derive(Debug, Clone, Copy)]
pub struct Geo {
    /// px per design unit.
    pub s: f32,
    /// Screen width.
    pub w: i32,
    /// Screen height.
    pub h: i32,
}

impl Geo {
    /// For a screen of `width` x `height`.
    pub fn new(width: u32, height: u32) -> Self {
        let w = i32::try_from(width).unwrap_or(1080);
        let h = i32::try_from(height).unwrap_or(2400);
        Self {
            s: w as f32 / 1080.0,
            w,
            h,
        }
    }

    /// Design units to px.
    pub fn d(&self, v: f32) -> i32 {
        (v * self.s).round() as i32
    }

    /// Font size in px.
    pub fn fs(&self, v: f32) -> f32 {
        v * self.s
    }

    /// Status bar height.
    pub fn status_h(&self) -> i32 {
        self.d(80.0)
    }

    /// Navigation bar top.
    pub fn nav_top(&self) -> i32 {
        self.h - self.d(132.0)
    }

    /// Keyboard top (when shown).
    pub fn keyboard_top(&self, adb_ime: bool) -> i32 {
        self.nav_top()
            - if adb_ime {
                self.d(110.0)
            } else {
                self.d(800.0)
            }
    }

    /// A rectangle in design units, `y` measured from the top of the content area.
    pub fn r(&self, x1: f32, y1: f32, x2: f32, y2: f32) -> Rect {
        let top = self.status_h();
        Rect::new(self.d(x1), top + self.d(y1), self.d(x2), top + self.d(y2))
    }
}

/// A screen laid out.
#[derive(Debug)]
pub struct Layout {
    /// The app window (what `uiautomator dump` shows).
    pub app: Node,
    /// System windows drawn above it: status bar, keyboard, navigation bar.
    pub system: Vec<Node>,
    /// Largest scroll offset (design units) for each scroll region on screen.
    pub scroll_limits: BTreeMap<ScrollKey, i32>,
}

fn rid(package: &str, name: &str) -> String {
    format!("{package}:id/{name}")
}

fn text_node(g: &Geo, bounds: Rect, text: &str, size: f32, color: Color) -> Node {
    Node::label(bounds, text, g.fs(size), color)
}

fn button(g: &Geo, bounds: Rect, label: &str, action: Action, package: &str, id: &str) -> Node {
    let mut b = Node::new("android.widget.Button", bounds)
        .paint(Paint::Rounded(Color::ACCENT, g.d(40.0) as f32))
        .tap(action);
    b.text = label.to_owned();
    b.style = TextStyle {
        size: g.fs(40.0),
        color: Color::WHITE,
        align: Align::Center,
    };
    b.resource_id = rid(package, id);
    b
}

fn text_button(
    g: &Geo,
    bounds: Rect,
    label: &str,
    action: Action,
    package: &str,
    id: &str,
) -> Node {
    let mut b = Node::new("android.widget.Button", bounds).tap(action);
    b.text = label.to_owned();
    b.style = TextStyle {
        size: g.fs(40.0),
        color: Color::ACCENT,
        align: Align::Center,
    };
    b.resource_id = rid(package, id);
    b
}

// A field is its geometry plus its identity; splitting them into a struct would only move
// the same nine names one level down.
#[allow(clippy::too_many_arguments)]
fn field(
    g: &Geo,
    st: &PhoneState,
    bounds: Rect,
    f: Field,
    value: &str,
    hint: &str,
    package: &str,
    id: &str,
    multi: bool,
) -> Node {
    let focused = st.ui.focus == Some(f);
    let mut n = Node::new("android.widget.EditText", bounds)
        .paint(Paint::Field(focused))
        .tap(Action::Focus(f));
    n.text = value.to_owned();
    n.hint = hint.to_owned();
    n.focusable = true;
    n.focused = focused;
    n.long_clickable = true;
    n.resource_id = rid(package, id);
    n.style = TextStyle {
        size: g.fs(44.0),
        color: Color::TEXT,
        align: if multi { Align::Wrap } else { Align::Left },
    };
    n
}

fn app_bar(g: &Geo, package: &str, title: &str, back: bool, action: Option<Node>) -> Node {
    let mut bar = Node::new("android.view.ViewGroup", g.r(0.0, 0.0, 1080.0, 160.0))
        .paint(Paint::Fill(Color::WHITE))
        .id(rid(package, "toolbar"));
    let title_x = if back {
        let mut up = Node::new("android.widget.ImageButton", g.r(16.0, 24.0, 128.0, 136.0))
            .tap(Action::NavBack)
            .desc("Navigate up");
        up.text = String::new();
        bar.push(up.child(text_node(
            g,
            g.r(40.0, 24.0, 128.0, 136.0),
            "←",
            56.0,
            Color::TEXT,
        )));
        150.0
    } else {
        48.0
    };
    bar.push(
        text_node(
            g,
            g.r(title_x, 20.0, 760.0, 140.0),
            title,
            58.0,
            Color::TEXT,
        )
        .id(rid(package, "title")),
    );
    if let Some(action) = action {
        bar.push(action);
    }
    bar
}

fn fab(g: &Geo, bottom: i32, package: &str, desc: &str, action: Action) -> Node {
    let size = g.d(168.0);
    let x2 = g.w - g.d(48.0);
    let y2 = bottom - g.d(48.0);
    let mut n = Node::new(
        "android.widget.ImageButton",
        Rect::new(x2 - size, y2 - size, x2, y2),
    )
    .paint(Paint::Rounded(Color::ACCENT, g.d(48.0) as f32))
    .tap(action)
    .desc(desc)
    .id(rid(package, "fab"));
    n.text = String::new();
    let mut plus = text_node(g, n.bounds, "+", 90.0, Color::WHITE).align(Align::Center);
    plus.class = "android.widget.TextView";
    n.child(plus)
}

/// A vertical list of `count` rows of `row_h` design units between `top` and `bottom` px,
/// scrolled by the stored offset. Returns the list node and its scroll limit.
#[allow(clippy::too_many_arguments)]
fn scroll_list(
    g: &Geo,
    st: &PhoneState,
    key: ScrollKey,
    top: i32,
    bottom: i32,
    row_h: f32,
    count: usize,
    package: &str,
    id: &str,
    mut row: impl FnMut(usize, Rect) -> Node,
) -> (Node, i32) {
    let viewport_d = ((bottom - top) as f32 / g.s) as i32;
    let total_d = (row_h * count as f32) as i32 + 200; // room below the last row for the FAB
    let limit = (total_d - viewport_d).max(0);
    let offset = st.ui.scroll.get(&key).copied().unwrap_or(0).clamp(0, limit);
    let view = Rect::new(0, top, g.w, bottom);
    let mut list =
        Node::new("androidx.recyclerview.widget.RecyclerView", view).id(rid(package, id));
    list.scrollable = limit > 0;
    list.scroll_key = Some(key);
    for i in 0..count {
        let y1 = top + g.d(row_h * i as f32 - offset as f32);
        let y2 = y1 + g.d(row_h);
        let rect = Rect::new(0, y1, g.w, y2);
        if rect.intersect(&view).is_empty() {
            continue;
        }
        let mut n = row(i, rect);
        clip_bounds(&mut n, &view);
        list.push(n);
    }
    (list, limit)
}

/// Clips dumped bounds to the visible region, as uiautomator reports them.
fn clip_bounds(node: &mut Node, view: &Rect) {
    node.bounds = node.bounds.intersect(view);
    for c in &mut node.children {
        clip_bounds(c, view);
    }
}

fn divider(g: &Geo, rect: Rect) -> Node {
    Node::frame(Rect::new(
        rect.x1 + g.d(48.0),
        rect.y2 - 2,
        rect.x2,
        rect.y2,
    ))
    .paint(Paint::Fill(Color(218, 220, 224)))
}

/// Lays out the whole screen.
pub fn layout(st: &PhoneState, g: &Geo, model: &str) -> Layout {
    let mut limits = BTreeMap::new();
    let adb_ime = st.ime.current == ADB_IME;
    let keyboard = st.ui.focus.is_some();
    let content_bottom = if keyboard {
        g.keyboard_top(adb_ime)
    } else {
        g.nav_top()
    };
    let screen = st.ui.stack.last().cloned().unwrap_or(Screen::Launcher);
    let mut app = Node::frame(Rect::new(0, 0, g.w, g.h)).paint(Paint::Fill(Color::BACKGROUND));
    let content = match &screen {
        Screen::Launcher => launcher(st, g),
        Screen::Recents => recents(st, g),
        Screen::Settings => settings(st, g, model),
        Screen::Contacts => contacts(st, g, content_bottom, &mut limits),
        Screen::ContactDetail { index } => contact_detail(st, g, *index),
        Screen::ContactEditor => contact_editor(st, g),
        Screen::Notes => notes(st, g, content_bottom, &mut limits),
        Screen::NoteEditor { index } => note_editor(st, g, *index, content_bottom),
        Screen::Alarms => alarms(st, g, content_bottom, &mut limits),
        Screen::AlarmPicker => alarm_picker(st, g),
        Screen::Calculator => calculator(st, g),
        Screen::Browser => browser(st, g),
        Screen::Generic { package } => generic(g, package),
    };
    app.push(content);
    if let Some(dialog) = &st.ui.dialog {
        app.push(dialog_node(st, g, dialog));
    }
    let mut system = vec![status_bar(st, g)];
    if keyboard {
        system.push(if adb_ime {
            adb_keyboard_bar(g)
        } else {
            keyboard_node(st, g)
        });
    }
    system.push(nav_bar(g));
    Layout {
        app,
        system,
        scroll_limits: limits,
    }
}

fn status_bar(st: &PhoneState, g: &Geo) -> Node {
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
    bar.push(
        Node::label(
            Rect::new(g.d(48.0), 0, g.d(400.0), g.status_h()),
            st.clock.clone(),
            g.fs(40.0),
            fg,
        )
        .id("com.android.systemui:id/clock"),
    );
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
    let text = icons.join("  ");
    bar.push(
        Node::label(
            Rect::new(g.d(560.0), 0, g.w - g.d(40.0), g.status_h()),
            text,
            g.fs(36.0),
            fg,
        )
        .align(Align::Left),
    );
    bar
}

fn nav_bar(g: &Geo) -> Node {
    let top = g.nav_top();
    let mut bar = Node::frame(Rect::new(0, top, g.w, g.h))
        .paint(Paint::Fill(Color(32, 33, 36)))
        .id("com.android.systemui:id/navigation_bar");
    bar.swallows_touch = true;
    for (i, (glyph, desc, action)) in [
        ("◀", "Back", Action::NavBack),
        ("●", "Home", Action::NavHome),
        ("■", "Overview", Action::NavRecents),
    ]
    .into_iter()
    .enumerate()
    {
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

/// Rows of the on-screen keyboard for the current page.
pub fn keyboard_rows(st: &PhoneState) -> Vec<Vec<KeyCap>> {
    let chars = |s: &str| s.chars().map(KeyCap::Char).collect::<Vec<_>>();
    if st.ui.symbols {
        let mut r3 = chars("*\"':;!?");
        r3.push(KeyCap::Backspace);
        vec![
            chars("1234567890"),
            chars("@#$_&-+()/"),
            r3,
            vec![
                KeyCap::Symbols,
                KeyCap::Char(','),
                KeyCap::Space,
                KeyCap::Char('.'),
                KeyCap::Enter,
            ],
        ]
    } else {
        let mut r3 = vec![KeyCap::Shift];
        r3.extend(chars("zxcvbnm"));
        r3.push(KeyCap::Backspace);
        vec![
            chars("qwertyuiop"),
            chars("asdfghjkl"),
            r3,
            vec![
                KeyCap::Symbols,
                KeyCap::Char(','),
                KeyCap::Space,
                KeyCap::Char('.'),
                KeyCap::Enter,
            ],
        ]
    }
}

fn keyboard_node(st: &PhoneState, g: &Geo) -> Node {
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
        let widths: Vec<f32> = row
            .iter()
            .map(|k| match k {
                KeyCap::Space => 4.0,
                KeyCap::Shift | KeyCap::Backspace | KeyCap::Symbols | KeyCap::Enter => 1.5,
                KeyCap::Char(_) => 1.0,
            })
            .collect();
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
            let label = match k {
                KeyCap::Char(c) if st.ui.shift => c.to_uppercase().collect(),
                KeyCap::Char(c) => c.to_string(),
                KeyCap::Shift => "⇧".to_owned(),
                KeyCap::Backspace => "⌫".to_owned(),
                KeyCap::Enter => "↵".to_owned(),
                KeyCap::Space => "space".to_owned(),
                KeyCap::Symbols => if st.ui.symbols { "ABC" } else { "?123" }.to_owned(),
            };
            let mut key = Node::new("android.widget.Button", b)
                .paint(Paint::Rounded(Color::WHITE, g.d(14.0) as f32))
                .tap(Action::Key(*k));
            key.text = label;
            key.style = TextStyle {
                size: g.fs(48.0),
                color: Color::TEXT,
                align: Align::Center,
            };
            kb.push(key);
        }
    }
    kb
}

fn adb_keyboard_bar(g: &Geo) -> Node {
    let b = Rect::new(0, g.keyboard_top(true), g.w, g.nav_top());
    let mut bar = Node::frame(b)
        .paint(Paint::Fill(Color(60, 64, 67)))
        .id("com.android.adbkeyboard:id/keyboard");
    bar.swallows_touch = true;
    bar.child(Node::label(b, "ADB Keyboard {ON}", g.fs(40.0), Color::WHITE).align(Align::Center))
}

fn launcher(st: &PhoneState, g: &Geo) -> Node {
    let pkg = super::state::LAUNCHER_PACKAGE;
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()))
        .paint(Paint::Fill(Color(32, 33, 36)))
        .id(rid(pkg, "workspace"));
    let pages = APPS.len().div_ceil(ICONS_PER_PAGE);
    let page = st.ui.launcher_page.min(pages.saturating_sub(1));
    // A search bar that is only decoration: taps on it go nowhere.
    let mut search = Node::frame(g.r(60.0, 40.0, 1020.0, 170.0))
        .paint(Paint::Rounded(Color(60, 64, 67), g.d(65.0) as f32))
        .id(rid(pkg, "search_container"));
    search.swallows_touch = true;
    search.push(text_node(
        g,
        g.r(120.0, 40.0, 1000.0, 170.0),
        "Search",
        42.0,
        Color(189, 193, 198),
    ));
    root.push(search);
    for (slot, app) in APPS
        .iter()
        .skip(page * ICONS_PER_PAGE)
        .take(ICONS_PER_PAGE)
        .enumerate()
    {
        let col = (slot % 4) as f32;
        let row = (slot / 4) as f32;
        let x1 = 20.0 + col * 260.0;
        let y1 = 260.0 + row * 400.0;
        let cell = g.r(x1, y1, x1 + 260.0, y1 + 340.0);
        let mut icon = Node::new("android.widget.TextView", cell)
            .tap(Action::Launch(app.package.to_owned()))
            .desc(app.label);
        icon.text = app.label.to_owned();
        icon.resource_id = rid(pkg, "icon");
        icon.style = TextStyle {
            size: 0.0,
            color: Color::WHITE,
            align: Align::Center,
        };
        let (r, gg, b) = app.color;
        let circle = g.r(x1 + 50.0, y1 + 20.0, x1 + 210.0, y1 + 180.0);
        let mut disc = Node::frame(circle).paint(Paint::Circle(Color(r, gg, b)));
        disc.push(
            Node::label(
                circle,
                app.label
                    .chars()
                    .next()
                    .map(String::from)
                    .unwrap_or_default(),
                g.fs(80.0),
                Color::WHITE,
            )
            .align(Align::Center),
        );
        icon.push(disc);
        icon.push(
            Node::label(
                g.r(x1, y1 + 200.0, x1 + 260.0, y1 + 270.0),
                app.label,
                g.fs(36.0),
                Color::WHITE,
            )
            .align(Align::Center),
        );
        root.push(icon);
    }
    // Page dots.
    for p in 0..pages {
        let cx = 540.0 + (p as f32 - (pages as f32 - 1.0) / 2.0) * 60.0;
        let color = if p == page {
            Color::WHITE
        } else {
            Color(128, 134, 139)
        };
        let mut dot = Node::frame(g.r(cx - 14.0, 1900.0, cx + 14.0, 1928.0))
            .paint(Paint::Circle(color))
            .tap(Action::LauncherPage(p));
        dot.selected = p == page;
        dot.content_desc = format!("Page {} of {}", p + 1, pages);
        root.push(dot);
    }
    root
}

fn recents(st: &PhoneState, g: &Geo) -> Node {
    let pkg = "com.android.systemui";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()))
        .paint(Paint::Fill(Color(60, 64, 67)))
        .id(rid(pkg, "overview"));
    if st.ui.recents.is_empty() {
        root.push(
            text_node(
                g,
                g.r(0.0, 800.0, 1080.0, 900.0),
                "No recent items",
                44.0,
                Color::WHITE,
            )
            .align(Align::Center),
        );
        return root;
    }
    for (i, package) in st.ui.recents.iter().take(6).enumerate() {
        let label = super::state::find_app(package).map_or(package.as_str(), |a| a.label);
        let y1 = 60.0 + i as f32 * 260.0;
        let card = Node::frame(g.r(90.0, y1, 990.0, y1 + 220.0))
            .paint(Paint::Rounded(Color::WHITE, g.d(30.0) as f32))
            .tap(Action::RecentsOpen(package.clone()))
            .desc(label)
            .id(rid(pkg, "task"));
        root.push(card.child(text_node(
            g,
            g.r(140.0, y1, 940.0, y1 + 220.0),
            label,
            50.0,
            Color::TEXT,
        )));
    }
    root.push(text_button(
        g,
        g.r(340.0, 1700.0, 740.0, 1820.0),
        "Clear all",
        Action::RecentsClear,
        pkg,
        "clear_all",
    ));
    root
}

fn settings(st: &PhoneState, g: &Geo, model: &str) -> Node {
    let pkg = "com.android.settings";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    root.push(app_bar(g, pkg, "Settings", false, None));
    // A suggestion banner that does nothing when tapped (agents often try).
    let mut banner = Node::frame(g.r(40.0, 180.0, 1040.0, 360.0))
        .paint(Paint::Rounded(Color(232, 240, 254), g.d(30.0) as f32))
        .id(rid(pkg, "suggestion_banner"));
    banner.swallows_touch = true;
    banner.push(text_node(
        g,
        g.r(90.0, 200.0, 1000.0, 270.0),
        "Finish setting up your phone",
        44.0,
        Color::TEXT,
    ));
    banner.push(text_node(
        g,
        g.r(90.0, 270.0, 1000.0, 340.0),
        "Add a fingerprint and a backup account",
        34.0,
        Color::TEXT_DIM,
    ));
    root.push(banner);
    let toggles = [
        (
            "Wi-Fi",
            if st.settings.wifi {
                "Connected to SimNet"
            } else {
                "Off"
            },
            st.settings.wifi,
            Action::ToggleWifi,
            "wifi",
        ),
        (
            "Bluetooth",
            if st.settings.bluetooth { "On" } else { "Off" },
            st.settings.bluetooth,
            Action::ToggleBluetooth,
            "bluetooth",
        ),
        (
            "Airplane mode",
            if st.settings.airplane_mode {
                "On"
            } else {
                "Off"
            },
            st.settings.airplane_mode,
            Action::ToggleAirplane,
            "airplane",
        ),
    ];
    for (i, (title, summary, on, action, id)) in toggles.into_iter().enumerate() {
        let y1 = 400.0 + i as f32 * 180.0;
        let mut row = Node::new(
            "android.widget.LinearLayout",
            g.r(0.0, y1, 1080.0, y1 + 180.0),
        )
        .tap(action.clone())
        .id(rid(pkg, &format!("row_{id}")));
        row.push(
            text_node(
                g,
                g.r(48.0, y1 + 20.0, 800.0, y1 + 100.0),
                title,
                46.0,
                Color::TEXT,
            )
            .id(rid(pkg, "title")),
        );
        row.push(
            text_node(
                g,
                g.r(48.0, y1 + 95.0, 800.0, y1 + 160.0),
                summary,
                34.0,
                Color::TEXT_DIM,
            )
            .id(rid(pkg, "summary")),
        );
        let mut sw = Node::new(
            "android.widget.Switch",
            g.r(860.0, y1 + 50.0, 1020.0, y1 + 130.0),
        )
        .paint(Paint::Switch(on))
        .tap(action);
        sw.checkable = true;
        sw.checked = on;
        sw.text = if on { "ON" } else { "OFF" }.to_owned();
        sw.style.size = 0.0;
        sw.resource_id = rid(pkg, &format!("switch_{id}"));
        row.push(sw);
        let row_rect = row.bounds;
        row.push(divider(g, row_rect));
        root.push(row);
    }
    let y1 = 960.0;
    root.push(
        text_node(
            g,
            g.r(48.0, y1, 900.0, y1 + 80.0),
            "Brightness level",
            46.0,
            Color::TEXT,
        )
        .id(rid(pkg, "brightness_title")),
    );
    root.push(
        text_node(
            g,
            g.r(860.0, y1, 1040.0, y1 + 80.0),
            &format!("{}%", st.settings.brightness),
            40.0,
            Color::TEXT_DIM,
        )
        .id(rid(pkg, "brightness_value")),
    );
    let mut slider = Node::new(
        "android.widget.SeekBar",
        g.r(60.0, y1 + 90.0, 1020.0, y1 + 190.0),
    )
    .paint(Paint::Slider(f32::from(st.settings.brightness) / 100.0))
    .tap(Action::Brightness)
    .id(rid(pkg, "brightness_slider"))
    .desc("Brightness");
    slider.text = st.settings.brightness.to_string();
    slider.style.size = 0.0;
    root.push(slider);
    let y1 = 1240.0;
    root.push(text_node(
        g,
        g.r(48.0, y1, 1040.0, y1 + 80.0),
        "About phone",
        46.0,
        Color::TEXT,
    ));
    root.push(
        text_node(
            g,
            g.r(48.0, y1 + 80.0, 1040.0, y1 + 150.0),
            model,
            34.0,
            Color::TEXT_DIM,
        )
        .id(rid(pkg, "device_model")),
    );
    root
}

fn sorted_contacts(st: &PhoneState) -> Vec<usize> {
    let q = st.ui.contact_query.to_lowercase();
    let mut idx: Vec<usize> = (0..st.contacts.len())
        .filter(|i| {
            q.is_empty()
                || st.contacts[*i].name.to_lowercase().contains(&q)
                || st.contacts[*i].phone.contains(&q)
        })
        .collect();
    idx.sort_by(|a, b| {
        st.contacts[*a]
            .name
            .to_lowercase()
            .cmp(&st.contacts[*b].name.to_lowercase())
    });
    idx
}

fn contacts(st: &PhoneState, g: &Geo, bottom: i32, limits: &mut BTreeMap<ScrollKey, i32>) -> Node {
    let pkg = "com.android.contacts";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    let visible = sorted_contacts(st);
    let top = g.r(0.0, 330.0, 0.0, 330.0).y1;
    let (list, limit) = scroll_list(
        g,
        st,
        ScrollKey::Contacts,
        top,
        bottom,
        170.0,
        visible.len(),
        pkg,
        "contact_list",
        |i, rect| {
            let c = &st.contacts[visible[i]];
            let mut row = Node::new("android.view.ViewGroup", rect)
                .tap(Action::ContactOpen(visible[i]))
                .id(rid(pkg, "contact_row"));
            let circle = Rect::new(
                g.d(48.0),
                rect.y1 + g.d(25.0),
                g.d(168.0),
                rect.y1 + g.d(145.0),
            );
            let initial = c.name.chars().next().map(String::from).unwrap_or_default();
            row.push(
                Node::frame(circle)
                    .paint(Paint::Circle(Color(3, 155, 229)))
                    .child(
                        Node::label(circle, initial, g.fs(56.0), Color::WHITE).align(Align::Center),
                    ),
            );
            row.push(
                Node::label(
                    Rect::new(g.d(210.0), rect.y1, g.w - g.d(40.0), rect.y2),
                    c.name.clone(),
                    g.fs(46.0),
                    Color::TEXT,
                )
                .id(rid(pkg, "cliv_name_textview")),
            );
            row
        },
    );
    limits.insert(ScrollKey::Contacts, limit);
    root.push(list);
    root.push(app_bar(g, pkg, "Contacts", false, None));
    let mut search_bg =
        Node::frame(g.r(0.0, 160.0, 1080.0, 330.0)).paint(Paint::Fill(Color::BACKGROUND));
    search_bg.push(field(
        g,
        st,
        g.r(40.0, 180.0, 1040.0, 310.0),
        Field::ContactSearch,
        &st.ui.contact_query,
        "Search contacts",
        pkg,
        "search_view",
        false,
    ));
    root.push(search_bg);
    if visible.is_empty() {
        root.push(
            text_node(
                g,
                g.r(0.0, 600.0, 1080.0, 700.0),
                "No contacts",
                44.0,
                Color::TEXT_DIM,
            )
            .align(Align::Center),
        );
    }
    root.push(fab(g, bottom, pkg, "Create contact", Action::ContactNew));
    root
}

fn contact_detail(st: &PhoneState, g: &Geo, index: usize) -> Node {
    let pkg = "com.android.contacts";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    root.push(app_bar(g, pkg, "Contact", true, None));
    if let Some(c) = st.contacts.get(index) {
        let circle = g.r(390.0, 220.0, 690.0, 520.0);
        let initial = c.name.chars().next().map(String::from).unwrap_or_default();
        root.push(
            Node::frame(circle)
                .paint(Paint::Circle(Color(3, 155, 229)))
                .child(
                    Node::label(circle, initial, g.fs(140.0), Color::WHITE).align(Align::Center),
                ),
        );
        root.push(
            text_node(
                g,
                g.r(0.0, 560.0, 1080.0, 680.0),
                &c.name,
                64.0,
                Color::TEXT,
            )
            .align(Align::Center)
            .id(rid(pkg, "large_title")),
        );
        root.push(text_node(
            g,
            g.r(48.0, 760.0, 1040.0, 840.0),
            "Phone",
            34.0,
            Color::TEXT_DIM,
        ));
        root.push(
            text_node(
                g,
                g.r(48.0, 830.0, 1040.0, 920.0),
                &c.phone,
                48.0,
                Color::TEXT,
            )
            .id(rid(pkg, "header")),
        );
    }
    root
}

fn contact_editor(st: &PhoneState, g: &Geo) -> Node {
    let pkg = "com.android.contacts";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    let save = button(
        g,
        g.r(800.0, 30.0, 1040.0, 130.0),
        "Save",
        Action::ContactSave,
        pkg,
        "editor_menu_save_button",
    );
    root.push(app_bar(g, pkg, "Create contact", true, Some(save)));
    root.push(field(
        g,
        st,
        g.r(48.0, 220.0, 1032.0, 360.0),
        Field::ContactName,
        &st.ui.contact_name,
        "Name",
        pkg,
        "name_field",
        false,
    ));
    root.push(field(
        g,
        st,
        g.r(48.0, 420.0, 1032.0, 560.0),
        Field::ContactPhone,
        &st.ui.contact_phone,
        "Phone",
        pkg,
        "phone_field",
        false,
    ));
    root
}

fn notes(st: &PhoneState, g: &Geo, bottom: i32, limits: &mut BTreeMap<ScrollKey, i32>) -> Node {
    let pkg = "com.simphone.notes";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    let top = g.r(0.0, 160.0, 0.0, 160.0).y1;
    let (list, limit) = scroll_list(
        g,
        st,
        ScrollKey::Notes,
        top,
        bottom,
        190.0,
        st.notes.len(),
        pkg,
        "notes_list",
        |i, rect| {
            let n = &st.notes[i];
            let mut row = Node::new("android.view.ViewGroup", rect)
                .tap(Action::NoteOpen(i))
                .long_press(Action::NoteMenu(i))
                .id(rid(pkg, "note_item"));
            row.push(
                Node::label(
                    Rect::new(
                        g.d(48.0),
                        rect.y1 + g.d(20.0),
                        g.w - g.d(48.0),
                        rect.y1 + g.d(100.0),
                    ),
                    n.title.clone(),
                    g.fs(48.0),
                    Color::TEXT,
                )
                .id(rid(pkg, "note_title")),
            );
            row.push(
                Node::label(
                    Rect::new(
                        g.d(48.0),
                        rect.y1 + g.d(100.0),
                        g.w - g.d(48.0),
                        rect.y1 + g.d(170.0),
                    ),
                    n.body.replace('\n', " "),
                    g.fs(36.0),
                    Color::TEXT_DIM,
                )
                .id(rid(pkg, "note_preview")),
            );
            row.push(divider(g, rect));
            row
        },
    );
    limits.insert(ScrollKey::Notes, limit);
    root.push(list);
    root.push(app_bar(g, pkg, "Notes", false, None));
    if st.notes.is_empty() {
        root.push(
            text_node(
                g,
                g.r(0.0, 600.0, 1080.0, 700.0),
                "No notes yet",
                44.0,
                Color::TEXT_DIM,
            )
            .align(Align::Center),
        );
    }
    root.push(fab(g, bottom, pkg, "New note", Action::NoteNew));
    root
}

fn note_editor(st: &PhoneState, g: &Geo, index: Option<usize>, bottom: i32) -> Node {
    let pkg = "com.simphone.notes";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    let save = button(
        g,
        g.r(800.0, 30.0, 1040.0, 130.0),
        "Save",
        Action::NoteSave,
        pkg,
        "save",
    );
    let title = if index.is_some() {
        "Edit note"
    } else {
        "New note"
    };
    root.push(app_bar(g, pkg, title, true, Some(save)));
    root.push(text_node(
        g,
        g.r(48.0, 180.0, 1032.0, 230.0),
        "Title",
        32.0,
        Color::TEXT_DIM,
    ));
    root.push(field(
        g,
        st,
        g.r(48.0, 230.0, 1032.0, 360.0),
        Field::NoteTitle,
        &st.ui.note_title,
        "Title",
        pkg,
        "title_input",
        false,
    ));
    root.push(text_node(
        g,
        g.r(48.0, 400.0, 1032.0, 450.0),
        "Note",
        32.0,
        Color::TEXT_DIM,
    ));
    let body_bottom = ((bottom - g.status_h()) as f32 / g.s - 40.0).max(560.0);
    root.push(field(
        g,
        st,
        g.r(48.0, 450.0, 1032.0, body_bottom),
        Field::NoteBody,
        &st.ui.note_body,
        "Write something",
        pkg,
        "body_input",
        true,
    ));
    root
}

fn alarms(st: &PhoneState, g: &Geo, bottom: i32, limits: &mut BTreeMap<ScrollKey, i32>) -> Node {
    let pkg = "com.android.deskclock";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    let top = g.r(0.0, 160.0, 0.0, 160.0).y1;
    let (list, limit) = scroll_list(
        g,
        st,
        ScrollKey::Alarms,
        top,
        bottom,
        220.0,
        st.alarms.len(),
        pkg,
        "alarm_recycler_view",
        |i, rect| {
            let a = &st.alarms[i];
            let mut row = Node::new("android.view.ViewGroup", rect)
                .long_press(Action::AlarmMenu(i))
                .id(rid(pkg, "alarm_item"));
            row.swallows_touch = true;
            let color = if a.enabled {
                Color::TEXT
            } else {
                Color::TEXT_DIM
            };
            row.push(
                Node::label(
                    Rect::new(g.d(48.0), rect.y1, g.d(700.0), rect.y2),
                    format!("{:02}:{:02}", a.hour, a.minute),
                    g.fs(90.0),
                    color,
                )
                .id(rid(pkg, "digital_clock")),
            );
            let mut sw = Node::new(
                "android.widget.Switch",
                Rect::new(
                    g.d(860.0),
                    rect.y1 + g.d(70.0),
                    g.d(1020.0),
                    rect.y1 + g.d(150.0),
                ),
            )
            .paint(Paint::Switch(a.enabled))
            .tap(Action::AlarmToggle(i))
            .id(rid(pkg, "onoff"));
            sw.checkable = true;
            sw.checked = a.enabled;
            sw.text = if a.enabled { "ON" } else { "OFF" }.to_owned();
            sw.style.size = 0.0;
            row.push(sw);
            row.push(divider(g, rect));
            row
        },
    );
    limits.insert(ScrollKey::Alarms, limit);
    root.push(list);
    root.push(app_bar(g, pkg, "Alarm", false, None));
    if st.alarms.is_empty() {
        root.push(
            text_node(
                g,
                g.r(0.0, 600.0, 1080.0, 700.0),
                "No alarms",
                44.0,
                Color::TEXT_DIM,
            )
            .align(Align::Center),
        );
    }
    root.push(fab(g, bottom, pkg, "Add alarm", Action::AlarmNew));
    root
}

fn alarm_picker(st: &PhoneState, g: &Geo) -> Node {
    let pkg = "com.android.deskclock";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    root.push(app_bar(g, pkg, "Set alarm", true, None));
    let columns = [
        (
            180.0,
            st.ui.alarm_hour,
            Action::AlarmHour(1),
            Action::AlarmHour(-1),
            "hour",
        ),
        (
            600.0,
            st.ui.alarm_minute,
            Action::AlarmMinute(1),
            Action::AlarmMinute(-1),
            "minute",
        ),
    ];
    for (x, value, up, down, id) in columns {
        let mut up_b = text_button(
            g,
            g.r(x, 300.0, x + 300.0, 460.0),
            "▲",
            up,
            pkg,
            &format!("{id}_up"),
        );
        up_b.content_desc = format!("Increase {id}");
        up_b.style.size = g.fs(70.0);
        root.push(up_b);
        root.push(
            text_node(
                g,
                g.r(x, 470.0, x + 300.0, 690.0),
                &format!("{value:02}"),
                160.0,
                Color::TEXT,
            )
            .align(Align::Center)
            .id(rid(pkg, id)),
        );
        let mut down_b = text_button(
            g,
            g.r(x, 700.0, x + 300.0, 860.0),
            "▼",
            down,
            pkg,
            &format!("{id}_down"),
        );
        down_b.content_desc = format!("Decrease {id}");
        down_b.style.size = g.fs(70.0);
        root.push(down_b);
    }
    root.push(
        text_node(g, g.r(480.0, 470.0, 600.0, 690.0), ":", 160.0, Color::TEXT).align(Align::Center),
    );
    root.push(text_button(
        g,
        g.r(380.0, 1000.0, 680.0, 1120.0),
        "Cancel",
        Action::NavBack,
        pkg,
        "cancel",
    ));
    root.push(button(
        g,
        g.r(720.0, 1000.0, 1000.0, 1120.0),
        "OK",
        Action::AlarmSave,
        pkg,
        "ok",
    ));
    root
}

fn calculator(st: &PhoneState, g: &Geo) -> Node {
    let pkg = "com.android.calculator2";
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    let mut display = Node::frame(g.r(0.0, 0.0, 1080.0, 600.0)).paint(Paint::Fill(Color::WHITE));
    display.push(
        text_node(
            g,
            g.r(40.0, 300.0, 1040.0, 560.0),
            &st.calculator.display,
            110.0,
            Color::TEXT,
        )
        .id(rid(pkg, "result")),
    );
    root.push(display);
    let keys = [
        ["C", "(", ")", "÷"],
        ["7", "8", "9", "×"],
        ["4", "5", "6", "−"],
        ["1", "2", "3", "+"],
        ["0", ".", "⌫", "="],
    ];
    for (r, row) in keys.iter().enumerate() {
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
            .id(rid(pkg, &format!("key_{r}{c}")));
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

fn browser(st: &PhoneState, g: &Geo) -> Node {
    let pkg = "com.android.chrome";
    let mut root =
        Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top())).paint(Paint::Fill(Color::WHITE));
    let value = if st.ui.focus == Some(Field::BrowserUrl) {
        st.ui.browser_input.clone()
    } else {
        st.browser.url.clone()
    };
    root.push(field(
        g,
        st,
        g.r(30.0, 20.0, 1050.0, 150.0),
        Field::BrowserUrl,
        &value,
        "Search or type web address",
        pkg,
        "url_bar",
        false,
    ));
    let (title, body) = if st.browser.url.is_empty() {
        ("New tab".to_owned(), "Type a web address above.".to_owned())
    } else {
        (
            st.browser.url.clone(),
            "This page is simulated. Nothing else loads here.".to_owned(),
        )
    };
    root.push(
        text_node(
            g,
            g.r(48.0, 240.0, 1032.0, 340.0),
            &title,
            50.0,
            Color::TEXT,
        )
        .id(rid(pkg, "page_title")),
    );
    root.push(
        text_node(
            g,
            g.r(48.0, 360.0, 1032.0, 600.0),
            &body,
            38.0,
            Color::TEXT_DIM,
        )
        .align(Align::Wrap),
    );
    root
}

fn generic(g: &Geo, package: &str) -> Node {
    let label = super::state::find_app(package).map_or(package, |a| a.label);
    let mut root = Node::frame(Rect::new(0, g.status_h(), g.w, g.nav_top()));
    root.push(app_bar(g, package, label, false, None));
    root.push(
        text_node(g, g.r(0.0, 700.0, 1080.0, 820.0), label, 64.0, Color::TEXT).align(Align::Center),
    );
    root.push(
        text_node(
            g,
            g.r(0.0, 830.0, 1080.0, 920.0),
            "Nothing to see here yet",
            40.0,
            Color::TEXT_DIM,
        )
        .align(Align::Center),
    );
    root
}

fn dialog_node(st: &PhoneState, g: &Geo, dialog: &Dialog) -> Node {
    let pkg = st.ui.stack.last().map_or("android", |s| match s {
        Screen::Settings => "com.android.settings",
        Screen::Notes | Screen::NoteEditor { .. } => "com.simphone.notes",
        Screen::Alarms => "com.android.deskclock",
        _ => "android",
    });
    let mut scrim = Node::frame(Rect::new(0, 0, g.w, g.h))
        .paint(Paint::Scrim)
        .tap(Action::DismissDialog);
    scrim.clickable = false;
    let panel_r = g.r(80.0, 700.0, 1000.0, 1200.0);
    let mut panel = Node::frame(panel_r)
        .paint(Paint::Rounded(Color::WHITE, g.d(40.0) as f32))
        .id(rid(pkg, "parentPanel"));
    panel.swallows_touch = true;
    let title_r = g.r(140.0, 740.0, 960.0, 840.0);
    let msg_r = g.r(140.0, 850.0, 960.0, 1050.0);
    match dialog {
        Dialog::NoteMenu { index } => {
            let name = st.notes.get(*index).map_or("", |n| n.title.as_str());
            panel.push(text_node(g, title_r, name, 50.0, Color::TEXT).id(rid(pkg, "alertTitle")));
            for (i, (label, action)) in [
                ("Edit", Action::NoteEdit(*index)),
                ("Delete", Action::NoteDelete(*index)),
            ]
            .into_iter()
            .enumerate()
            {
                let y = 860.0 + i as f32 * 140.0;
                let mut item =
                    Node::new("android.widget.TextView", g.r(80.0, y, 1000.0, y + 130.0))
                        .tap(action)
                        .id("android:id/title");
                item.text = label.to_owned();
                item.style = TextStyle {
                    size: g.fs(46.0),
                    color: Color::TEXT,
                    align: Align::Left,
                };
                let mut padded = item.clone();
                padded.bounds = Rect::new(
                    g.d(140.0),
                    padded.bounds.y1,
                    padded.bounds.x2,
                    padded.bounds.y2,
                );
                padded.clickable = false;
                padded.on_tap = None;
                item.text = String::new();
                item.content_desc = label.to_owned();
                item.push(padded);
                panel.push(item);
            }
        }
        _ => {
            let (title, message, cancel, confirm, action) = match dialog {
                Dialog::AirplaneConfirm => (
                    "Turn on airplane mode?",
                    "Wi-Fi and Bluetooth will be turned off.",
                    "Cancel",
                    "Turn on",
                    Action::AirplaneConfirm,
                ),
                Dialog::DiscardNote => (
                    "Discard changes?",
                    "Your edits to this note will be lost.",
                    "Keep editing",
                    "Discard",
                    Action::DiscardNote,
                ),
                Dialog::DeleteAlarm { index } => (
                    "Delete alarm?",
                    if st.alarms.get(*index).is_some() {
                        "This alarm will be removed."
                    } else {
                        ""
                    },
                    "Cancel",
                    "Delete",
                    Action::AlarmDelete(*index),
                ),
                Dialog::NoteMenu { .. } => ("", "", "", "", Action::DismissDialog),
            };
            panel.push(text_node(g, title_r, title, 50.0, Color::TEXT).id(rid(pkg, "alertTitle")));
            panel.push(
                text_node(g, msg_r, message, 38.0, Color::TEXT_DIM)
                    .align(Align::Wrap)
                    .id("android:id/message"),
            );
            panel.push(text_button(
                g,
                g.r(300.0, 1070.0, 640.0, 1180.0),
                cancel,
                Action::DismissDialog,
                "android",
                "button2",
            ));
            panel.push(text_button(
                g,
                g.r(660.0, 1070.0, 980.0, 1180.0),
                confirm,
                action,
                "android",
                "button1",
            ));
        }
    }
    scrim.push(panel);
    scrim
}
