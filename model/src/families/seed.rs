//! ByteDance Seed models (`seed`): the tool-call format of Seed's chat template,
//! `<seed:tool_call><function=NAME><parameter=KEY>VALUE</parameter>...</function></seed:tool_call>`,
//! after an optional `<seed:think>...</seed:think>`. The functions are the function-calling
//! family's (one per action); UI-TARS's action names (`click` with `point`, `finished`, ...)
//! are read too. Coordinates are relative 0..1000. The call that counts is the first one
//! inside a `<seed:tool_call>` tag that holds a function, or without tags the last complete
//! `<function=...>` in the reply.

use std::ops::Range;

use serde_json::{Map, Value};

use super::{function_calling, ui_tars};
use crate::coords::{CoordinateContract, ModelAction};
use crate::error::ParseError;
use crate::parse::action::build_action;
use crate::parse::call::Call;
use crate::parse::ParsedAction;
use crate::tools::ACTIONS;

pub(crate) const REPLY_FORMAT: &str = "<seed:tool_call>\n<function=click>\n<parameter=coordinate>[x, y]</parameter>\n<parameter=description>Tap the Save button</parameter>\n</function>\n</seed:tool_call>";

const OPEN: &str = "<seed:tool_call>";
const CLOSE: &str = "</seed:tool_call>";

/// The system prompt: the functions, and how to call one.
pub(crate) fn system_prompt(contract: &CoordinateContract) -> String {
    let functions: Vec<String> = function_calling::tools(contract)
        .as_array()
        .map(|tools| tools.iter().map(|t| t["function"].to_string()).collect())
        .unwrap_or_default();
    format!(
        "You are a helpful assistant that operates an Android phone.\n\nYou may call one of \
         these functions, given as JSON schemas:\n{}\n\nTo call a function, reply in this \
         form:\n{REPLY_FORMAT}",
        functions.join("\n")
    )
}

/// One `<function=NAME>` block.
struct Function {
    name: String,
    name_span: Range<usize>,
    span: Range<usize>,
    args: Map<String, Value>,
}

pub(crate) fn parse(text: &str, contract: &CoordinateContract) -> Result<ParsedAction, ParseError> {
    let lower = text.to_ascii_lowercase();
    let mut repairs = Vec::new();
    let mut found = None;
    for (tag, _) in lower.match_indices(OPEN) {
        let body = tag + OPEN.len();
        let end = lower[body..]
            .find(CLOSE)
            .map(|i| body + i)
            .unwrap_or(text.len());
        let functions = functions_in(text, body..end);
        if let Some(first) = functions.into_iter().next() {
            found = Some((first, tag));
            break;
        }
    }
    let (function, call_start) = match found {
        Some(found) => found,
        None => {
            let last = functions_in(text, 0..text.len())
                .pop()
                .ok_or(ParseError::NoToolCall)?;
            repairs.push("no <seed:tool_call> tag; took the last function".to_string());
            let start = last.span.start;
            (last, start)
        }
    };
    let (action, answer) = to_action(&function, contract, &mut repairs)?;
    let thought = thought(&text[..call_start]);
    let description = function
        .args
        .get("description")
        .and_then(Value::as_str)
        .map(str::to_string)
        .filter(|d| !d.trim().is_empty())
        .unwrap_or_else(|| function_calling::format_action(&action));
    Ok(ParsedAction {
        thought,
        description,
        action_in_model_space: action,
        raw_action_type: function.name.clone(),
        repairs,
        answer,
        name_span: Some(function.name_span.clone()),
    })
}

/// Our functions by our names; anything else as UI-TARS would mean it.
fn to_action(
    function: &Function,
    contract: &CoordinateContract,
    repairs: &mut Vec<String>,
) -> Result<(ModelAction, Option<String>), ParseError> {
    let lower = function.name.to_ascii_lowercase();
    // UI-TARS-2's `wait()` waits 5 s, as UI-TARS's does.
    if lower == "wait" && function.args.is_empty() {
        return Ok((ModelAction::Wait { time_ms: 5000 }, None));
    }
    if ACTIONS.contains(&lower.as_str()) {
        return Ok((
            build_action(&lower, &function.args, contract, repairs)?,
            None,
        ));
    }
    let call = Call {
        name: function.name.clone(),
        name_span: function.name_span.clone(),
        span: function.span.clone(),
        args: function.args.clone(),
    };
    ui_tars::to_action(&call, contract, repairs)
}

