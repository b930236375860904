//! `mobileuse demo`: the whole agent at work on this machine, with no phone, no GPU and no
//! flags. It starts the simulated phone behind an adb server of its own, the stack (every
//! role, as `mobileuse up` does), and a model that plays a built-in plan for the Groceries
//! note (the scripted model server, `mobileuse-scripted-model`, speaking the OpenAI wire
//! format with log-probabilities) on free ports it prints; runs the task as `mobileuse run`
//! does, steps, reflections and progress printed as they come; prints the notes the phone
//! holds afterwards (its `simctl state`); and stops everything it started.
//!
//! Its journals, bridge state and knowledge store live in a folder of its own, removed at
//! the end, so a second run is the same as the first and nothing of the user's is touched.
//! The knowledge store is seeded with one Notes tip, which the explorer's retrieval hands
//! to the operator.

use std::collections::HashSet;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{ExitCode, Stdio};
use std::time::Duration;

use anyhow::{bail, Context};
use mobileuse_protocol::TaskOptions;
use mobileuse_recorder::record::Record;
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::{process, Common};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

use crate::run::{pick_device, submit_and_follow, RunArgs};
use crate::sim::{stop_child, SimPorts, SimStack};

/// The built-in plan: every role's replies for the Groceries note on the simulated phone.
const PLAN: &str = include_str!("../../deploy/examples/groceries-script.json");
const INSTRUCTION: &str = "Create a note titled Groceries with milk and eggs";
/// The model name the plan is served under.
const PLAN_MODEL: &str = "mobileuse-demo-plan";
/// What the explorer's store holds for the demo.
const KNOWLEDGE: &str = r#"{"Notes": "The + button at the bottom right makes a new note; its title starts as 'Untitled', so clear it before typing the title."}"#;

#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    #[command(flatten)]
    pub ports: SimPorts,
}

pub async fn run(common: &Common, args: DemoArgs, shutdown: Shutdown) -> anyhow::Result<ExitCode> {
    let dir = DemoDir::create()?;
    dir.seed_knowledge()?;
    let script = dir.0.join("plan.json");
    std::fs::write(&script, PLAN).with_context(|| format!("cannot write {}", script.display()))?;
    let script_args = ["--script".into(), script.into_os_string()];
    let model = ModelProcess::start("mobileuse-scripted-model", &script_args).await?;
    let env = dir.child_env(&model.base_url);
    let sim = match SimStack::start(common, &args.ports, env, &shutdown).await {
        Ok(Some(sim)) => sim,
        Ok(None) => {
            model.stop().await;
            return Ok(crate::interrupted());
        }
        Err(e) => {
            model.stop().await;
            return Err(e);
        }
    };
    println!(
        "simulated phone  {} (adb server {})",
        sim.serial,
        sim.adb.address()
    );
    println!(
        "router           {} (watch: mobileuse --connect {} monitor)",
        sim.stack.connect, sim.stack.connect
    );
    println!(
        "model            {} (the built-in Groceries plan)",
        model.base_url
    );
    let result = play(common, &sim, &shutdown).await;
    sim.stop().await;
    model.stop().await;
    drop(dir);
    if result.is_ok() && !shutdown.is_triggered() {
        println!("demo over: the phone, its adb server, the stack and the model are stopped");
    }
    result
}

/// Runs the task on the simulated phone and prints the notes it holds afterwards.
async fn play(common: &Common, sim: &SimStack, shutdown: &Shutdown) -> anyhow::Result<ExitCode> {
    let bus = sim.client(common).await?;
    let device = pick_device(&bus, Some(&sim.serial)).await?;
    let defaults = TaskOptions::default();
    let args = RunArgs {
        instruction: INSTRUCTION.to_owned(),
        device: None,
        max_steps: 20,
        theta: defaults.theta,
        action_reflector: true,
        trajectory_reflector: true,
        global_reflector: true,
        progressor: true,
        knowledge: true,
        timeout_s: 300,
        json: false,
        sim: false,
        ports: SimPorts::default(),
    };
    println!("task             {INSTRUCTION}");
    let runs = runs_dir(common)?;
    let before = record_names(&runs);
    let code = submit_and_follow(&bus, &args, device, shutdown).await;
    bus.close().await;
    let code = code?;
    if shutdown.is_triggered() {
        return Ok(code);
    }
    let state = sim.phone_state().await?;
    println!("notes on the phone (simctl state): {}", state["notes"]);
    match write_report(&runs, &before).await {
        Ok(path) => println!(
            "report           {} (mobileuse runs list shows the record)",
            path.display()
        ),
        Err(e) => println!("report           not written: {e:#}"),
    }
    Ok(code)
}

