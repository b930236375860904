//! Reading the operator's reply: `Thought: ...`, `Action: <one line>`, then
//! `<tool_call>{"name": "mobile_use", "arguments": {"action": ..., ...}}</tool_call>`,
//! checked against the action schema with the usual aliases and repairs.
//!
//! The result is in model space ([`ParsedAction`]); [`CoordinateContract::to_device_action`]
//! maps it to a device [`Action`](mobileuse_protocol::messages::Action). A failure is a
//! [`ParseError`] whose [`ParseError::message_for_model`] is sent back to the model.

use mobileuse_protocol::messages::{SystemButton, TerminateStatus};
use serde_json::{Map, Value};

use crate::coords::{CoordinateContract, ModelAction, ModelPoint};
use crate::error::ParseError;
use crate::repair::{locate_tool_call, parse_object};

/// One reply, understood.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedAction {
    pub thought: String,
    /// The one-line `Action:` description.
    pub description: String,
    pub action_in_model_space: ModelAction,
    /// The action type exactly as the model wrote it (`left_click`, `tap`, ...).
    pub raw_action_type: String,
    /// What had to be repaired or assumed, for logs and tests.
    pub repairs: Vec<String>,
}

/// Parses a reply against the action schema, in the contract's model space.
pub fn parse_reply(text: &str, contract: &CoordinateContract) -> Result<ParsedAction, ParseError> {
    if text.trim().is_empty() {
        return Err(ParseError::Empty);
    }
    let located = locate_tool_call(text)?;
    let mut repairs = located.notes.clone();
    let value = parse_object(&text[located.object.clone()], &mut repairs)?;
    let (thought, description) = thought_and_description(&text[..located.call_start]);
    let Value::Object(outer) = value else {
        return Err(ParseError::InvalidJson {
            detail: "the tool call is not a JSON object".to_string(),
        });
    };
    let (args, tool_name) = arguments(outer, &mut repairs)?;
    let raw_action_type = match first(&args, ACTION_KEYS) {
        Some(Value::String(s)) => s.clone(),
        Some(other) => other.to_string(),
        None => match tool_name {
            Some(name) if !name.eq_ignore_ascii_case("mobile_use") => {
                repairs.push("action taken from the tool name".to_string());
                name
            }
            _ => return Err(ParseError::MissingAction),
        },
    };
    let action = build_action(&raw_action_type, &args, contract, &mut repairs)?;
    Ok(ParsedAction {
        thought,
        description,
        action_in_model_space: action,
        raw_action_type,
        repairs,
    })
}

const ACTION_KEYS: &[&str] = &["action", "action_type", "actiontype"];

/// The arguments object (`arguments` may itself be a JSON string, as in OpenAI tool calls)
/// and the tool's name.
fn arguments(
    mut outer: Map<String, Value>,
    repairs: &mut Vec<String>,
) -> Result<(Map<String, Value>, Option<String>), ParseError> {
    let name = outer
        .get("name")
        .and_then(Value::as_str)
        .map(str::to_string);
    let args = outer
        .remove("arguments")
        .or_else(|| outer.remove("args"))
        .or_else(|| outer.remove("parameters"));
    match args {
        Some(Value::Object(map)) => Ok((map, name)),
        Some(Value::String(s)) => {
            let value = parse_object(&s, repairs)?;
            match value {
                Value::Object(map) => Ok((map, name)),
                _ => Err(ParseError::InvalidJson {
                    detail: "`arguments` is not an object".to_string(),
                }),
            }
        }
        Some(_) => Err(ParseError::InvalidJson {
            detail: "`arguments` is not an object".to_string(),
        }),
        None => {
            if outer.keys().any(|k| ACTION_KEYS.contains(&k.as_str())) {
                repairs.push("arguments given without the mobile_use wrapper".to_string());
                Ok((outer, None))
            } else if name.is_some() {
                Ok((outer, name))
            } else {
                Err(ParseError::MissingAction)
            }
        }
    }
}