/// The name in a tag's header: `=click` or ` name='click'` (both forms are written), without
/// the attributes that may follow it (`=content string="true"`, `name="code" string="false"`).
fn header_name(header: &str) -> &str {
    let h = header.trim();
    let h = h.strip_prefix('=').unwrap_or(h).trim_start();
    let h = match h.strip_prefix("name") {
        Some(rest) if rest.trim_start().starts_with('=') => rest.trim_start()[1..].trim_start(),
        _ => h,
    };
    if let Some(quote) = h.chars().next().filter(|c| matches!(c, '\'' | '"')) {
        let inner = &h[1..];
        return inner.find(quote).map_or(inner, |end| &inner[..end]).trim();
    }
    let end = h
        .find(|c: char| c.is_whitespace() || c == ',')
        .unwrap_or(h.len());
    h[..end].trim_matches(['\'', '"'])
}

/// Every complete `<function=NAME>...</function>` (or `<function name='NAME'>`) in
/// `text[range]`.
fn functions_in(text: &str, range: Range<usize>) -> Vec<Function> {
    let lower = text.to_ascii_lowercase();
    let mut out = Vec::new();
    let mut from = range.start;
    while let Some(rel) = lower[from..range.end].find("<function") {
        let start = from + rel;
        let header_start = start + "<function".len();
        let Some(header_len) = lower[header_start..range.end].find('>') else {
            break;
        };
        let header_end = header_start + header_len;
        let header = &text[header_start..header_end];
        let name = header_name(header);
        let Some(close_rel) = lower[header_end..range.end].find("</function>") else {
            break;
        };
        let body = header_end + 1..header_end + close_rel;
        let end = header_end + close_rel + "</function>".len();
        from = end;
        if name.is_empty() || !header.trim_start().starts_with(['=', 'n', 'N']) {
            continue;
        }
        let name_start = header_start + header.find(name).unwrap_or(0);
        out.push(Function {
            name: name.to_string(),
            name_span: name_start..name_start + name.len(),
            span: start..end,
            args: parameters(&text[body]),
        });
    }
    out
}

/// `<parameter=KEY>VALUE</parameter>` (or `<parameter name='KEY'>`) pairs; a value that is
/// JSON (a number, a list) is read as JSON, anything else is text.
fn parameters(body: &str) -> Map<String, Value> {
    let mut out = Map::new();
    let mut rest = body;
    while let Some(at) = rest.find("<parameter") {
        let after = &rest[at + "<parameter".len()..];
        let Some(gt) = after.find('>') else { break };
        let key = header_name(&after[..gt]).to_string();
        let value_text = &after[gt + 1..];
        let (value, next) = match value_text.find("</parameter>") {
            Some(end) => (
                &value_text[..end],
                &value_text[end + "</parameter>".len()..],
            ),
            None => (value_text, ""),
        };
        // `<object><parameter=x>1</parameter>...</object>`: an object of parameters.
        let (value, next) = match value_text.trim_start().strip_prefix("<object>") {
            Some(inner) => match inner.find("</object>") {
                Some(end) => {
                    let after = &inner[end + "</object>".len()..];
                    let after = after
                        .find("</parameter>")
                        .map_or(after, |i| &after[i + "</parameter>".len()..]);
                    (Value::Object(parameters(&inner[..end])), after)
                }
                None => (Value::String(value.trim().to_string()), next),
            },
            None => (scalar(value), next),
        };
        if !key.is_empty() {
            out.insert(key, value);
        }
        rest = next;
    }
    out
}

/// A parameter's text: JSON when it is a number, list, object or boolean written as JSON
/// writes it, else the text as it stands (`0E0` or `007` typed into a field stay that text;
/// the readers of numbers and points take numbers in text too).
fn scalar(value: &str) -> Value {
    let trimmed = value.trim();
    match serde_json::from_str::<Value>(trimmed) {
        Ok(v @ (Value::Number(_) | Value::Array(_) | Value::Object(_) | Value::Bool(_)))
            if serde_json::to_string(&v).is_ok_and(|written| written == trimmed) =>
        {
            v
        }
        _ => Value::String(trimmed.to_string()),
    }
}

