//! When to ask the Trajectory Reflector (DESIGN.md section 1; the paper's section 3.2 and
//! its authors' toolkit). A trigger fires on step n (counted from 1) when one of these holds:
//!
//! - the same action (not `swipe` or `wait`) three times in a row;
//! - a cycle: A-B-A-B or A-B-C-A-B-C over the last steps;
//! - three equal after-frames in a row (the bridge's content hash, which leaves out the top
//!   3.5% of rows, the status bar); a `wait` breaks the run, and the operator's own
//!   `take_note`/`answer`/`terminate` steps, whose after-frame is their before-frame, are
//!   passed over;
//! - three wrong-page or no-change action verdicts in a row (`uncertain` is no failure);
//! - periodically, on steps 5, 10, 15, ...
//!
//! and nothing fired within [`COOL_DOWN`] steps of the start or of the last firing: steps 1
//! to 3 never fire, and after a firing on step k the next can be on step k + 4 at the
//! earliest, so a persistent loop asks the reflector once, not on every step.
//!
//! Two taps count as the same action when they land within [`SAME_POINT_PX`] of each other,
//! since a model rarely repeats a tap to the pixel.

use mobileuse_protocol::{Action, ActionVerdict, Point, StepSummary, TrajectoryTrigger};

/// Taps closer than this (in device pixels, on both axes) are the same tap.
pub const SAME_POINT_PX: i32 = 24;
/// No trigger fires within this many steps of the start or of the last firing.
pub const COOL_DOWN: usize = 3;
const REPEAT: usize = 3;
const ERRORS: usize = 3;
const EQUAL_FRAMES: usize = 3;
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

/// Whether the after-frames of the last [`EQUAL_FRAMES`] device steps are equal, with no
/// `wait` among them.
fn equal_frames(steps: &[StepSummary], screens: &[Option<u64>]) -> bool {
    let mut run: Option<(u64, usize)> = None;
    for i in (0..steps.len().min(screens.len())).rev() {
        let action = &steps[i].action;
        if matches!(action, Action::Wait { .. }) {
            return false;
        }
        if !action.runs_on_device() {
            continue;
        }
        let Some(hash) = screens[i] else {
            return false;
        };
        match run {
            None => run = Some((hash, 1)),
            Some((first, count)) if first == hash => run = Some((first, count + 1)),
            Some(_) => return false,
        }
        if run.is_some_and(|(_, count)| count == EQUAL_FRAMES) {
            return true;
        }
    }
    false
}

/// A failed action check, as the failure trigger counts it.
fn failed_check(step: &StepSummary) -> bool {
    step.action_reflection.as_ref().is_some_and(|r| {
        matches!(
            r.verdict,
            ActionVerdict::WrongPage | ActionVerdict::NoChange
        )
    })
}

/// The first condition that holds for the trajectory `steps` (oldest first), cool-down
/// aside.
fn condition(steps: &[StepSummary], screens: &[Option<u64>]) -> Option<TrajectoryTrigger> {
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
    if equal_frames(steps, screens) {
        return Some(TrajectoryTrigger::UnchangedScreen {
            steps: EQUAL_FRAMES as u32,
        });
    }
    if n >= ERRORS && steps[n - ERRORS..].iter().all(failed_check) {
        return Some(TrajectoryTrigger::ActionErrors {
            count: ERRORS as u32,
        });
    }
    if n.is_multiple_of(PERIOD) {
        return Some(TrajectoryTrigger::Periodic {
            every: PERIOD as u32,
        });
    }
    None
}

/// The trigger that fires on the last step of the trajectory so far (oldest step first), if
/// any. `screens[i]` is the content hash of step `i`'s after-frame (`None` when the bridge
/// gave none). The cool-down is replayed over the whole trajectory, so the answer depends on
/// the steps alone and a resumed task fires exactly where the first run would have.
pub fn detect(steps: &[StepSummary], screens: &[Option<u64>]) -> Option<TrajectoryTrigger> {
    let mut last_firing = 0;
    let mut fired = None;
    for n in 1..=steps.len() {
        fired = None;
        if n - last_firing <= COOL_DOWN {
            continue;
        }
        fired = condition(&steps[..n], &screens[..n.min(screens.len())]);
        if fired.is_some() {
            last_firing = n;
        }
    }
    fired
}

#[cfg(test)]
mod tests {
    //! Each rule as DESIGN.md section 1 states the reference behaviour (the paper's
    //! trajectory reflector and its authors' toolkit).
    use super::*;
    use mobileuse_protocol::{ActionReflection, SystemButton};

    fn click(x: i32, y: i32) -> Action {
        Action::Click {
            coordinate: Point { x, y },
        }
    }

