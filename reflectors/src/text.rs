//! How steps, actions, triggers and reflections are written into the reflectors' and the
//! progressor's prompts. Coordinates stay in device pixels: the screenshots these prompts
//! come with are the device's own frames.

use mobileuse_protocol::{
    Action, ActionReflection, ActionVerdict, ReflectionOutcome, ReflectionRecord, StepSummary,
    TrajectoryTrigger, TrajectoryVerdict,
};

/// An action as the JSON the operator's model would write, e.g.
/// `{"action":"click","coordinate":{"x":540,"y":375}}`.
pub fn action(action: &Action) -> String {
    serde_json::to_string(action).unwrap_or_else(|_| action.name().to_owned())
}

pub fn verdict(v: ActionVerdict) -> &'static str {
    match v {
        ActionVerdict::Success => "success",
        ActionVerdict::WrongPage => "wrong_page",
        ActionVerdict::NoChange => "no_change",
        ActionVerdict::Uncertain => "uncertain",
    }
}

/// `success` or `no_change: the tap missed`.
pub fn action_check(r: &ActionReflection) -> String {
    match &r.error {
        Some(e) => format!("{}: {e}", verdict(r.verdict)),
        None => verdict(r.verdict).to_owned(),
    }
}

/// One step on one line (plus the check on the next when there is one).
pub fn step(s: &StepSummary) -> String {
    let mut line = format!(
        "Step {}: {} | {}",
        s.step,
        s.description.trim(),
        action(&s.action)
    );
    if let Some(r) = &s.action_reflection {
        line.push_str(&format!("\n  check: {}", action_check(r)));
    }
    line
}

/// Steps, one after the other; `none` when there are none.
pub fn steps(steps: &[StepSummary]) -> String {
    if steps.is_empty() {
        return "none".to_owned();
    }
    steps.iter().map(step).collect::<Vec<_>>().join("\n")
}

pub fn trigger(t: &TrajectoryTrigger) -> String {
    match t {
        TrajectoryTrigger::RepeatedAction { count } => {
            format!("the same action was taken {count} times in a row")
        }
        TrajectoryTrigger::Cycle { period } => {
            format!("the last actions repeat in a cycle of {period}")
        }
        TrajectoryTrigger::UnchangedScreen { steps } => format!(
            "the screen did not change for {steps} steps (the last {steps} screenshots are the \
             same); if those steps were swipes, the list may be at its end in that \
             direction, so a swipe the other way, or another action, may be needed"
        ),
        TrajectoryTrigger::ActionErrors { count } => {
            format!("the last {count} actions were judged unsuccessful")
        }
        TrajectoryTrigger::Periodic { every } => format!("the periodic review every {every} steps"),
    }
}

/// One reflection record in a line.
pub fn reflection(r: &ReflectionRecord) -> String {
    let level = r.level.as_str();
    match &r.outcome {
        ReflectionOutcome::Action(a) => format!("{level} check: {}", action_check(a)),
        ReflectionOutcome::Trajectory(t) => format!(
            "{level} review: {} ({})",
            match t.verdict {
                TrajectoryVerdict::OnTrack => "on track",
                TrajectoryVerdict::OffTrack => "off track",
            },
            t.advice
        ),
        ReflectionOutcome::Global(g) => format!("{level} check: {:?}: {}", g.verdict, g.reason),
        ReflectionOutcome::Skipped { reason } => format!("{level} check skipped: {reason}"),
    }
}

/// The progress text, or a sentence saying there is none yet.
pub fn progress(p: &Option<String>) -> String {
    match p.as_deref().map(str::trim) {
        Some(p) if !p.is_empty() => p.to_owned(),
        _ => "Nothing has been recorded yet.".to_owned(),
    }
}
