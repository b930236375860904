//! The Recorder: writes a run record of every task from what the bus carries, so the record
//! does not depend on the operator's step loop (nor on the operator staying up).
//!
//! It subscribes to every task's published records (events, steps, step outcomes,
//! reflections, progress, model calls), fetches each frame a step names from the bridge
//! (`device/{serial}/frame/{id}`) as soon as the step's outcome arrives, before the bridge's
//! frame cache moves on, and appends everything to the task's folder ([`store`]). At start,
//! when it hears of a task it has no request for, and when a task finishes, it asks every
//! operator for its log of the task (`svc/operator/*/log`) and takes what it missed: a
//! recorder restarted mid-run ends with the whole record. [`record`] reads records back.

pub mod record;
pub mod store;

use std::collections::{HashMap, HashSet};
use std::future::Future;
use std::path::PathBuf;
use std::time::Duration;

use mobileuse_protocol::{
    Bus, Device, FrameMeta, Message, ModelCallRecord, ProgressRecord, ReflectionRecord, Role,
    RunItem, StepOutcomeRecord, StepRecord, TaskEvent, TaskEventKind, TaskId, TaskLogReply,
    TaskLogRequest,
};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::{Common, RoleArgs};
use serde::Deserialize;
use tokio::sync::mpsc;
use tracing::{debug, info, warn};

use crate::store::{RunDir, StoreError};

/// How long the recorder waits for the operators' logs.
const LOG_TIMEOUT: Duration = Duration::from_secs(5);

/// Flags of `mobileuse-recorder` beyond the common ones.
#[derive(Debug, Clone, clap::Args)]
pub struct RecorderArgs {
    /// Where run records go, one folder per task id [default: $XDG_DATA_HOME/mobileuse/runs
    /// or ~/.local/share/mobileuse/runs].
    #[arg(long, env = "MOBILEUSE_RUNS_DIR")]
    pub runs_dir: Option<PathBuf>,
}

/// The `[recorder]` table.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderFile {
    pub runs_dir: Option<PathBuf>,
}

#[derive(Debug, Clone)]
pub struct RecorderConfig {
    pub runs_dir: PathBuf,
}

/// Where the recorder writes, for the commands that read its records (`mobileuse runs`,
/// `report`, `replay`, `console`, `demo`): `flag` (`--runs-dir` or `MOBILEUSE_RUNS_DIR`), else
/// the config file's `[recorder] runs_dir`, else the default; the recorder's own order.
pub fn runs_dir(flag: Option<PathBuf>, common: &Common) -> anyhow::Result<PathBuf> {
    let file: RecorderFile = common.file.section(Role::Recorder.as_str())?;
    Ok(flag
        .or(file.runs_dir)
        .unwrap_or_else(store::default_runs_dir))
}

impl RoleArgs for RecorderArgs {
    type Config = RecorderConfig;
    const ABOUT: &'static str = "Runs the Recorder on the MobileUse bus: a run record per task.";

    fn role(&self) -> Role {
        Role::Recorder
    }

    fn resolve(&self, common: &Common) -> anyhow::Result<RecorderConfig> {
        Ok(RecorderConfig {
            runs_dir: runs_dir(self.runs_dir.clone(), common)?,
        })
    }

    fn run(
        config: RecorderConfig,
        bus: Bus,
        shutdown: Shutdown,
    ) -> impl Future<Output = anyhow::Result<()>> {
        run(config, bus, shutdown)
    }
}

/// One item heard, with when it was sent.
type Heard = (RunItem, u64);

/// Forwards one record kind from its subscription into the recorder's queue.
async fn forward<T: Message + Into<RunItem> + Send + Sync + 'static>(
    bus: &Bus,
    key: &str,
    queue: mpsc::Sender<Heard>,
) -> anyhow::Result<tokio::task::JoinHandle<()>> {
    let subscription = bus.subscribe::<T>(key).await?;
    Ok(tokio::spawn(async move {
        while let Some((key, body)) = subscription.recv().await {
            match body {
                Ok(env) => {
                    if queue.send((env.body.into(), env.sent_at_ms)).await.is_err() {
                        return;
                    }
                }
                Err(e) => warn!(%key, "record not decoded: {e}"),
            }
        }
    }))
}

