//! The view tree every screen is built as. One tree serves three readers: the renderer
//! (paint and text), touch dispatch (hit testing of `on_tap` / `on_long_press`), and
//! `uiautomator dump` (the `window_dump.xml` attributes).
//!
//! The tree knows nothing of the phone: what a touch does (`A`) and which scroll region a
//! drag moves (`S`) are type parameters that the phone fills in.

/// An opaque colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Color(pub u8, pub u8, pub u8);

impl Color {
    /// White.
    pub const WHITE: Color = Color(255, 255, 255);
    /// Near-black text.
    pub const TEXT: Color = Color(32, 33, 36);
    /// Secondary text.
    pub const TEXT_DIM: Color = Color(95, 99, 104);
    /// Hint text.
    pub const HINT: Color = Color(154, 160, 166);
    /// Accent blue.
    pub const ACCENT: Color = Color(26, 115, 232);
    /// Light divider / surface.
    pub const SURFACE: Color = Color(241, 243, 244);
    /// App background.
    pub const BACKGROUND: Color = Color(250, 250, 250);
}

/// Pixel rectangle, `[x1,y1][x2,y2]` like Android's bounds (x2, y2 exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rect {
    /// Left.
    pub x1: i32,
    /// Top.
    pub y1: i32,
    /// Right (exclusive).
    pub x2: i32,
    /// Bottom (exclusive).
    pub y2: i32,
}

impl Rect {
    /// From corners.
    pub fn new(x1: i32, y1: i32, x2: i32, y2: i32) -> Self {
        Self { x1, y1, x2, y2 }
    }

    /// Whether the point lies inside.
    pub fn contains(&self, x: i32, y: i32) -> bool {
        x >= self.x1 && x < self.x2 && y >= self.y1 && y < self.y2
    }

    /// Width.
    pub fn width(&self) -> i32 {
        self.x2 - self.x1
    }

    /// Height.
    pub fn height(&self) -> i32 {
        self.y2 - self.y1
    }

    /// Overlap of two rectangles (possibly empty).
    pub fn intersect(&self, other: &Rect) -> Rect {
        Rect::new(
            self.x1.max(other.x1),
            self.y1.max(other.y1),
            self.x2.min(other.x2),
            self.y2.min(other.y2),
        )
    }

    /// Whether the rectangle has no area.
    pub fn is_empty(&self) -> bool {
        self.x2 <= self.x1 || self.y2 <= self.y1
    }

    /// Centre point.
    pub fn center(&self) -> (i32, i32) {
        ((self.x1 + self.x2) / 2, (self.y1 + self.y2) / 2)
    }
}

/// How a node's background is painted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Paint {
    /// Transparent.
    #[default]
    None,
    /// A filled rectangle.
    Fill(Color),
    /// A filled rectangle with rounded corners (radius in px).
    Rounded(Color, f32),
    /// A filled circle inscribed in the bounds.
    Circle(Color),
    /// A switch (track and thumb), on or off.
    Switch(bool),
    /// A horizontal slider at `0.0..=1.0`.
    Slider(f32),
    /// A text field box; `true` when focused.
    Field(bool),
    /// A translucent dark layer behind a dialog.
    Scrim,
}

/// Horizontal placement of a node's text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Align {
    /// Left, vertically centred.
    #[default]
    Left,
    /// Centred both ways.
    Center,
    /// Left and top, wrapped over several lines.
    Wrap,
}

/// How a node's text is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextStyle {
    /// Font size in px.
    pub size: f32,
    /// Colour.
    pub color: Color,
    /// Placement.
    pub align: Align,
}

impl Default for TextStyle {
    fn default() -> Self {
        Self {
            size: 40.0,
            color: Color::TEXT,
            align: Align::Left,
        }
    }
}