/// The reasoning: inside `<seed:think>` when present, else the text before the call.
fn thought(before: &str) -> String {
    let lower = before.to_ascii_lowercase();
    let (open, close) = ("<seed:think>", "</seed:think>");
    let inner = match (lower.find(open), lower.rfind(close)) {
        (Some(a), Some(b)) if b > a => &before[a + open.len()..b],
        (Some(a), None) => &before[a + open.len()..],
        _ => before,
    };
    inner.trim().to_string()
}

/// The action as a Seed call.
pub(crate) fn format_action(action: &ModelAction) -> String {
    write_call("", action)
}

/// The action as a Seed call, with a `description` parameter when one is given.
pub(crate) fn write_call(description: &str, action: &ModelAction) -> String {
    let mut args = crate::ask::tool_arguments(action);
    let mut out = format!("<seed:tool_call>\n<function={}>\n", action.name());
    if let Some(map) = args.as_object_mut() {
        map.remove("action");
        if !description.is_empty() {
            map.insert(
                "description".to_string(),
                Value::String(description.to_string()),
            );
        }
        for (key, value) in map.iter() {
            let text = match value {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            out.push_str(&format!("<parameter={key}>{text}</parameter>\n"));
        }
    }
    out.push_str("</function>\n</seed:tool_call>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ModelFamily;
    use crate::coords::ModelPoint;
    use mobileuse_protocol::messages::Size;

    fn contract() -> CoordinateContract {
        CoordinateContract::new(
            ModelFamily::Seed,
            Size {
                width: 1080,
                height: 2400,
            },
        )
        .unwrap()
    }

    #[test]
    fn reads_the_tagged_function_and_its_parameters() {
        let text = "<seed:think>The Save button is at the top.</seed:think><seed:tool_call>\n<function=click>\n<parameter=coordinate>[500, 80]</parameter>\n</function>\n</seed:tool_call>";
        let parsed = parse(text, &contract()).unwrap();
        assert_eq!(
            parsed.action_in_model_space,
            ModelAction::Click {
                coordinate: ModelPoint::new(500.0, 80.0)
            }
        );
        assert_eq!(parsed.thought, "The Save button is at the top.");
        assert_eq!(&text[parsed.name_span.unwrap()], "click");
    }

    /// Found by the round-trip property test: `0E0` was read as the number 0 and typed as
    /// `0.0`. A parameter's text stays as written unless it is JSON as JSON writes it.
    #[test]
    fn typed_text_that_looks_like_json_stays_as_written() {
        for typed in ["0E0", "007", "1.50", "-0", "5", "true", "[1, 2]", "null"] {
            let text = format!("<seed:tool_call><function=type><parameter=content>{typed}</parameter></function></seed:tool_call>");
            let parsed = parse(&text, &contract()).unwrap();
            assert_eq!(
                parsed.action_in_model_space,
                ModelAction::Type { text: typed.into() },
                "{typed}"
            );
        }
    }

    #[test]
    fn attributes_after_a_parameter_name_are_not_part_of_it() {
        for header in [
            "=content string=\"true\"",
            "=content, string=\"true\"",
            " name=\"content\" string=\"true\"",
        ] {
            let text = format!("<seed:tool_call><function name=\"type\"><parameter{header}>milk</parameter></function></seed:tool_call>");
            let parsed = parse(&text, &contract()).unwrap();
            assert_eq!(
                parsed.action_in_model_space,
                ModelAction::Type {
                    text: "milk".into()
                },
                "{header}"
            );
        }
    }

    #[test]
    fn a_tag_in_the_thought_does_not_break_the_call() {
        let text = "<seed:think>I must answer with <seed:tool_call> tags.</seed:think>\n<seed:tool_call><function=type><parameter=text>milk</parameter></function></seed:tool_call>";
        let parsed = parse(text, &contract()).unwrap();
        assert_eq!(
            parsed.action_in_model_space,
            ModelAction::Type {
                text: "milk".into()
            }
        );
    }
}
