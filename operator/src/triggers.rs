//! When to ask the Trajectory Reflector (DESIGN.md section 1, issue 6):
//!
//! - the same action (not `swipe` or `wait`) three times in a row;
//! - a cycle: A-B-A-B or A-B-C-A-B-C over the last steps;
//! - the screen unchanged by each of the last three steps that ran on the device (waits and
//!   the operator's own `take_note`/`answer`/`terminate` are not counted), judged by the
//!   bridge's content hash of the after-frames (frame ids differ per capture);
//! - three action-reflection failures in a row;
//! - periodically: after a cold start of 3 steps, every 5 steps (steps 8, 13, 18, ...).
//!
//! Two taps count as the same action when they land within [`SAME_POINT_PX`] of each other,
//! since a model rarely repeats a tap to the pixel.

use mobileuse_protocol::{Action, ActionVerdict, Point, StepSummary, TrajectoryTrigger};

/// Taps closer than this (in device pixels, on both axes) are the same tap.
pub const SAME_POINT_PX: i32 = 24;
const REPEAT: usize = 3;
const ERRORS: usize = 3;
const UNCHANGED: usize = 3;
const COLD_START: usize = 3;
const PERIOD: usize = 5;

fn near(a: Point, b: Point) -> bool {
    (a.x - b.x).abs() <= SAME_POINT_PX && (a.y - b.y).abs() <= SAME_POINT_PX
}

/// Whether two actions are the same for loop detection.
pub fn same(a: &Action, b: &Action) -> bool {
    use Action::*;
    match (a, b) {
        (Click { coordinate: p }, Click { coordinate: q }) => near(*p, *q),
        (LongPress { coordinate: p, .. }, LongPress { coordinate: q, .. }) => near(*p, *q),
        (
            Swipe {
                coordinate: p,
                coordinate2: p2,
            },
            Swipe {
                coordinate: q,
                coordinate2: q2,
            },
        ) => near(*p, *q) && near(*p2, *q2),
        _ => a == b,
    }
}

/// Whether the last [`UNCHANGED`] counted steps each left the screen as it was: a step's
/// after-frame hash equals the one before it (the previous step's after-frame).
fn screen_unchanged(steps: &[StepSummary], screens: &[Option<u64>]) -> bool {
    let counted = |a: &Action| a.runs_on_device() && !matches!(a, Action::Wait { .. });
    let mut unchanged = 0;
    for i in (1..steps.len().min(screens.len())).rev() {
        if !counted(&steps[i].action) {
            continue;
        }
        match (screens[i - 1], screens[i]) {
            (Some(before), Some(after)) if before == after => unchanged += 1,
            _ => return false,
        }
        if unchanged == UNCHANGED {
            return true;
        }
    }
    false
}