/// Splits the text before the tool call into the thought and the one-line description.
fn thought_and_description(before: &str) -> (String, String) {
    let lines: Vec<&str> = before.lines().collect();
    let label = |line: &str, name: &str| -> Option<String> {
        let cleaned = line.trim().trim_start_matches(['*', '#', '-', ' ']);
        let lower = cleaned.to_ascii_lowercase();
        if lower.starts_with(name) {
            let rest = cleaned[name.len()..].trim_start_matches(['*', ' ']);
            rest.strip_prefix(':')
                .map(|r| r.trim_start_matches('*').trim().to_string())
        } else {
            None
        }
    };
    let action_line = lines.iter().rposition(|l| label(l, "action").is_some());
    let thought_line = lines.iter().position(|l| label(l, "thought").is_some());
    let description = match action_line {
        Some(i) => {
            let same = label(lines[i], "action").unwrap_or_default();
            if same.is_empty() {
                lines[i + 1..]
                    .iter()
                    .map(|l| l.trim())
                    .find(|l| !l.is_empty() && !l.starts_with("```"))
                    .unwrap_or_default()
                    .to_string()
            } else {
                same
            }
        }
        None => String::new(),
    };
    let thought_end = action_line.unwrap_or(lines.len());
    let thought = match thought_line {
        Some(t) if t < thought_end => {
            let mut parts = vec![label(lines[t], "thought").unwrap_or_default()];
            parts.extend(lines[t + 1..thought_end].iter().map(|l| l.to_string()));
            parts.join("\n")
        }
        _ => lines[..thought_end].join("\n"),
    };
    let thought = thought
        .trim()
        .trim_end_matches("```json")
        .trim_end_matches("```")
        .trim()
        .to_string();
    (thought, description)
}

fn first<'a>(args: &'a Map<String, Value>, keys: &[&str]) -> Option<&'a Value> {
    keys.iter().find_map(|k| {
        args.iter()
            .find(|(name, v)| name.eq_ignore_ascii_case(k) && !v.is_null())
            .map(|(_, v)| v)
    })
}

/// The canonical type an alias stands for. `press` and friends are decided by the arguments.
fn canonical(raw: &str) -> Option<&'static str> {
    let norm: String = raw
        .trim()
        .to_ascii_lowercase()
        .chars()
        .map(|c| if c == '-' || c == ' ' { '_' } else { c })
        .collect();
    Some(match norm.as_str() {
        "click" | "left_click" | "tap" | "point" | "touch" | "single_click" | "left_single" => {
            "click"
        }
        "long_press" | "longpress" | "long_click" | "long_tap" | "press_and_hold" | "hold" => {
            "long_press"
        }
        "swipe" | "drag" | "fling" => "swipe",
        "scroll" => "scroll",
        "type" | "input" | "input_text" | "type_text" | "write" | "enter_text" | "text" => "type",
        "clear_text" | "clear" | "clear_field" | "clear_input" => "clear_text",
        "key" | "keyevent" | "key_event" | "press_key" | "key_press" | "hotkey" => "key",
        "press" => "press",
        "system_button" | "button" | "press_button" | "system_key" => "system_button",
        "back" | "press_back" | "go_back" | "navigate_back" => "press_back",
        "home" | "press_home" | "go_home" | "navigate_home" => "press_home",
        "menu" | "press_menu" => "press_menu",
        "enter" | "press_enter" => "press_enter",
        "open" | "open_app" | "launch" | "launch_app" | "start_app" | "awake" => "open",
        "wait" | "sleep" | "pause" => "wait",
        "take_note" | "note" | "notes" | "memorize" => "take_note",
        "answer" | "respond" | "reply" | "response" => "answer",
        "terminate" | "done" | "finish" | "finished" | "stop" | "status" | "complete" => {
            "terminate"
        }
        _ => return None,
    })
}

const COORD_KEYS: &[&str] = &[
    "coordinate",
    "coordinates",
    "start_box",
    "point",
    "start_point",
    "position",
    "coord",
    "xy",
    "start",
    "start_coordinate",
    "box",
];
const COORD2_KEYS: &[&str] = &[
    "coordinate2",
    "end_box",
    "end_point",
    "end_coordinate",
    "end",
    "end_position",
];
const TEXT_KEYS: &[&str] = &["text", "content", "value", "input", "keys"];

