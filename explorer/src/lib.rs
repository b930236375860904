//! The Explorer: explores an unfamiliar app with no instruction, keeps what it learns in the
//! knowledge store, and serves retrieval on the bus.
//!
//! - [`run`]: the service. Serves `knowledge/query` (as the knowledge role, `KnowledgeQuery`
//!   -> `KnowledgeReply`) and `svc/explorer/{instance}` (`ExploreRequest` -> `ExploreReport`).
//! - [`explore`]: one exploration run (explorer, summarizer and critic models, the bridge's
//!   queryables).
//! - [`safety`]: what exploration never does, checked before every action.
//! - [`store`]: the SQLite knowledge store (FTS5, near-duplicate merging, schema version,
//!   JSON import and export).
//! - [`apps`]: which app an instruction names or implies (the alias table).
//!
//! Architecture invariant: the store file is opened only by this crate (the `mobileuse
//! knowledge` command links it); every other role reaches knowledge through
//! `knowledge/query`.

pub mod apps;
pub mod explore;
pub mod safety;
pub mod select;
pub mod store;

use std::future::Future;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use mobileuse_model::{ModelArgs, ModelClient, ModelConfig};
use mobileuse_protocol::{
    Bus, Envelope, ErrorCode, ExploreReport, ExploreRequest, KnowledgeQuery, KnowledgeReply, Role,
    ServiceError, TaskId,
};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::{Common, RoleArgs};
use serde::Deserialize;
use tracing::{info, warn};

use crate::explore::{ExploreSettings, Models};
use crate::store::KnowledgeStore;

/// Flags of `mobileuse-explorer` beyond the common ones.
#[derive(Debug, Clone, clap::Args)]
pub struct ExplorerArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// The knowledge store file [default: $XDG_DATA_HOME/mobileuse/knowledge.sqlite or
    /// ~/.local/share/mobileuse/knowledge.sqlite].
    #[arg(long, env = "MOBILEUSE_KNOWLEDGE_DB")]
    pub knowledge_db: Option<PathBuf>,
    /// Sampling temperature of the exploring agent (above 0, so runs differ) [default: 1, the
    /// paper's setting].
    #[arg(long, env = "MOBILEUSE_EXPLORE_TEMPERATURE")]
    pub explore_temperature: Option<f32>,
    /// Ask the critic after every this many steps, 0 for never [default: 3].
    #[arg(long)]
    pub critic_every: Option<u32>,
    /// How retrieval picks a task's knowledge: `search` (the store's ranking) or `model`
    /// (the reference's optional step: the model picks the app and the items from the
    /// store's best 20) [default: search].
    #[arg(long, env = "MOBILEUSE_KNOWLEDGE_SELECT", value_enum)]
    pub knowledge_select: Option<select::KnowledgeSelect>,
}

/// The `[explorer]` table.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplorerFile {
    pub model: Option<ModelConfig>,
    pub knowledge_db: Option<PathBuf>,
    pub explore_temperature: Option<f32>,
    pub critic_every: Option<u32>,
    pub critic_frames: Option<usize>,
    pub max_reasks: Option<u32>,
    pub knowledge_select: Option<select::KnowledgeSelect>,
}

/// The explorer's resolved settings.
#[derive(Debug, Clone)]
pub struct ExplorerConfig {
    /// `None`: no model configured; exploration requests are refused with advice, knowledge
    /// is still served.
    pub model: Option<ModelConfig>,
    pub knowledge_db: PathBuf,
    pub explore_temperature: f32,
    pub settings: ExploreSettings,
    pub knowledge_select: select::KnowledgeSelect,
}

/// `mobileuse-explorer`; `--print-config` masks the API key (`ModelConfig`'s Debug).
impl RoleArgs for ExplorerArgs {
    type Config = ExplorerConfig;
    const ABOUT: &'static str = "Runs the Explorer on the MobileUse bus: exploration of \
        unfamiliar apps and the knowledge store's retrieval service.";

    fn role(&self) -> Role {
        Role::Explorer
    }