/// Records every task until `shutdown`.
pub async fn run(config: RecorderConfig, bus: Bus, shutdown: Shutdown) -> anyhow::Result<()> {
    std::fs::create_dir_all(&config.runs_dir).map_err(|e| {
        anyhow::anyhow!(
            "cannot create the runs directory {}: {e}; give another with --runs-dir",
            config.runs_dir.display()
        )
    })?;
    let (tx, mut rx) = mpsc::channel::<Heard>(1024);
    let keys = bus.keys().recorded();
    let forwards = vec![
        forward::<TaskEvent>(&bus, &keys.events, tx.clone()).await?,
        forward::<StepRecord>(&bus, &keys.steps, tx.clone()).await?,
        forward::<StepOutcomeRecord>(&bus, &keys.outcomes, tx.clone()).await?,
        forward::<ReflectionRecord>(&bus, &keys.reflections, tx.clone()).await?,
        forward::<ProgressRecord>(&bus, &keys.progress, tx.clone()).await?,
        forward::<ModelCallRecord>(&bus, &keys.calls, tx).await?,
    ];
    let mut recorder = Recorder {
        bus,
        runs_dir: config.runs_dir.clone(),
        open: HashMap::new(),
        asked: HashSet::new(),
    };
    info!(runs_dir = %config.runs_dir.display(), "recorder listening");
    // Subscribed first, then the logs: nothing published in between is lost.
    recorder.catch_up(None).await;
    loop {
        tokio::select! {
            heard = rx.recv() => match heard {
                Some((item, at)) => recorder.take(item, at).await,
                None => break,
            },
            () = shutdown.wait() => break,
        }
    }
    for f in forwards {
        f.abort();
    }
    Ok(())
}

struct Recorder {
    bus: Bus,
    runs_dir: PathBuf,
    open: HashMap<TaskId, RunDir>,
    /// Tasks whose log was asked for on their first item (once, even when no operator had it).
    asked: HashSet<TaskId>,
}

fn now_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as u64)
        .unwrap_or(0)
}

impl Recorder {
    fn run_dir(&mut self, task: &TaskId) -> Result<&mut RunDir, StoreError> {
        use std::collections::hash_map::Entry;
        match self.open.entry(task.clone()) {
            Entry::Occupied(open) => Ok(open.into_mut()),
            Entry::Vacant(slot) => Ok(slot.insert(RunDir::open(&self.runs_dir, task)?)),
        }
    }

    /// Takes one heard item into its task's record; asks the operators for what came before
    /// when the task is new to this recorder, and for anything missed when it finished.
    async fn take(&mut self, item: RunItem, at_ms: u64) {
        let task = item.task_id().clone();
        let needs_log = match self.run_dir(&task) {
            Ok(run) => !run.has_request(),
            Err(e) => {
                warn!("{e}");
                return;
            }
        };
        let finished = matches!(
            &item,
            RunItem::Event(TaskEvent {
                event: TaskEventKind::Finished { .. },
                ..
            })
        );
        if needs_log && self.asked.insert(task.clone()) {
            self.catch_up(Some(&task)).await;
        }
        self.store(item, at_ms).await;
        if finished {
            self.catch_up(Some(&task)).await;
            info!(task_id = %task, "run recorded");
        }
    }

    /// Asks every operator for its log (of one task, or of all it holds) and stores what
    /// the record lacks.
    async fn catch_up(&mut self, task: Option<&TaskId>) {
        let key = self.bus.keys().all_operator_logs();
        let request = TaskLogRequest {
            task_id: task.cloned(),
        };
        let replies = match self
            .bus
            .query_all::<TaskLogRequest, TaskLogReply>(&key, request, LOG_TIMEOUT)
            .await
        {
            Ok(replies) => replies,
            Err(e) => {
                warn!("could not ask the operators for their logs: {e}");
                return;
            }
        };
        for reply in replies {
            for log in reply.body.tasks {
                let task = log.request.task_id.clone();
                match self
                    .run_dir(&task)
                    .and_then(|r| r.write_request(&log.request))
                {
                    Ok(()) => {}
                    Err(e) => warn!("{e}"),
                }
                for item in log.items {
                    self.store(item, now_ms()).await;
                }
            }
        }
    }

    /// Appends an item (once) and, for a step outcome, fetches the frames it names.
    async fn store(&mut self, item: RunItem, at_ms: u64) {
        let task = item.task_id().clone();
        let frames = match &item {
            RunItem::Outcome(o) => vec![o.frame_before.clone(), o.frame_after.clone()],
            _ => Vec::new(),
        };
        match self.run_dir(&task).and_then(|run| run.append(&item, at_ms)) {
            Ok(true) => debug!(task_id = %task, key = store::item_key(&item), "recorded"),
            Ok(false) => {}
            Err(e) => warn!("{e}"),
        }
        for frame in frames {
            self.fetch_frame(&task, &frame).await;
        }
    }

    /// Stores a frame the record does not hold yet, fetched from the bridge that serves it.
    async fn fetch_frame(&mut self, task: &TaskId, frame: &FrameMeta) {
        let device = Device::new(&self.bus, frame.device.clone());
        let Ok(run) = self.run_dir(task) else {
            return;
        };
        if run.frame_path(&frame.frame_id).exists() {
            return;
        }
        match device.png(&frame.frame_id).await {
            Ok(png) => {
                if let Err(e) = run.write_frame(&frame.frame_id, &png) {
                    warn!("{e}");
                }
            }
            Err(e) => warn!(
                task_id = %task,
                frame = %frame.frame_id,
                "frame not recorded (the bridge no longer holds it): {e}"
            ),
        }
    }
}
