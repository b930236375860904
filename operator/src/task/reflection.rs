//! The three reflectors, asked on demand through their worker pools: the Action Reflector
//! when the action's confidence is at most theta, the Trajectory Reflector when a trigger
//! fires, the Global Reflector on the first successful `terminate`. Every decision, asked or
//! skipped, is published as a `ReflectionRecord`; a missing or failing reflector is a
//! skipped reflection, never a failed task.

use std::time::Duration;

use mobileuse_protocol::{
    ActionReflection, ActionReflectionRequest, FrameMeta, FrameRef, GlobalReflectionRequest,
    GlobalVerdict, Message, PoolError, ReflectionLevel, ReflectionOutcome, ReflectionRecord,
    StepSummary, TrajectoryReflectionRequest, TrajectoryVerdict, WorkerPool,
};
use tracing::warn;

use super::state::TaskState;
use super::{publish, record_call, Shared};
use crate::journal::Planned;
use crate::triggers;

/// Publishes that a reflection did not run, and why.
pub(super) async fn skip(
    shared: &Shared,
    state: &TaskState,
    step: u32,
    level: ReflectionLevel,
    reason: &str,
) {
    let task_id = &state.request.task_id;
    let record = ReflectionRecord {
        task_id: task_id.clone(),
        step,
        level,
        outcome: ReflectionOutcome::Skipped {
            reason: reason.to_owned(),
        },
        usage: None,
        call: None,
        prepare_ms: 0,
    };
    let key = shared.bus.keys().reflection(task_id, step, level);
    publish(shared, &key, record).await;
}

/// Asks a reflector through its pool; a missing or failing role is logged and skipped.
async fn reflect<Req: Message + Clone>(
    shared: &Shared,
    state: &mut TaskState,
    pool: &WorkerPool,
    (step, level): (u32, ReflectionLevel),
    request: Req,
) -> Option<ReflectionRecord> {
    let timeout = Duration::from_millis(shared.config.reflector_timeout_ms);
    match pool
        .request::<Req, ReflectionRecord>(request, timeout)
        .await
    {
        Ok(served) => {
            let mut record = served.reply.body;
            if let Some(call) = record.call.take() {
                record_call(shared, state, level.role(), call).await;
            }
            if let Some(usage) = &record.usage {
                state.add_usage(std::slice::from_ref(usage));
            }
            let key = shared
                .bus
                .keys()
                .reflection(&state.request.task_id, step, level);
            publish(shared, &key, record.clone()).await;
            Some(record)
        }
        Err(e) => {
            let reason = match &e {
                PoolError::NoInstance { role } => format!("no {role} is alive"),
                other => format!("{other}"),
            };
            warn!(level = level.as_str(), "reflection skipped: {reason}");
            skip(shared, state, step, level, &reason).await;
            None
        }
    }
}

fn frame_ref(frame: &FrameMeta) -> FrameRef {
    FrameRef {
        device: frame.device.clone(),
        frame_id: frame.frame_id.clone(),
    }
}

/// The Action Reflector's verdict on a device action whose confidence is at most theta.
pub(super) async fn action(
    shared: &Shared,
    state: &mut TaskState,
    planned: &Planned,
    frame_after: &FrameMeta,
    reflections: &mut Vec<ReflectionRecord>,
) -> Option<ActionReflection> {
    let options = &state.request.options;
    let theta = options.theta;
    let reason = if !options.action_reflector {
        Some("action reflector switched off for this task".to_owned())
    } else {
        match planned.confidence {
            Some(c) if c > theta => Some(format!("confident action: {c:.5} > theta {theta}")),
            _ => None,
        }
    };
    if let Some(reason) = reason {
        state.counters.action_reflections_skipped += 1;
        let level = ReflectionLevel::Action;
        skip(shared, state, planned.step, level, &reason).await;
        return None;
    }
    let request = ActionReflectionRequest {
        task_id: state.request.task_id.clone(),
        step: planned.step,
        instruction: state.request.instruction.clone(),
        action: planned.action.clone(),
        description: planned.description.clone(),
        thought: planned.thought.clone(),
        before: frame_ref(&planned.frame_before),
        after: frame_ref(frame_after),
    };
    let pool = &shared.pools.action;
    let at = (planned.step, ReflectionLevel::Action);
    let Some(record) = reflect(shared, state, pool, at, request).await else {
        state.counters.action_reflections_skipped += 1;
        return None;
    };
    state.counters.action_reflections += 1;
    reflections.push(record.clone());
    match record.outcome {
        ReflectionOutcome::Action(reflection) => Some(reflection),
        _ => None,
    }
}

/// The Trajectory Reflector's advice when a trigger fires on the steps so far (this one
/// included); `Some` only when it finds the task off track.
pub(super) async fn trajectory(
    shared: &Shared,
    state: &mut TaskState,
    step: u32,
    (summaries, screens): (&[StepSummary], &[Option<u64>]),
    reflections: &mut Vec<ReflectionRecord>,
) -> Option<String> {
    let on = state.request.options.trajectory_reflector;
    let Some(trigger) = on.then(|| triggers::detect(summaries, screens)).flatten() else {
        state.counters.trajectory_reflections_skipped += 1;
        let reason = if on {
            "no trigger fired"
        } else {
            "trajectory reflector switched off for this task"
        };
        skip(shared, state, step, ReflectionLevel::Trajectory, reason).await;
        return None;
    };
    let recent: Vec<StepSummary> = summaries.iter().rev().take(5).rev().cloned().collect();
    let frames = recent
        .iter()
        .filter_map(|s| s.frame_after.clone())
        .map(|frame_id| FrameRef {
            device: state.request.device.clone(),
            frame_id,
        })
        .collect();
    let request = TrajectoryReflectionRequest {
        task_id: state.request.task_id.clone(),
        step,
        instruction: state.request.instruction.clone(),
        trigger,
        recent,
        progress: state.progress.clone(),
        frames,
    };
    let pool = &shared.pools.trajectory;
    let at = (step, ReflectionLevel::Trajectory);
    let record = reflect(shared, state, pool, at, request).await?;
    state.counters.trajectory_reflections += 1;
    reflections.push(record.clone());
    match record.outcome {
        ReflectionOutcome::Trajectory(t) if t.verdict == TrajectoryVerdict::OffTrack => {
            Some(format!(
                "A review of your recent steps says you are off track: {}",
                t.advice
            ))
        }
        _ => None,
    }
}

/// The Global Reflector's verdict on the whole run, asked when the operator first says the
/// task succeeded.
pub(super) async fn global(
    shared: &Shared,
    state: &mut TaskState,
    planned: &Planned,
) -> Option<(GlobalVerdict, String)> {
    let mut last_frames: Vec<_> = state
        .summaries
        .iter()
        .rev()
        .filter_map(|s| s.frame_after.clone())
        .take(3)
        .collect();
    last_frames.reverse();
    let frames = last_frames
        .into_iter()
        .map(|frame_id| FrameRef {
            device: state.request.device.clone(),
            frame_id,
        })
        .collect();
    let request = GlobalReflectionRequest {
        task_id: state.request.task_id.clone(),
        step: planned.step,
        instruction: state.request.instruction.clone(),
        history: state.summaries.clone(),
        progress: state.progress.clone(),
        frames,
    };
    let pool = &shared.pools.global;
    let at = (planned.step, ReflectionLevel::Global);
    let record = reflect(shared, state, pool, at, request).await?;
    state.counters.global_reflections += 1;
    match record.outcome {
        ReflectionOutcome::Global(g) => Some((g.verdict, g.reason)),
        _ => None,
    }
}