fn build_action(
    raw: &str,
    args: &Map<String, Value>,
    contract: &CoordinateContract,
    repairs: &mut Vec<String>,
) -> Result<ModelAction, ParseError> {
    let Some(kind) = canonical(raw) else {
        return Err(ParseError::UnknownAction {
            found: raw.trim().to_string(),
        });
    };
    Ok(match kind {
        "click" => ModelAction::Click {
            coordinate: required_point(args, "click", contract)?,
        },
        "long_press" => {
            let coordinate = required_point(args, "long_press", contract)?;
            let time_ms = match time_ms(args, "long_press")? {
                Some(t) => t,
                None => {
                    repairs.push("long_press without time: 1 s".to_string());
                    1000
                }
            };
            ModelAction::LongPress {
                coordinate,
                time_ms,
            }
        }
        "swipe" | "scroll" => swipe(kind, args, contract, repairs)?,
        "type" => ModelAction::Type {
            text: required_text(args, "type", TEXT_KEYS)?,
        },
        "clear_text" => ModelAction::ClearText,
        "key" => ModelAction::Key {
            text: required_text(
                args,
                "key",
                &["text", "key", "keycode", "code", "keys", "value"],
            )?,
        },
        "press" => {
            if let Some(button) = first(args, &["button"]) {
                ModelAction::SystemButton {
                    button: button_from(button)?,
                }
            } else if let Some(v) = first(args, &["text", "key", "keycode"]) {
                match button_from(v) {
                    Ok(button) => ModelAction::SystemButton { button },
                    Err(_) => ModelAction::Key {
                        text: value_text(v).unwrap_or_default(),
                    },
                }
            } else if find_point(args, COORD_KEYS, "click")?.is_some() {
                ModelAction::Click {
                    coordinate: required_point(args, "click", contract)?,
                }
            } else {
                return Err(ParseError::MissingField {
                    action: "system_button",
                    field: "button",
                });
            }
        }
        "system_button" => {
            let Some(v) = first(args, &["button", "text", "key", "name", "value"]) else {
                return Err(ParseError::MissingField {
                    action: "system_button",
                    field: "button",
                });
            };
            ModelAction::SystemButton {
                button: button_from(v)?,
            }
        }
        "press_back" => ModelAction::SystemButton {
            button: SystemButton::Back,
        },
        "press_home" => ModelAction::SystemButton {
            button: SystemButton::Home,
        },
        "press_menu" => ModelAction::SystemButton {
            button: SystemButton::Menu,
        },
        "press_enter" => ModelAction::SystemButton {
            button: SystemButton::Enter,
        },
        "open" => ModelAction::Open {
            text: required_text(
                args,
                "open",
                &[
                    "text",
                    "app",
                    "app_name",
                    "name",
                    "package",
                    "package_name",
                    "value",
                ],
            )?,
        },
        "wait" => {
            let time_ms = match time_ms(args, "wait")? {
                Some(t) => t,
                None => {
                    repairs.push("wait without time: 2 s".to_string());
                    2000
                }
            };
            ModelAction::Wait { time_ms }
        }
        "take_note" => ModelAction::TakeNote {
            text: required_text(args, "take_note", &["text", "note", "content", "value"])?,
        },
        "answer" => ModelAction::Answer {
            text: required_text(args, "answer", &["text", "answer", "content", "value"])?,
        },
        "terminate" => {
            let Some(v) = first(
                args,
                &["status", "goal_status", "result", "success", "outcome"],
            ) else {
                return Err(ParseError::MissingField {
                    action: "terminate",
                    field: "status",
                });
            };
            ModelAction::Terminate {
                status: status_from(v)?,
            }
        }
        _ => {
            return Err(ParseError::UnknownAction {
                found: raw.trim().to_string(),
            })
        }
    })
}

fn value_text(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        _ => None,
    }
}