    fn resolve(&self, common: &Common) -> anyhow::Result<ExplorerConfig> {
        let file: ExplorerFile = common.file.section(self.table())?;
        let temperature = self
            .explore_temperature
            .or(file.explore_temperature)
            .unwrap_or(1.0);
        if !(temperature > 0.0 && temperature <= 2.0) {
            anyhow::bail!(
                "--explore-temperature {temperature}: exploration needs a temperature above 0 \
                 (and at most 2), so that runs try different things"
            );
        }
        let model = self.model.resolve(file.model);
        let knowledge_select = self
            .knowledge_select
            .or(file.knowledge_select)
            .unwrap_or_default();
        if knowledge_select == select::KnowledgeSelect::Model && model.is_none() {
            anyhow::bail!(
                "--knowledge-select model needs a model: give the explorer one (--model-url and \
                 --model, or [explorer.model]), or use --knowledge-select search"
            );
        }
        Ok(ExplorerConfig {
            model,
            knowledge_select,
            knowledge_db: self
                .knowledge_db
                .clone()
                .or(file.knowledge_db)
                .unwrap_or_else(store::default_path),
            explore_temperature: temperature,
            settings: ExploreSettings {
                critic_every: self.critic_every.or(file.critic_every).unwrap_or(3),
                critic_frames: file.critic_frames.unwrap_or(3),
                max_reasks: file.max_reasks.unwrap_or(2),
            },
        })
    }

    fn run(
        config: ExplorerConfig,
        bus: Bus,
        shutdown: Shutdown,
    ) -> impl Future<Output = anyhow::Result<()>> {
        run(config, bus, shutdown)
    }
}

/// Serves knowledge queries and exploration requests until `shutdown`.
pub async fn run(config: ExplorerConfig, bus: Bus, shutdown: Shutdown) -> anyhow::Result<()> {
    let path = config.knowledge_db.clone();
    let store = tokio::task::spawn_blocking(move || KnowledgeStore::open(&path)).await??;
    let store = Arc::new(Mutex::new(store));
    let models = open_models(&config)?;

    let knowledge_bus = bus.as_role(Role::Knowledge);
    let _knowledge_alive = knowledge_bus.declare_alive().await?;
    let query_key = bus.keys().knowledge_query();
    let knowledge_service = {
        let store = store.clone();
        let selector = match config.knowledge_select {
            select::KnowledgeSelect::Model => models.clone(),
            select::KnowledgeSelect::Search => None,
        };
        knowledge_bus
            .serve(&query_key, move |request: Envelope<KnowledgeQuery>| {
                let (store, selector) = (store.clone(), selector.clone());
                async move { answer(store, selector, request.body).await }
            })
            .await?
    };

    let explore_key = bus.keys().service(Role::Explorer, &bus.sender().instance);
    let exploring = Arc::new(Mutex::new(Exploring::default()));
    let explore_service = {
        let (bus2, store, settings) = (bus.clone(), store.clone(), config.settings.clone());
        bus.serve(&explore_key, move |request: Envelope<ExploreRequest>| {
            let (bus, store, settings) = (bus2.clone(), store.clone(), settings.clone());
            let (models, exploring) = (models.clone(), exploring.clone());
            async move {
                let models = models.ok_or_else(|| {
                    let advice = mobileuse_model::HOW_TO_CONFIGURE.replace("ROLE", "explorer");
                    ServiceError::new(ErrorCode::Unavailable, advice)
                })?;
                let request = request.body;
                if request.app.trim().is_empty() {
                    return Err(ServiceError::new(
                        ErrorCode::BadRequest,
                        "no app to explore",
                    ));
                }
                let turn = exploring.lock().expect("exploring").turn(&request.run_id);
                match turn {
                    Turn::Run(report) => {
                        let outcome =
                            explore::explore(&bus, &models, &store, &settings, request).await;
                        report.send_replace(Some(outcome.clone()));
                        outcome
                    }
                    Turn::Repeat(mut report) => {
                        info!(
                            run_id = %request.run_id,
                            "the same exploration asked again (its caller's link dropped?): \
                             answering with its report"
                        );
                        let outcome = report.wait_for(Option::is_some).await.map_err(|_| {
                            ServiceError::new(
                                ErrorCode::Internal,
                                "the exploration ended without a report; ask again",
                            )
                        })?;
                        outcome.clone().expect("waited for a report")
                    }
                    Turn::Busy => Err(ServiceError::new(
                        ErrorCode::Unavailable,
                        "this explorer is already exploring; wait for it or start another instance",
                    )),
                }
            }
        })
        .await?
    };
    info!(
        %query_key,
        %explore_key,
        knowledge_db = %config.knowledge_db.display(),
        "explorer serving"
    );
    shutdown.wait().await;
    drop(explore_service);
    drop(knowledge_service);
    Ok(())
}

/// What one exploration request ends with.
type Outcome = Result<ExploreReport, ServiceError>;