/// The first trigger that fires for the trajectory so far (oldest step first). `screens[i]`
/// is the content hash of step `i`'s after-frame (`None` when the bridge gave none).
pub fn detect(steps: &[StepSummary], screens: &[Option<u64>]) -> Option<TrajectoryTrigger> {
    let actions: Vec<&Action> = steps.iter().map(|s| &s.action).collect();
    let n = actions.len();

    if n >= REPEAT {
        let last = actions[n - 1];
        let repeatable = !matches!(last, Action::Swipe { .. } | Action::Wait { .. });
        if repeatable && actions[n - REPEAT..].iter().all(|a| same(a, last)) {
            return Some(TrajectoryTrigger::RepeatedAction {
                count: REPEAT as u32,
            });
        }
    }

    for period in [2usize, 3] {
        if n >= 2 * period {
            let tail = &actions[n - 2 * period..];
            let repeats = (0..period).all(|i| same(tail[i], tail[i + period]));
            let distinct = (1..period).all(|i| !same(tail[0], tail[i]));
            if repeats && distinct {
                return Some(TrajectoryTrigger::Cycle {
                    period: period as u32,
                });
            }
        }
    }

    if screen_unchanged(steps, screens) {
        return Some(TrajectoryTrigger::UnchangedScreen {
            steps: UNCHANGED as u32,
        });
    }

    if n >= ERRORS
        && steps[n - ERRORS..].iter().all(|s| {
            s.action_reflection
                .as_ref()
                .is_some_and(|r| r.verdict != ActionVerdict::Success)
        })
    {
        return Some(TrajectoryTrigger::ActionErrors {
            count: ERRORS as u32,
        });
    }

    if n > COLD_START && (n - COLD_START).is_multiple_of(PERIOD) {
        return Some(TrajectoryTrigger::Periodic {
            every: PERIOD as u32,
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use mobileuse_protocol::ActionReflection;

    fn detect_(s: &[StepSummary]) -> Option<TrajectoryTrigger> {
        detect(s, &[])
    }

    #[test]
    fn three_steps_that_leave_the_screen_as_it_was() {
        let actions = [
            click(1, 1),
            click(300, 300),
            Action::Wait { time_ms: 500 },
            click(600, 600),
            click(900, 900),
        ];
        let same = Some(7);
        // Steps 1, 3 and 4 left the screen as it was; the wait is not counted.
        let screens = [same; 5];
        assert_eq!(
            detect(&steps(&actions), &screens),
            Some(TrajectoryTrigger::UnchangedScreen { steps: 3 })
        );
        // Step 3 changed it.
        let screens = [Some(1), same, same, Some(8), Some(8)];
        assert_eq!(detect(&steps(&actions), &screens), None);
        // Unknown hashes never fire.
        assert_eq!(detect(&steps(&actions), &[None; 5]), None);
    }

    fn click(x: i32, y: i32) -> Action {
        Action::Click {
            coordinate: Point { x, y },
        }
    }

    fn steps(actions: &[Action]) -> Vec<StepSummary> {
        actions
            .iter()
            .enumerate()
            .map(|(i, a)| StepSummary {
                step: i as u32,
                action: a.clone(),
                description: String::new(),
                thought: String::new(),
                action_reflection: None,
                frame_after: None,
            })
            .collect()
    }

    #[test]
    fn three_near_taps_fire_but_two_do_not() {
        assert_eq!(detect_(&steps(&[click(100, 200), click(110, 205)])), None);
        assert_eq!(
            detect_(&steps(&[click(100, 200), click(110, 205), click(95, 190)])),
            Some(TrajectoryTrigger::RepeatedAction { count: 3 })
        );
        assert_eq!(
            detect_(&steps(&[click(100, 200), click(100, 200), click(400, 900)])),
            None
        );
    }

    #[test]
    fn swipes_and_waits_may_repeat() {
        let swipe = Action::Swipe {
            coordinate: Point { x: 500, y: 1800 },
            coordinate2: Point { x: 500, y: 600 },
        };
        assert_eq!(
            detect_(&steps(&[swipe.clone(), swipe.clone(), swipe])),
            None
        );
        let wait = Action::Wait { time_ms: 1000 };
        assert_eq!(detect_(&steps(&[wait.clone(), wait.clone(), wait])), None);
    }

    #[test]
    fn cycles_of_two_and_three() {
        let (a, b, c) = (
            click(1, 1),
            click(500, 500),
            Action::SystemButton {
                button: mobileuse_protocol::SystemButton::Back,
            },
        );
        assert_eq!(
            detect_(&steps(&[a.clone(), b.clone(), a.clone(), b.clone()])),
            Some(TrajectoryTrigger::Cycle { period: 2 })
        );
        assert_eq!(
            detect_(&steps(&[
                a.clone(),
                b.clone(),
                c.clone(),
                a.clone(),
                b.clone(),
                c.clone()
            ])),
            Some(TrajectoryTrigger::Cycle { period: 3 })
        );
        assert_eq!(detect_(&steps(&[a.clone(), b.clone(), c, b])), None);
    }

    #[test]
    fn three_reflection_failures_in_a_row() {
        let mut s = steps(&[click(1, 1), click(300, 300), click(600, 600)]);
        for step in &mut s {
            step.action_reflection = Some(ActionReflection {
                verdict: ActionVerdict::NoChange,
                error: None,
                changed: vec![],
            });
        }
        assert_eq!(
            detect_(&s),
            Some(TrajectoryTrigger::ActionErrors { count: 3 })
        );
        s[1].action_reflection.as_mut().unwrap().verdict = ActionVerdict::Success;
        assert_eq!(detect_(&s), None);
    }

    #[test]
    fn periodic_after_cold_start() {
        let fired: Vec<usize> = (1..=14)
            .filter(|n| {
                let actions: Vec<Action> = (0..*n).map(|i| click(i as i32 * 100, 0)).collect();
                detect_(&steps(&actions)).is_some()
            })
            .collect();
        assert_eq!(fired, vec![8, 13]);
    }
}