/// Where the stack's recorder writes (`MOBILEUSE_RUNS_DIR`, else the config file's
/// `[recorder] runs_dir`, else the default).
fn runs_dir(common: &Common) -> anyhow::Result<PathBuf> {
    let flag = std::env::var_os("MOBILEUSE_RUNS_DIR").map(PathBuf::from);
    mobileuse_recorder::runs_dir(flag, common)
}

fn record_names(runs: &Path) -> HashSet<String> {
    Record::list(runs)
        .map(|records| records.into_iter().map(|r| r.name).collect())
        .unwrap_or_default()
}

/// The report of the record this demo's task left (the one record that is new), written
/// next to it once the recorder has its result.
async fn write_report(runs: &Path, before: &HashSet<String>) -> anyhow::Result<PathBuf> {
    crate::report::write_when_finished(runs, |r| !before.contains(&r.name)).await
}

/// The demo's own folder (journals, bridge state, knowledge store, the plan), removed when
/// dropped; `mobileuse eval` gives each phone one too.
pub(crate) struct DemoDir(pub PathBuf);

impl DemoDir {
    pub(crate) fn create() -> anyhow::Result<DemoDir> {
        let path = std::env::temp_dir().join(format!(
            "mobileuse-run-{}-{}",
            std::process::id(),
            uuid::Uuid::new_v4().simple()
        ));
        std::fs::create_dir_all(&path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        Ok(DemoDir(path))
    }

    fn knowledge_db(&self) -> PathBuf {
        self.0.join("knowledge.sqlite")
    }

    fn seed_knowledge(&self) -> anyhow::Result<()> {
        let mut store = mobileuse_explorer::store::KnowledgeStore::open(&self.knowledge_db())?;
        store.import_json(KNOWLEDGE, "demo")?;
        Ok(())
    }

    /// What every child of the demo's stack is given: the plan's model and folders of the
    /// demo's own (over whatever the user's environment says).
    fn child_env(&self, model_url: &str) -> Vec<(&'static str, OsString)> {
        let mut env = vec![
            ("MOBILEUSE_MODEL_URL", OsString::from(model_url)),
            ("MOBILEUSE_MODEL", PLAN_MODEL.into()),
            ("MOBILEUSE_MODEL_FAMILY", "qwen2.5-vl".into()),
        ];
        env.extend(self.folders_env());
        env
    }

    /// The folders of the stack's children (journals, bridge state, knowledge store) in this
    /// one, and quiet children unless `RUST_LOG` says otherwise.
    pub(crate) fn folders_env(&self) -> Vec<(&'static str, OsString)> {
        let mut env = vec![
            ("MOBILEUSE_JOURNAL_DIR", self.0.join("journal").into()),
            ("MOBILEUSE_BRIDGE_STATE_DIR", self.0.join("bridge").into()),
            ("MOBILEUSE_KNOWLEDGE_DB", self.knowledge_db().into()),
        ];
        if std::env::var_os("RUST_LOG").is_none() {
            // The steps are the show; the children say only what went wrong.
            env.push(("RUST_LOG", "warn".into()));
        }
        env
    }
}

impl Drop for DemoDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A model server from the test support (the scripted model playing [`PLAN`], or
/// `mobileuse eval`'s plan player) as a child process that prints its address first.
pub(crate) struct ModelProcess {
    child: Child,
    pub(crate) base_url: String,
}

impl ModelProcess {
    pub(crate) async fn start(binary: &str, args: &[OsString]) -> anyhow::Result<ModelProcess> {
        let binary = crate::up::sibling_dir()?.join(binary);
        let mut command = Command::new(&binary);
        command
            .args(args)
            .args(["--listen", "127.0.0.1:0"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .kill_on_drop(true);
        if std::env::var_os("RUST_LOG").is_none() {
            command.env("RUST_LOG", "warn");
        }
        let mut child = process::spawn_tied(command).await.with_context(|| {
            format!(
                "cannot start {}; build the workspace first (`cargo build --workspace`)",
                binary.display()
            )
        })?;
        let stdout = child.stdout.take().context("the model server's output")?;
        let mut lines = BufReader::new(stdout).lines();
        let first = tokio::time::timeout(Duration::from_secs(10), lines.next_line()).await;
        let Ok(Ok(Some(addr))) = first else {
            let _ = child.kill().await;
            bail!(
                "{} did not start (its log lines above say why)",
                binary.display()
            );
        };
        Ok(ModelProcess {
            child,
            base_url: format!("http://{}/v1", addr.trim()),
        })
    }

    pub(crate) async fn stop(mut self) {
        stop_child(&mut self.child, Duration::from_secs(3)).await;
    }
}