fn required_text(
    args: &Map<String, Value>,
    action: &'static str,
    keys: &[&'static str],
) -> Result<String, ParseError> {
    let field = keys[0];
    let Some(v) = first(args, keys) else {
        return Err(ParseError::MissingField { action, field });
    };
    let Some(text) = value_text(v) else {
        return Err(ParseError::InvalidField {
            action,
            field,
            detail: "expected a string".to_string(),
        });
    };
    if text.is_empty() {
        return Err(ParseError::InvalidField {
            action,
            field,
            detail: "it is empty".to_string(),
        });
    }
    Ok(text)
}

fn button_from(v: &Value) -> Result<SystemButton, ParseError> {
    let text = value_text(v).unwrap_or_default();
    let norm = text.trim().to_ascii_lowercase();
    let norm = norm
        .strip_prefix("keycode_")
        .or_else(|| norm.strip_prefix("press_"))
        .unwrap_or(&norm);
    match norm {
        "back" | "go_back" => Ok(SystemButton::Back),
        "home" | "go_home" => Ok(SystemButton::Home),
        "menu" => Ok(SystemButton::Menu),
        "enter" | "return" => Ok(SystemButton::Enter),
        _ => Err(ParseError::InvalidField {
            action: "system_button",
            field: "button",
            detail: format!("`{text}` is not one of Back, Home, Menu, Enter"),
        }),
    }
}

fn status_from(v: &Value) -> Result<TerminateStatus, ParseError> {
    if let Value::Bool(b) = v {
        return Ok(if *b {
            TerminateStatus::Success
        } else {
            TerminateStatus::Failure
        });
    }
    let text = value_text(v).unwrap_or_default();
    match text.trim().to_ascii_lowercase().as_str() {
        "success" | "successful" | "succeeded" | "succeed" | "complete" | "completed" | "done"
        | "true" | "finished" => Ok(TerminateStatus::Success),
        "failure" | "fail" | "failed" | "infeasible" | "impossible" | "false" | "abort"
        | "aborted" => Ok(TerminateStatus::Failure),
        _ => Err(ParseError::InvalidField {
            action: "terminate",
            field: "status",
            detail: format!("`{text}` is neither success nor failure"),
        }),
    }
}

/// A duration in ms: `time`/`duration`/`seconds` are seconds (Qwen's schema), `time_ms` and
/// `duration_ms` milliseconds; strings may carry a `s` or `ms` suffix.
fn time_ms(args: &Map<String, Value>, action: &'static str) -> Result<Option<u32>, ParseError> {
    let invalid = |detail: String| ParseError::InvalidField {
        action,
        field: "time",
        detail,
    };
    let (value, unit_ms) = if let Some(v) = first(args, &["time_ms", "duration_ms", "ms"]) {
        (v, 1.0)
    } else if let Some(v) = first(args, &["time", "duration", "seconds", "secs", "time_s"]) {
        (v, 1000.0)
    } else {
        return Ok(None);
    };
    let ms = match value {
        Value::Number(n) => n.as_f64().map(|f| f * unit_ms),
        Value::String(s) => {
            let s = s.trim().to_ascii_lowercase();
            if let Some(n) = s.strip_suffix("ms") {
                n.trim().parse::<f64>().ok()
            } else if let Some(n) = s
                .strip_suffix("seconds")
                .or_else(|| s.strip_suffix("second"))
                .or_else(|| s.strip_suffix("sec"))
                .or_else(|| s.strip_suffix('s'))
            {
                n.trim().parse::<f64>().ok().map(|f| f * 1000.0)
            } else {
                s.parse::<f64>().ok().map(|f| f * unit_ms)
            }
        }
        _ => None,
    };
    match ms {
        Some(ms) if ms.is_finite() && (0.0..=600_000.0).contains(&ms) => {
            Ok(Some(ms.round() as u32))
        }
        Some(ms) => Err(invalid(format!(
            "{} s is not a usable duration",
            ms / 1000.0
        ))),
        None => Err(invalid(format!("`{value}` is not a number of seconds"))),
    }
}

/// Numbers in a string such as `"(540, 1200)"`, `"[540,1200]"`, `"<point>540 1200</point>"`.
fn numbers_in(s: &str) -> Vec<f64> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let flush = |cur: &mut String, out: &mut Vec<f64>| {
        if let Ok(n) = cur.parse::<f64>() {
            out.push(n);
        }
        cur.clear();
    };
    for c in s.chars() {
        if c.is_ascii_digit() || c == '.' || (c == '-' && cur.is_empty()) {
            cur.push(c);
        } else {
            flush(&mut cur, &mut out);
        }
    }
    flush(&mut cur, &mut out);
    out
}

