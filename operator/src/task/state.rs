//! What a task knows: its request, the steps done, notes, the answer, the last feedback and
//! progress, the current frame and the counters; rebuilt from the journal on resume.

use mobileuse_protocol::{
    Action, ActionId, FrameMeta, InstanceId, KnowledgeItem, ModelUsage, StepRecord, StepSummary,
    StepTimings, TaskCounters, TaskOutcome, TaskRequest, TaskResult,
};

use crate::journal::{Done, Entry, Planned};

/// Everything a task knows, rebuilt from the journal on resume.
#[derive(Debug)]
pub struct TaskState {
    pub(super) request: TaskRequest,
    /// The number of the next step.
    pub(super) step: u32,
    pub(super) records: Vec<StepRecord>,
    pub(super) summaries: Vec<StepSummary>,
    /// The content hash of each step's after-frame, for the unchanged-screen trigger.
    pub(super) screens: Vec<Option<u64>>,
    pub(super) notes: Vec<String>,
    pub(super) answer: Option<String>,
    pub(super) feedback: Option<String>,
    pub(super) progress: Option<String>,
    pub(super) frame: Option<FrameMeta>,
    pub(super) terminates: u32,
    pub(super) counters: TaskCounters,
    pub(super) pending: Option<Planned>,
    pub(super) resumed_from: Option<u32>,
    /// K_I, retrieved once at task start (journaled); `None` until then.
    pub(super) knowledge: Option<Vec<KnowledgeItem>>,
    /// The operator instance that accepted the task, from the journal (`None` in journals
    /// written before it was recorded).
    accepted_by: Option<InstanceId>,
    /// What planning the current step cost outside the model (its screenshot and journal
    /// times), for the step's outcome record; not journaled.
    pub(super) planning: StepTimings,
}

impl TaskState {
    pub fn new(request: TaskRequest) -> TaskState {
        TaskState {
            request,
            step: 0,
            records: Vec::new(),
            summaries: Vec::new(),
            screens: Vec::new(),
            notes: Vec::new(),
            answer: None,
            feedback: None,
            progress: None,
            frame: None,
            terminates: 0,
            counters: TaskCounters::default(),
            pending: None,
            resumed_from: None,
            knowledge: None,
            accepted_by: None,
            planning: StepTimings::default(),
        }
    }

    /// Rebuilds a task from its journal; `None` when the journal holds no start.
    pub fn replay(entries: Vec<Entry>) -> Option<TaskState> {
        let mut entries = entries.into_iter();
        let Some(Entry::Started { request, operator }) = entries.next() else {
            return None;
        };
        let mut state = TaskState::new(request);
        state.accepted_by = operator;
        for entry in entries {
            match entry {
                Entry::Started { .. } | Entry::Finished { .. } => {}
                Entry::Knowledge { items } => state.knowledge = Some(items),
                Entry::Planned(planned) => state.pending = Some(planned),
                Entry::Done(done) => {
                    state.pending = None;
                    state.apply_done(done);
                }
            }
        }
        state.resumed_from = Some(state.pending.as_ref().map_or(state.step, |p| p.step));
        Some(state)
    }

    /// Takes a finished step into the state (live, or replayed from the journal).
    pub(super) fn apply_done(&mut self, done: Done) {
        let Done {
            record,
            frame_after,
            feedback,
            progress,
            counters,
        } = done;
        match &record.action {
            Action::TakeNote { text } => self.notes.push(text.clone()),
            Action::Answer { text } => self.answer = Some(text.clone()),
            Action::Terminate { .. } => self.terminates += 1,
            _ => {}
        }
        self.step = record.step + 1;
        self.summaries.push(StepSummary {
            step: record.step,
            action: record.action.clone(),
            description: record.description.clone(),
            thought: record.thought.clone(),
            action_reflection: None,
            frame_after: Some(frame_after.frame_id.clone()),
        });
        self.records.push(record);
        self.screens.push(frame_after.content_hash);
        self.frame = Some(frame_after);
        self.feedback = feedback;
        if progress.is_some() {
            self.progress = progress;
        }
        self.counters = counters;
    }

    pub fn request(&self) -> &TaskRequest {
        &self.request
    }

    /// The operator instance that accepted the task, when the journal says.
    pub fn accepted_by(&self) -> Option<&InstanceId> {
        self.accepted_by.as_ref()
    }

    /// The action id of the step that was planned but not finished, which a resume re-sends.
    pub fn pending_action_id(&self) -> Option<&ActionId> {
        self.pending.as_ref().map(|p| &p.action_id)
    }

    /// The end of the task when its step budget is spent.
    pub(super) fn budget_exhausted(&self) -> Option<(TaskOutcome, String)> {
        let max_steps = self.request.options.max_steps;
        (self.step >= max_steps).then(|| {
            (
                TaskOutcome::StepBudgetExhausted,
                format!("the step budget of {max_steps} ran out"),
            )
        })
    }

    /// Counts the tokens of model calls made for this task.
    pub(super) fn add_usage(&mut self, usage: &[ModelUsage]) {
        for u in usage {
            self.counters.prompt_tokens += u64::from(u.prompt_tokens);
            self.counters.completion_tokens += u64::from(u.completion_tokens);
        }
    }

    /// The task's result as it stands.
    pub(super) fn result(&self, outcome: TaskOutcome, reason: String) -> TaskResult {
        TaskResult {
            outcome,
            answer: self.answer.clone(),
            steps: self.step,
            reason,
            counters: self.counters.clone(),
        }
    }

    /// K_I as the prompt shows it, one item a line.
    pub(super) fn knowledge_text(&self) -> String {
        self.knowledge
            .iter()
            .flatten()
            .map(|k| format!("- [{}] {}", k.app, k.text))
            .collect::<Vec<_>>()
            .join("\n")
    }

    pub(super) fn knowledge_ids(&self) -> Vec<mobileuse_protocol::KnowledgeId> {
        self.knowledge
            .iter()
            .flatten()
            .map(|k| k.knowledge_id.clone())
            .collect()
    }
}
