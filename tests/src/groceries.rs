//! The Groceries task of the end-to-end tests: its instruction, the scripted operator replies
//! that do it on the simulated phone, `mobileuse run` for it, and its notes on the phone.

use mobileuse_protocol::{Action, Point, TerminateStatus};
use mobileuse_test_support::{Script, ScriptEntry, ScriptedModel};
use serde_json::json;

use crate::script::reply;
use crate::{Proc, Router};

pub const INSTRUCTION: &str = "Create a note titled Groceries with milk and eggs";

/// The steps that create the note on the simulated phone: open Notes, new note, replace the
/// pre-filled title, type the body, save, done.
pub fn note_steps() -> Vec<ScriptEntry> {
    vec![
        reply(
            "I need the Notes app.",
            "Open the Notes app",
            json!({"action": "open", "text": "Notes"}),
        ),
        reply(
            "The + button makes a new note.",
            "Tap the + button",
            json!({"action": "click", "coordinate": [948, 2136]}),
        ),
        reply(
            "Focus the title field.",
            "Tap the title field",
            json!({"action": "click", "coordinate": [540, 375]}),
        ),
        reply(
            "The title holds 'Untitled'; clear it.",
            "Clear the title",
            json!({"action": "clear_text"}),
        ),
        reply(
            "Type the title.",
            "Type Groceries",
            json!({"action": "type", "text": "Groceries"}),
        ),
        reply(
            "Now the body.",
            "Tap the note body",
            json!({"action": "click", "coordinate": [540, 700]}),
        ),
        reply(
            "Type the body.",
            "Type the items",
            json!({"action": "type", "text": "milk and eggs"}),
        ),
        reply(
            "Save it.",
            "Tap Save",
            json!({"action": "click", "coordinate": [920, 160]}),
        ),
        reply(
            "The note is saved.",
            "Finish",
            json!({"action": "terminate", "status": "success"}),
        ),
    ]
}

/// The steps of [`note_steps`] as (thought, description, action in device pixels of the
/// simulated phone's 1080x2400 screen).
pub fn note_actions() -> Vec<(&'static str, &'static str, Action)> {
    let click = |x, y| Action::Click {
        coordinate: Point { x, y },
    };
    let typed = |t: &str| Action::Type { text: t.into() };
    vec![
        (
            "I need the Notes app.",
            "Open the Notes app",
            Action::Open {
                text: "Notes".into(),
            },
        ),
        (
            "The + button makes a new note.",
            "Tap the + button",
            click(948, 2136),
        ),
        (
            "Focus the title field.",
            "Tap the title field",
            click(540, 375),
        ),
        (
            "The title holds 'Untitled'; clear it.",
            "Clear the title",
            Action::ClearText,
        ),
        ("Type the title.", "Type Groceries", typed("Groceries")),
        ("Now the body.", "Tap the note body", click(540, 700)),
        ("Type the body.", "Type the items", typed("milk and eggs")),
        ("Save it.", "Tap Save", click(920, 160)),
        (
            "The note is saved.",
            "Finish",
            Action::Terminate {
                status: TerminateStatus::Success,
            },
        ),
    ]
}

/// [`note_steps`] as a model of `family` writes them. A family with no word for clearing
/// a field (UI-TARS, AutoGLM) types the title after the pre-filled "Untitled".
pub fn note_steps_in(family: mobileuse_model::ModelFamily) -> Vec<ScriptEntry> {
    use mobileuse_model::ModelFamily as F;
    let mut steps = note_actions();
    if matches!(family, F::UiTars | F::UiTars10 | F::AutoGlm) {
        steps.retain(|(_, _, a)| *a != Action::ClearText);
    }
    steps
        .iter()
        .map(|(thought, description, action)| {
            crate::script::reply_in(family, thought, description, action)
        })
        .collect()
}

/// A scripted model playing the Groceries steps for the operator, each reply after
/// `latency_ms`: slow enough for a test to do something while the task runs.
pub async fn slow_groceries_model(latency_ms: u64) -> ScriptedModel {
    let steps = note_steps()
        .into_iter()
        .map(|s| s.latency(latency_ms))
        .collect();
    ScriptedModel::start(Script::for_role("operator", steps))
        .await
        .expect("scripted model")
}

/// `mobileuse run` of the Groceries task on `serial`, through `router`.
pub fn run_task(router: &Router, serial: &str) -> Proc {
    run_instruction(router, serial, INSTRUCTION, 20)
}

/// `mobileuse run` of `instruction` on `serial`, through `router`, at most `max_steps` steps.
pub fn run_instruction(router: &Router, serial: &str, instruction: &str, max_steps: u32) -> Proc {
    let max_steps = max_steps.to_string();
    Proc::spawn(
        "mobileuse",
        &[
            "--connect",
            &router.endpoint,
            "run",
            "--device",
            serial,
            "--max-steps",
            &max_steps,
            instruction,
        ],
    )
}

/// The notes on the phone whose title holds "Groceries".
pub fn groceries_notes(state: &serde_json::Value) -> Vec<serde_json::Value> {
    state["notes"]
        .as_array()
        .expect("notes in the phone state")
        .iter()
        .filter(|n| n["title"].as_str().is_some_and(|t| t.contains("Groceries")))
        .cloned()
        .collect()
}