/// Reads a point from `[x, y]`, `[x1, y1, x2, y2]` (a box: its centre), `"(x, y)"` or
/// `{"x": .., "y": ..}`.
fn point_from(v: &Value) -> Result<ModelPoint, String> {
    let nums: Vec<f64> = match v {
        Value::Array(items) => {
            // [[x, y]] or [[x1, y1], [x2, y2]]
            if items.iter().all(Value::is_array) {
                let inner: Result<Vec<ModelPoint>, String> = items.iter().map(point_from).collect();
                let inner = inner?;
                return match inner.as_slice() {
                    [p] => Ok(*p),
                    [a, b] => Ok(ModelPoint::new((a.x + b.x) / 2.0, (a.y + b.y) / 2.0)),
                    _ => Err("expected [x, y]".to_string()),
                };
            }
            items
                .iter()
                .map(|i| match i {
                    Value::Number(n) => n.as_f64().ok_or_else(|| "not a number".to_string()),
                    Value::String(s) => s
                        .trim()
                        .parse::<f64>()
                        .map_err(|_| format!("`{s}` is not a number")),
                    other => Err(format!("`{other}` is not a number")),
                })
                .collect::<Result<_, _>>()?
        }
        Value::String(s) => numbers_in(s),
        Value::Object(map) => {
            let x = map.get("x").and_then(number);
            let y = map.get("y").and_then(number);
            return match (x, y) {
                (Some(x), Some(y)) => Ok(ModelPoint::new(x, y)),
                _ => Err("expected {\"x\": .., \"y\": ..}".to_string()),
            };
        }
        other => return Err(format!("`{other}` is not a point")),
    };
    match nums.as_slice() {
        [x, y] => Ok(ModelPoint::new(*x, *y)),
        [x1, y1, x2, y2] => Ok(ModelPoint::new((x1 + x2) / 2.0, (y1 + y2) / 2.0)),
        _ => Err(format!("expected two numbers [x, y], got {}", nums.len())),
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

fn find_point(
    args: &Map<String, Value>,
    keys: &[&str],
    action: &'static str,
) -> Result<Option<ModelPoint>, ParseError> {
    let field = if keys == COORD2_KEYS {
        "coordinate2"
    } else {
        "coordinate"
    };
    if let Some(v) = first(args, keys) {
        return point_from(v)
            .map(Some)
            .map_err(|detail| ParseError::InvalidField {
                action,
                field,
                detail,
            });
    }
    if keys == COORD_KEYS {
        if let (Some(x), Some(y)) = (
            first(args, &["x"]).and_then(number),
            first(args, &["y"]).and_then(number),
        ) {
            return Ok(Some(ModelPoint::new(x, y)));
        }
    }
    Ok(None)
}

fn checked(
    p: ModelPoint,
    action: &'static str,
    contract: &CoordinateContract,
) -> Result<ModelPoint, ParseError> {
    if contract.accepts(p) {
        Ok(p)
    } else {
        let (max_x, max_y) = contract.model_max();
        Err(ParseError::CoordinateOutOfRange {
            action,
            x: p.x,
            y: p.y,
            range: format!("x must be within 0..{max_x} and y within 0..{max_y}"),
        })
    }
}

fn required_point(
    args: &Map<String, Value>,
    action: &'static str,
    contract: &CoordinateContract,
) -> Result<ModelPoint, ParseError> {
    match find_point(args, COORD_KEYS, action)? {
        Some(p) => checked(p, action, contract),
        None => Err(ParseError::MissingField {
            action,
            field: "coordinate",
        }),
    }
}

/// `swipe` with two points, or `swipe`/`scroll` with a direction. A swipe's direction is
/// the finger's; a scroll's is the content's (scroll down = finger moves up), as in the
/// common agent action spaces.
fn swipe(
    kind: &str,
    args: &Map<String, Value>,
    contract: &CoordinateContract,
    repairs: &mut Vec<String>,
) -> Result<ModelAction, ParseError> {
    let start = find_point(args, COORD_KEYS, "swipe")?
        .map(|p| checked(p, "swipe", contract))
        .transpose()?;
    if let Some(end) = find_point(args, COORD2_KEYS, "swipe")? {
        let end = checked(end, "swipe", contract)?;
        let Some(start) = start else {
            return Err(ParseError::MissingField {
                action: "swipe",
                field: "coordinate",
            });
        };
        return Ok(ModelAction::Swipe {
            coordinate: start,
            coordinate2: end,
        });
    }
    let Some(direction) = first(args, &["direction", "dir"]).and_then(value_text) else {
        return Err(ParseError::MissingField {
            action: "swipe",
            field: "coordinate2",
        });
    };
    let (max_x, max_y) = contract.model_max();
    let start = start.unwrap_or_else(|| {
        repairs.push(format!("{kind} without a start point: from the centre"));
        ModelPoint::new((max_x / 2.0).round(), (max_y / 2.0).round())
    });
    let (mut dx, mut dy) = match direction.trim().to_ascii_lowercase().as_str() {
        "up" => (0.0, -1.0),
        "down" => (0.0, 1.0),
        "left" => (-1.0, 0.0),
        "right" => (1.0, 0.0),
        other => {
            return Err(ParseError::InvalidField {
                action: "swipe",
                field: "direction",
                detail: format!("`{other}` is not up, down, left or right"),
            })
        }
    };
    if kind == "scroll" {
        dx = -dx;
        dy = -dy;
        repairs.push(format!("scroll {direction} became a swipe"));
    }
    let end = ModelPoint::new(
        (start.x + dx * max_x * 0.4).clamp(0.0, max_x).round(),
        (start.y + dy * max_y * 0.4).clamp(0.0, max_y).round(),
    );
    Ok(ModelAction::Swipe {
        coordinate: start,
        coordinate2: end,
    })
}