/// One view. Field names follow the `window_dump.xml` attributes. `A` is what a touch on it
/// does; `S` names the scroll region a drag on it moves.
#[derive(Debug, Clone)]
pub struct Node<A = (), S = ()> {
    /// Android class name, e.g. `android.widget.TextView`.
    pub class: &'static str,
    /// Text shown and dumped.
    pub text: String,
    /// Text drawn when `text` is empty (an EditText hint); not dumped as text.
    pub hint: String,
    /// `resource-id`, e.g. `com.android.settings:id/switch_wifi`.
    pub resource_id: String,
    /// `content-desc`.
    pub content_desc: String,
    /// Screen bounds.
    pub bounds: Rect,
    /// Whether a tap does something.
    pub clickable: bool,
    /// Whether it has a checked state.
    pub checkable: bool,
    /// Checked state.
    pub checked: bool,
    /// Whether it takes input focus.
    pub focusable: bool,
    /// Whether it has input focus.
    pub focused: bool,
    /// Whether it scrolls.
    pub scrollable: bool,
    /// Whether a long press does something.
    pub long_clickable: bool,
    /// Selected state (tabs, pages).
    pub selected: bool,
    /// Set when a touch on it must go nowhere (a banner, a dialog scrim).
    pub swallows_touch: bool,
    /// The scroll region a drag starting on it moves.
    pub scroll_key: Option<S>,
    /// What a tap does.
    pub on_tap: Option<A>,
    /// What a long press does.
    pub on_long_press: Option<A>,
    /// Background.
    pub paint: Paint,
    /// Text drawing.
    pub style: TextStyle,
    /// Children, drawn after (above) the parent, in order.
    pub children: Vec<Node<A, S>>,
}

impl<A, S> Node<A, S> {
    /// A node of `class` covering `bounds`, with nothing else set.
    pub fn new(class: &'static str, bounds: Rect) -> Self {
        Self {
            class,
            text: String::new(),
            hint: String::new(),
            resource_id: String::new(),
            content_desc: String::new(),
            bounds,
            clickable: false,
            checkable: false,
            checked: false,
            focusable: false,
            focused: false,
            scrollable: false,
            long_clickable: false,
            selected: false,
            swallows_touch: false,
            scroll_key: None,
            on_tap: None,
            on_long_press: None,
            paint: Paint::None,
            style: TextStyle::default(),
            children: Vec::new(),
        }
    }

    /// A plain layout container.
    pub fn frame(bounds: Rect) -> Self {
        Self::new("android.widget.FrameLayout", bounds)
    }

    /// A text label.
    pub fn label(bounds: Rect, text: impl Into<String>, size: f32, color: Color) -> Self {
        let mut n = Self::new("android.widget.TextView", bounds);
        n.text = text.into();
        n.style = TextStyle {
            size,
            color,
            align: Align::Left,
        };
        n
    }

    /// Sets the resource id (`pkg:id/name`).
    pub fn id(mut self, resource_id: impl Into<String>) -> Self {
        self.resource_id = resource_id.into();
        self
    }

    /// Sets the background.
    pub fn paint(mut self, paint: Paint) -> Self {
        self.paint = paint;
        self
    }

    /// Makes it clickable with `action`.
    pub fn tap(mut self, action: A) -> Self {
        self.clickable = true;
        self.on_tap = Some(action);
        self
    }

    /// Makes it long-clickable with `action`.
    pub fn long_press(mut self, action: A) -> Self {
        self.long_clickable = true;
        self.on_long_press = Some(action);
        self
    }

    /// Sets text alignment.
    pub fn align(mut self, align: Align) -> Self {
        self.style.align = align;
        self
    }

    /// Sets the content description.
    pub fn desc(mut self, desc: impl Into<String>) -> Self {
        self.content_desc = desc.into();
        self
    }

    /// Adds a child.
    pub fn child(mut self, child: Node<A, S>) -> Self {
        self.children.push(child);
        self
    }

    /// Adds a child in place.
    pub fn push(&mut self, child: Node<A, S>) {
        self.children.push(child);
    }

    /// The top-most node under the point (any node), for sliders and drags.
    pub fn node_at(&self, x: i32, y: i32) -> Option<&Node<A, S>> {
        if !self.bounds.contains(x, y) {
            return None;
        }
        self.children
            .iter()
            .rev()
            .find_map(|c| c.node_at(x, y))
            .or(Some(self))
    }

    /// Finds the first node (depth first) whose resource id ends with `suffix`.
    pub fn find_id(&self, suffix: &str) -> Option<&Node<A, S>> {
        if !self.resource_id.is_empty() && self.resource_id.ends_with(suffix) {
            return Some(self);
        }
        self.children.iter().find_map(|c| c.find_id(suffix))
    }

    /// Finds the first node (depth first) whose text equals `text`.
    pub fn find_text(&self, text: &str) -> Option<&Node<A, S>> {
        if self.text == text {
            return Some(self);
        }
        self.children.iter().find_map(|c| c.find_text(text))
    }