/// The exploration an instance runs (one at a time: two would fight over the phone), with
/// its report once it has one. A request repeated with the same run id (its caller's link to
/// the router dropped and `Bus::query` asked again) is answered with that report, neither
/// refused nor explored twice.
#[derive(Default)]
struct Exploring {
    current: Option<(TaskId, tokio::sync::watch::Receiver<Option<Outcome>>)>,
}

/// What a request for an exploration does.
enum Turn {
    /// Explore, and send the report here.
    Run(tokio::sync::watch::Sender<Option<Outcome>>),
    /// Wait for the report of the same exploration, asked before.
    Repeat(tokio::sync::watch::Receiver<Option<Outcome>>),
    /// Another exploration is running.
    Busy,
}

impl Exploring {
    fn turn(&mut self, run_id: &TaskId) -> Turn {
        match &self.current {
            Some((id, report)) if id == run_id => Turn::Repeat(report.clone()),
            Some((_, report)) if report.borrow().is_none() => Turn::Busy,
            _ => {
                let (send, report) = tokio::sync::watch::channel(None);
                self.current = Some((run_id.clone(), report));
                Turn::Run(send)
            }
        }
    }
}

/// The exploring agent (at the exploration temperature) and the reviewer; `None` with a
/// warning when no model is configured (knowledge is still served).
fn open_models(config: &ExplorerConfig) -> anyhow::Result<Option<Arc<Models>>> {
    let Some(model) = &config.model else {
        warn!(
            "{}; knowledge is served, exploration is refused",
            mobileuse_model::HOW_TO_CONFIGURE.replace("ROLE", "explorer")
        );
        return Ok(None);
    };
    let mut explorer = model.clone();
    explorer.temperature = config.explore_temperature;
    Ok(Some(Arc::new(Models {
        explorer: ModelClient::new(explorer)?,
        reviewer: ModelClient::new(model.clone())?,
    })))
}

/// `knowledge/query`: the store's ranking, and with a `selector` (`--knowledge-select
/// model`) the model's pick among the store's best candidates.
async fn answer(
    store: Arc<Mutex<KnowledgeStore>>,
    selector: Option<Arc<Models>>,
    query: KnowledgeQuery,
) -> Result<KnowledgeReply, ServiceError> {
    let limit = query.limit.clamp(1, 100) as usize;
    let candidates = if selector.is_some() {
        limit.max(select::CANDIDATES)
    } else {
        limit
    };
    let instruction = query.instruction.clone();
    let items = tokio::task::spawn_blocking(move || {
        let store = store
            .lock()
            .map_err(|_| ServiceError::new(ErrorCode::Internal, "knowledge store lock poisoned"))?;
        store
            .search(&query.instruction, query.app.as_deref(), candidates)
            .map_err(|e| ServiceError::new(ErrorCode::Internal, e.to_string()))
    })
    .await
    .map_err(|e| ServiceError::new(ErrorCode::Internal, e.to_string()))??;
    let items = match selector {
        Some(models) => select::pick(&models.reviewer, &instruction, items, limit).await,
        None => items,
    };
    Ok(KnowledgeReply { items })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(run: &str) -> Outcome {
        Ok(ExploreReport {
            run_id: TaskId::new(run).unwrap(),
            steps: 3,
            learned: Vec::new(),
            stopped_because: "the step budget".into(),
        })
    }

    #[test]
    fn a_repeated_run_id_waits_for_its_report_and_another_waits_its_turn() {
        let mut exploring = Exploring::default();
        let a = TaskId::new("a").unwrap();
        let b = TaskId::new("b").unwrap();
        let Turn::Run(send) = exploring.turn(&a) else {
            panic!("the first exploration runs");
        };
        assert!(matches!(exploring.turn(&b), Turn::Busy), "one at a time");
        let Turn::Repeat(repeat) = exploring.turn(&a) else {
            panic!("the same run id asked again waits for it");
        };
        send.send_replace(Some(report("a")));
        assert_eq!(*repeat.borrow(), Some(report("a")));
        // Finished: a late repeat still gets the report; another run id runs now.
        let Turn::Repeat(late) = exploring.turn(&a) else {
            panic!("a repeat after the end gets the report");
        };
        assert_eq!(*late.borrow(), Some(report("a")));
        assert!(matches!(exploring.turn(&b), Turn::Run(_)));
        assert!(matches!(exploring.turn(&a), Turn::Busy), "b runs now");
    }
}