    /// A click that is like no other in these tests.
    fn other(i: usize) -> Action {
        click(2000 + 100 * i as i32, 2000)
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

    /// Distinct screens, one per step.
    fn fresh(n: usize) -> Vec<Option<u64>> {
        (0..n as u64).map(|i| Some(1000 + i)).collect()
    }

    fn detect_(s: &[StepSummary]) -> Option<TrajectoryTrigger> {
        detect(s, &fresh(s.len()))
    }

    /// The steps (counted from 1) on which a trigger fires as the trajectory grows.
    fn firings(s: &[StepSummary], screens: &[Option<u64>]) -> Vec<usize> {
        (1..=s.len())
            .filter(|&n| detect(&s[..n], &screens[..n]).is_some())
            .collect()
    }

    #[test]
    fn three_near_taps_fire_but_two_do_not() {
        let base = vec![other(0), click(100, 200), click(110, 205)];
        assert_eq!(detect_(&steps(&base)), None);
        let mut three = base.clone();
        three.push(click(95, 190));
        assert_eq!(
            detect_(&steps(&three)),
            Some(TrajectoryTrigger::RepeatedAction { count: 3 })
        );
        let mut apart = base;
        apart.push(click(400, 900));
        assert_eq!(detect_(&steps(&apart)), None);
    }

    #[test]
    fn swipes_and_waits_may_repeat() {
        let swipe = Action::Swipe {
            coordinate: Point { x: 500, y: 1800 },
            coordinate2: Point { x: 500, y: 600 },
        };
        let s = steps(&[other(0), swipe.clone(), swipe.clone(), swipe]);
        assert_eq!(detect_(&s), None);
        let wait = Action::Wait { time_ms: 1000 };
        let s = steps(&[other(0), wait.clone(), wait.clone(), wait]);
        assert_eq!(detect_(&s), None);
    }

    #[test]
    fn cycles_of_two_and_three() {
        let (a, b, c) = (
            click(1, 1),
            click(500, 500),
            Action::SystemButton {
                button: SystemButton::Back,
            },
        );
        let s = steps(&[a.clone(), b.clone(), a.clone(), b.clone()]);
        assert_eq!(detect_(&s), Some(TrajectoryTrigger::Cycle { period: 2 }));
        // A-B-C-A-B-C on steps 4 to 9: the periodic review fires on step 5, so the cycle is
        // found on step 9, the first step out of that cool-down.
        let mut actions = vec![other(0), other(1), other(2)];
        actions.extend([
            a.clone(),
            b.clone(),
            c.clone(),
            a.clone(),
            b.clone(),
            c.clone(),
        ]);
        let s = steps(&actions);
        assert_eq!(firings(&s, &fresh(9)), vec![5, 9]);
        assert_eq!(detect_(&s), Some(TrajectoryTrigger::Cycle { period: 3 }));
        let s = steps(&[a.clone(), b.clone(), c, b]);
        assert_eq!(detect_(&s), None, "A-B-C-B is no cycle");
    }

    #[test]
    fn three_equal_after_frames_fire_and_a_wait_breaks_the_run() {
        // Reference: 3 equal after-frames, a wait breaks the run. One step earlier than
        // "3 steps that each left the screen as it was" (which needs 4 equal frames).
        let actions = [other(0), other(1), other(2), other(3)];
        let same = Some(7);
        let screens = [Some(1), same, same, same];
        assert_eq!(
            detect(&steps(&actions), &screens),
            Some(TrajectoryTrigger::UnchangedScreen { steps: 3 })
        );
        let screens = [Some(1), Some(2), same, same];
        assert_eq!(detect(&steps(&actions), &screens), None);
        let waits = [other(0), other(1), Action::Wait { time_ms: 500 }, other(3)];
        let screens = [same, same, same, same];
        assert_eq!(
            detect(&steps(&waits), &screens),
            None,
            "the wait breaks the run"
        );
        // The operator's own steps are passed over: their after-frame is their before-frame.
        let note = Action::TakeNote { text: "x".into() };
        let with_note = [other(0), other(1), note, other(3)];
        let screens = [Some(1), same, same, same];
        assert_eq!(
            detect(&steps(&with_note), &screens),
            None,
            "only two device steps"
        );
        // Unknown hashes never fire.
        assert_eq!(detect(&steps(&actions), &[None; 4]), None);
    }

    #[test]
    fn three_wrong_page_or_no_change_verdicts_in_a_row_and_uncertain_is_no_failure() {
        let mut s = steps(&[other(0), other(1), other(2), other(3)]);
        let verdicts = [
            ActionVerdict::Success,
            ActionVerdict::NoChange,
            ActionVerdict::WrongPage,
            ActionVerdict::NoChange,
        ];
        for (step, verdict) in s.iter_mut().zip(verdicts) {
            step.action_reflection = Some(ActionReflection {
                verdict,
                error: None,
                changed: vec![],
            });
        }
        assert_eq!(
            detect_(&s),
            Some(TrajectoryTrigger::ActionErrors { count: 3 })
        );
        s[2].action_reflection.as_mut().unwrap().verdict = ActionVerdict::Uncertain;
        assert_eq!(detect_(&s), None, "uncertain breaks the run");
        s[2].action_reflection = None;
        assert_eq!(detect_(&s), None, "so does an unchecked step");
    }

    #[test]
    fn periodic_on_steps_5_10_15() {
        let actions: Vec<Action> = (0..16).map(other).collect();
        let s = steps(&actions);
        assert_eq!(firings(&s, &fresh(16)), vec![5, 10, 15]);
    }

    #[test]
    fn nothing_fires_within_3_steps_of_the_start_or_of_the_last_firing() {
        // The same tap on every step: without the cool-down it would fire on steps 3, 4, 5,
        // ...; with it, on step 4 (the first out of the start's cool-down), then every
        // fourth step, and the periodic review of step 5 and 10 is held back too.
        let actions = vec![click(540, 350); 13];
        let screens = vec![Some(7); 13];
        assert_eq!(firings(&steps(&actions), &screens), vec![4, 8, 12]);
        // A cycle the model keeps going round fires as rarely.
        let (a, b) = (click(1, 1), click(500, 500));
        let cycle: Vec<Action> = (0..12)
            .map(|i| if i % 2 == 0 { a.clone() } else { b.clone() })
            .collect();
        assert_eq!(firings(&steps(&cycle), &fresh(12)), vec![4, 8, 12]);
        // Steps 1 to 3 never fire, whatever happens on them.
        let three = vec![click(540, 350); 3];
        assert_eq!(firings(&steps(&three), &[Some(7); 3]), Vec::<usize>::new());
    }
}