    /// The node as `uiautomator dump` writes it (one line, `package` given by the window).
    pub fn dump_xml(&self, package: &str, rotation: u32) -> String {
        let mut out = String::from("<?xml version='1.0' encoding='UTF-8' standalone='yes' ?>");
        out.push_str(&format!("<hierarchy rotation=\"{rotation}\">"));
        self.write_xml(&mut out, 0, package);
        out.push_str("</hierarchy>");
        out
    }

    fn write_xml(&self, out: &mut String, index: usize, package: &str) {
        let b = self.bounds;
        out.push_str(&format!(
            "<node index=\"{index}\" text=\"{}\" resource-id=\"{}\" class=\"{}\" package=\"{}\" content-desc=\"{}\" \
             checkable=\"{}\" checked=\"{}\" clickable=\"{}\" enabled=\"true\" focusable=\"{}\" focused=\"{}\" \
             scrollable=\"{}\" long-clickable=\"{}\" password=\"false\" selected=\"{}\" bounds=\"[{},{}][{},{}]\"",
            xml_escape(&self.text),
            xml_escape(&self.resource_id),
            self.class,
            xml_escape(package),
            xml_escape(&self.content_desc),
            self.checkable,
            self.checked,
            self.clickable,
            self.focusable || self.clickable,
            self.focused,
            self.scrollable,
            self.long_clickable,
            self.selected,
            b.x1,
            b.y1,
            b.x2,
            b.y2
        ));
        if self.children.is_empty() {
            out.push_str(" />");
        } else {
            out.push('>');
            for (i, child) in self.children.iter().enumerate() {
                child.write_xml(out, i, package);
            }
            out.push_str("</node>");
        }
    }
}

impl<A: Clone, S: Copy> Node<A, S> {
    /// The top-most node under the point that handles or swallows touches, with the action
    /// a tap (or long press, when `long`) would run.
    pub fn hit(&self, x: i32, y: i32, long: bool) -> Option<(&Node<A, S>, Option<A>)> {
        if !self.bounds.contains(x, y) {
            return None;
        }
        for child in self.children.iter().rev() {
            if let Some(found) = child.hit(x, y, long) {
                return Some(found);
            }
        }
        let action = if long {
            self.on_long_press.clone().or_else(|| self.on_tap.clone())
        } else {
            self.on_tap.clone()
        };
        if action.is_some() || self.swallows_touch {
            return Some((self, action));
        }
        None
    }

    /// The innermost scroll region under the point.
    pub fn scroll_at(&self, x: i32, y: i32) -> Option<S> {
        if !self.bounds.contains(x, y) {
            return None;
        }
        self.children
            .iter()
            .rev()
            .find_map(|c| c.scroll_at(x, y))
            .or(self.scroll_key)
    }
}

/// Escapes text for an XML attribute value.
pub fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, PartialEq)]
    enum Action {
        NavHome,
    }

    #[test]
    fn hit_prefers_topmost_and_swallowing_nodes() {
        let mut root: Node<Action> = Node::frame(Rect::new(0, 0, 100, 100));
        root.push(Node::frame(Rect::new(0, 0, 100, 100)).tap(Action::NavHome));
        let mut banner = Node::frame(Rect::new(0, 0, 100, 20));
        banner.swallows_touch = true;
        root.push(banner);
        assert_eq!(
            root.hit(50, 50, false).and_then(|(_, a)| a),
            Some(Action::NavHome)
        );
        let (node, action) = root.hit(50, 10, false).expect("banner swallows");
        assert!(node.swallows_touch && action.is_none());
        assert!(root.hit(500, 10, false).is_none());
    }

    #[test]
    fn dump_has_real_format() {
        let root: Node = Node::frame(Rect::new(0, 0, 10, 10))
            .child(Node::label(Rect::new(1, 2, 3, 4), "a<b \"c\"", 10.0, Color::TEXT).id("p:id/t"));
        let xml = root.dump_xml("p", 0);
        assert!(xml.starts_with("<?xml version='1.0' encoding='UTF-8' standalone='yes' ?><hierarchy rotation=\"0\"><node index=\"0\" text=\"\""));
        assert!(xml.contains("<node index=\"0\" text=\"a&lt;b &quot;c&quot;\" resource-id=\"p:id/t\" class=\"android.widget.TextView\" package=\"p\""));
        assert!(xml.contains("bounds=\"[1,2][3,4]\" />"));
        assert!(xml.ends_with("</node></hierarchy>"));
    }
}
