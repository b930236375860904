//! Geometry and the action space: what the operator asks a phone to do.

use serde::{Deserialize, Serialize};

/// A point in device pixels, origin top left.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Point {
    pub x: i32,
    pub y: i32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Size {
    pub width: u32,
    pub height: u32,
}

/// An axis-aligned box in device pixels, `x`/`y` its top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SystemButton {
    Back,
    Home,
    Menu,
    Enter,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TerminateStatus {
    Success,
    Failure,
}

/// The paper's action space (DESIGN.md section 6). On the bus its coordinates are device
/// pixels ([`Point`], the default `P`); the model client holds the same actions in the model's
/// own coordinates until it maps them ([`Action::map_points`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum Action<P = Point> {
    /// A key event: a name (`volume_up`, `KEYCODE_VOLUME_UP`) or a key code number.
    Key {
        text: String,
    },
    Click {
        coordinate: P,
    },
    LongPress {
        coordinate: P,
        time_ms: u32,
    },
    Swipe {
        coordinate: P,
        coordinate2: P,
    },
    Type {
        text: String,
    },
    ClearText,
    SystemButton {
        button: SystemButton,
    },
    /// Open an app by its label ("Clock") or package name.
    Open {
        text: String,
    },
    Wait {
        time_ms: u32,
    },
    TakeNote {
        text: String,
    },
    Answer {
        text: String,
    },
    Terminate {
        status: TerminateStatus,
    },
}

impl<P> Action<P> {
    /// The action's type as the model spells it (`click`, `long_press`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Action::Key { .. } => "key",
            Action::Click { .. } => "click",
            Action::LongPress { .. } => "long_press",
            Action::Swipe { .. } => "swipe",
            Action::Type { .. } => "type",
            Action::ClearText => "clear_text",
            Action::SystemButton { .. } => "system_button",
            Action::Open { .. } => "open",
            Action::Wait { .. } => "wait",
            Action::TakeNote { .. } => "take_note",
            Action::Answer { .. } => "answer",
            Action::Terminate { .. } => "terminate",
        }
    }

    /// Whether the device bridge executes this action (the rest stay in the operator).
    pub fn runs_on_device(&self) -> bool {
        !matches!(
            self,
            Action::TakeNote { .. } | Action::Answer { .. } | Action::Terminate { .. }
        )
    }

    /// The same action with every point mapped by `map` (model space to device pixels and
    /// back); the other fields are kept.
    pub fn map_points<Q>(self, mut map: impl FnMut(P) -> Q) -> Action<Q> {
        match self {
            Action::Click { coordinate } => Action::Click {
                coordinate: map(coordinate),
            },
            Action::LongPress {
                coordinate,
                time_ms,
            } => Action::LongPress {
                coordinate: map(coordinate),
                time_ms,
            },
            Action::Swipe {
                coordinate,
                coordinate2,
            } => Action::Swipe {
                coordinate: map(coordinate),
                coordinate2: map(coordinate2),
            },
            Action::Key { text } => Action::Key { text },
            Action::Type { text } => Action::Type { text },
            Action::ClearText => Action::ClearText,
            Action::SystemButton { button } => Action::SystemButton { button },
            Action::Open { text } => Action::Open { text },
            Action::Wait { time_ms } => Action::Wait { time_ms },
            Action::TakeNote { text } => Action::TakeNote { text },
            Action::Answer { text } => Action::Answer { text },
            Action::Terminate { status } => Action::Terminate { status },
        }
    }
}
