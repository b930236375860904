//! What the benches in `tests/benches/` share: one stack of real release processes on one
//! router (the [`Rig`]), what the bench hears about each task on the bus ([`Heard`]), the
//! tasks submitted and waited for, and the numbers of their tables.
//!
//! The stack: one Zenoh router (`mobileuse router`), one device bridge serving every phone
//! (`--adb-connect` for each), one operator, the three reflectors, the progressor and the
//! recorder, N `simphone` processes behind one private adb server, and
//! `mobileuse-scripted-model` answering every call after a fixed delay, each task from its
//! own copy of the script (per-task cursors). Every process is the binary next to the bench
//! executable's `deps/` folder ([`crate::bin_dir`]), so `cargo build --release --workspace
//! --bins` comes first.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mobileuse_protocol::{
    Bus, InstanceId, ModelCallRecord, ReflectionLevel, ReflectionOutcome, ReflectionRecord, Role,
    StepOutcomeRecord, TaskAccepted, TaskEvent, TaskEventKind, TaskId, TaskOptions, TaskOutcome,
    TaskRequest, WorkerPool,
};
use mobileuse_test_support::{Cursors, Exhausted, RecordedRequest, Script, ScriptEntry};

use crate::groceries::note_steps;
use crate::{client_config, free_port, within, AdbServer, Proc, TempDir};

/// The model name the stack is given (`auto` reads the Qwen2.5-VL family from it).
pub const MODEL: &str = "qwen2.5-vl-scripted";

/// A comma-separated list of numbers from the environment variable `name`, else `default`.
pub fn env_list(name: &str, default: &str) -> Vec<usize> {
    std::env::var(name)
        .unwrap_or_else(|_| default.to_owned())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect()
}

/// A number from the environment variable `name`, else `default`.
pub fn env_num(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The `p` quantile (0 to 1, nearest rank) of `values`; NaN when there are none.
pub fn pct(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// The mean of `values` (0 when there are none).
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

/// The machine's 1-minute load average.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_owned))
        .unwrap_or_default()
}

/// Which stack: how many phones, the operator's script, how many action reflectors with a
/// model each, and the models' delays. `theta` is the tasks' (the bench submits them).
#[derive(Clone, Copy)]
pub struct Setup {
    pub phones: usize,
    /// Action-reflector instances; 0: one, on the shared model.
    pub own_reflector_models: usize,
    pub short_task: bool,
    /// The log-probability of the action type in the operator's replies; `None`: the
    /// scripted model's default (-0.01, at most the default theta, so every step is
    /// reflected).
    pub operator_action_logprob: Option<f64>,
    pub theta: f64,
    pub model_ms: u64,
    pub reflector_ms: u64,
}

/// The operator's replies: the Groceries task, or its first 4 steps and `terminate`.
fn operator_script(setup: &Setup) -> Vec<ScriptEntry> {
    let steps = note_steps();
    let chosen: Vec<ScriptEntry> = if setup.short_task {
        let last = steps.last().cloned().into_iter();
        steps.iter().take(4).cloned().chain(last).collect()
    } else {
        steps
    };
    chosen
        .into_iter()
        .map(|e| {
            let e = e.latency(setup.model_ms);
            match setup.operator_action_logprob {
                Some(logprob) => e.with_action_logprob(logprob),
                None => e,
            }
        })
        .collect()
}

/// The script of the model every role shares: the operator's plan, and one verdict per
/// reflector and the progressor, repeated for as long as they ask; per-task cursors.
fn shared_script(setup: &Setup) -> Script {
    let reply = |text: &str| vec![ScriptEntry::reply(text).latency(setup.model_ms)];
    let mut script = Script::for_role("operator", operator_script(setup))
        .with_role("action_reflector", reply("Verdict: success\nError: none"))
        .with_role(
            "trajectory_reflector",
            reply("Verdict: on_track\nAdvice: none"),
        )
        .with_role(
            "global_reflector",
            reply("Verdict: done\nReason: it is done"),
        )
        .with_role(
            "progressor",
            reply("Progress: The agent is making the note."),
        );
    script.when_exhausted = Exhausted::RepeatLast;
    script.cursors = Cursors::PerTask;
    script
}

/// An action reflector's own model: one request at a time.
fn reflector_script(setup: &Setup) -> Script {
    let mut script = Script::for_role(
        "action_reflector",
        vec![ScriptEntry::reply("Verdict: success\nError: none").latency(setup.reflector_ms)],
    );
    script.when_exhausted = Exhausted::RepeatLast;
    script.max_concurrent = Some(1);
    script
}

/// The stack's log filter: `MOBILEUSE_BENCH_RUST_LOG` (e.g. `mobileuse_reflectors=debug` for
/// the action reflector's fetch/perceive/encode split), else warnings only. Every line is
/// printed to the bench's stderr with its process's name.
fn log_filter() -> String {
    std::env::var("MOBILEUSE_BENCH_RUST_LOG").unwrap_or_else(|_| "warn".to_owned())
}

/// A scripted model process and its base URL.
async fn start_model(dir: &Path, name: &str, script: &Script) -> (Proc, String) {
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, serde_json::to_vec(script).expect("script")).expect("script file");
    let mut model = Proc::spawn_with_env(
        "mobileuse-scripted-model",
        &[
            "--script",
            path.to_str().expect("utf-8"),
            "--listen",
            "127.0.0.1:0",
        ],
        &[("RUST_LOG", "warn")],
    );
    let line = model.wait_for_line("127.0.0.1:", 30).await;
    let addr = line.trim().to_owned();
    (model, format!("http://{addr}/v1"))
}

/// Every request the scripted model at `url` (a base URL ending in `/v1`) has received, in
/// order (`GET /scripted/requests`: the bodies as sent, images included); empty when it
/// does not answer.
pub async fn recorded_requests(url: &str) -> Vec<RecordedRequest> {
    let root = url.trim_end_matches("/v1");
    let Ok(response) = reqwest::get(format!("{root}/scripted/requests")).await else {
        return Vec::new();
    };
    response.json().await.unwrap_or_default()
}

/// A process of the stack, by the name shown in the tables.
pub struct Named {
    pub name: String,
    pub proc: Proc,
}

/// What the bench heard about one task, each message stamped when it arrived.
#[derive(Default)]
pub struct Heard {
    pub started: BTreeMap<u32, Instant>,
    pub finished: BTreeMap<u32, Instant>,
    pub outcomes: BTreeMap<u32, (Instant, StepOutcomeRecord)>,
    /// Model time per step, every role.
    pub model_ms: BTreeMap<u32, u64>,
    /// Who called a model in each step, a role per call.
    pub callers: BTreeMap<u32, Vec<Role>>,
    /// Action reflections that ran: step -> when the record arrived.
    pub reflected: BTreeMap<u32, Instant>,
    /// Every reflection that ran with a model call: its level and its `prepare_ms`.
    pub prepare_ms: Vec<(ReflectionLevel, u32)>,
    pub end: Option<(Instant, TaskOutcome)>,
}

/// One step of a task as the bench saw it: its wall time (step started to step finished,
/// as the events arrived) and the model time of every role's calls in it.
pub struct StepSample<'a> {
    pub step: u32,
    pub wall_ms: f64,
    pub model_ms: f64,
    /// How many model calls the step made, every role.
    pub model_calls: usize,
    /// The step's outcome record (its timings) and when it arrived.
    pub outcome: Option<&'a (Instant, StepOutcomeRecord)>,
    /// When the step's action reflection arrived, if one ran.
    pub reflected: Option<Instant>,
}

impl StepSample<'_> {
    /// The step's wall time minus its model time.
    pub fn outside_model_ms(&self) -> f64 {
        self.wall_ms - self.model_ms
    }
}

impl Heard {
    /// Every step that both started and finished, in order.
    pub fn steps(&self) -> Vec<StepSample<'_>> {
        self.started
            .iter()
            .filter_map(|(step, started)| {
                let finished = self.finished.get(step)?;
                Some(StepSample {
                    step: *step,
                    wall_ms: finished.duration_since(*started).as_secs_f64() * 1000.0,
                    model_ms: self.model_ms.get(step).copied().unwrap_or(0) as f64,
                    model_calls: self.callers.get(step).map_or(0, Vec::len),
                    outcome: self.outcomes.get(step),
                    reflected: self.reflected.get(step).copied(),
                })
            })
            .collect()
    }
}

/// What the bench heard, per task.
pub type Board = Arc<Mutex<BTreeMap<TaskId, Heard>>>;

/// Runs `f` on what was heard about `task`.
pub fn on<T>(board: &Board, task: &TaskId, f: impl FnOnce(&mut Heard) -> T) -> T {
    let mut board = board
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    f(board.entry(task.clone()).or_default())
}

/// Listens to every task's events, outcomes, reflections and model calls.
pub async fn listen(bus: &Bus, board: Board) -> tokio::task::JoinHandle<()> {
    let keys = bus.keys().recorded();
    let events = bus.subscribe::<TaskEvent>(&keys.events).await.expect("sub");
    let outcomes = bus
        .subscribe::<StepOutcomeRecord>(&keys.outcomes)
        .await
        .expect("sub");
    let reflections = bus
        .subscribe::<ReflectionRecord>(&keys.reflections)
        .await
        .expect("sub");
    let calls = bus
        .subscribe::<ModelCallRecord>(&keys.calls)
        .await
        .expect("sub");
    tokio::spawn(async move {
        loop {
            tokio::select! {
                Some((_, Ok(env))) = events.recv() => {
                    let now = Instant::now();
                    let e = env.body;
                    on(&board, &e.task_id, |h| match e.event {
                        TaskEventKind::StepStarted { step } => { h.started.insert(step, now); }
                        TaskEventKind::StepFinished { step } => { h.finished.insert(step, now); }
                        TaskEventKind::Finished { result } => h.end = Some((now, result.outcome)),
                        _ => {}
                    });
                }
                Some((_, Ok(env))) = outcomes.recv() => {
                    let now = Instant::now();
                    let o = env.body;
                    let task = o.task_id.clone();
                    on(&board, &task, |h| { h.outcomes.insert(o.step, (now, o)); });
                }
                Some((_, Ok(env))) = reflections.recv() => {
                    let now = Instant::now();
                    let r = env.body;
                    let ran = !matches!(r.outcome, ReflectionOutcome::Skipped { .. });
                    on(&board, &r.task_id, |h| {
                        if ran {
                            h.prepare_ms.push((r.level, r.prepare_ms));
                        }
                        if r.level == ReflectionLevel::Action && ran {
                            h.reflected.insert(r.step, now);
                        }
                    });
                }
                Some((_, Ok(env))) = calls.recv() => {
                    let c = env.body;
                    on(&board, &c.task_id, |h| {
                        *h.model_ms.entry(c.step).or_default() += u64::from(c.call.latency_ms);
                        h.callers.entry(c.step).or_default().push(c.role);
                    });
                }
                else => break,
            }
        }
    })
}

/// Submits every request to the operators at once; the tasks' ids, once each is accepted.
pub async fn submit(operators: &Arc<WorkerPool>, requests: Vec<TaskRequest>) -> Vec<TaskId> {
    let mut submits = tokio::task::JoinSet::new();
    for request in requests {
        let operators = operators.clone();
        submits.spawn(async move {
            operators
                .request::<TaskRequest, TaskAccepted>(request, Duration::from_secs(30))
                .await
                .expect("the operator takes the task")
                .reply
                .body
                .task_id
        });
    }
    submits.join_all().await
}

/// Waits (`seconds` at most, else panics) until every task in `tasks` has finished.
pub async fn wait_for_tasks(board: &Board, tasks: &[TaskId], seconds: u64) {
    within(seconds, "every task to finish", async {
        loop {
            let done = {
                let b = board
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                tasks
                    .iter()
                    .filter(|t| b.get(*t).is_some_and(|h| h.end.is_some()))
                    .count()
            };
            if done == tasks.len() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
}

/// The options of the benches' tasks: 20 steps at most, no knowledge store, this `theta`.
pub fn task_options(theta: f64) -> TaskOptions {
    TaskOptions {
        max_steps: 20,
        knowledge: false,
        theta,
        ..TaskOptions::default()
    }
}

/// The running stack (fields drop in order: the stack, the phones, then the adb server and
/// the folder).
pub struct Rig {
    pub bus: Bus,
    pub stack: Vec<Named>,
    pub phones: Vec<Proc>,
    pub adb: AdbServer,
    pub serials: Vec<String>,
    /// Base URL of the model every role shares.
    pub model: String,
    /// Base URLs of the action reflectors' own models.
    pub reflector_models: Vec<String>,
    /// Scripts, journal, bridge state and records; removed at the end.
    _dir: TempDir,
}

impl Rig {
    /// Starts the whole stack and waits until every role has joined the bus and the bridge
    /// serves every phone.
    pub async fn start(setup: &Setup) -> Rig {
        let dir = TempDir::new("bench-rig");
        let adb = AdbServer::start().await;
        let mut serials = Vec::new();
        let mut phones = Vec::new();
        for _ in 0..setup.phones {
            let serial = format!("127.0.0.1:{}", free_port());
            let mut phone =
                Proc::spawn_with_env("simphone", &["--listen", &serial], &[("RUST_LOG", "warn")]);
            phone.wait_for_line("listening", 30).await;
            serials.push(serial);
            phones.push(phone);
        }
        let mut stack = Vec::new();
        let (model, url) = start_model(dir.path(), "shared", &shared_script(setup)).await;
        stack.push(Named {
            name: "scripted model (shared)".into(),
            proc: model,
        });
        let mut reflector_models = Vec::new();
        for i in 0..setup.own_reflector_models {
            let name = format!("action-model-{}", i + 1);
            let (model, url) = start_model(dir.path(), &name, &reflector_script(setup)).await;
            stack.push(Named {
                name: format!("scripted model ({name})"),
                proc: model,
            });
            reflector_models.push(url);
        }
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let filter = log_filter();
        let quiet = [("RUST_LOG", filter.as_str())];
        stack.push(Named {
            name: "router".into(),
            proc: Proc::spawn_with_env(
                "mobileuse",
                &["router", "--router-listen", endpoint.as_str()],
                &quiet,
            ),
        });
        let bus = open_client(&endpoint).await;
        let bus_flags = |instance: &str| -> Vec<String> {
            [
                "--mode",
                "client",
                "--connect",
                endpoint.as_str(),
                "--instance",
                instance,
            ]
            .map(str::to_owned)
            .to_vec()
        };
        let model_flags = |url: &str| -> Vec<String> {
            ["--model-url", url, "--model", MODEL]
                .map(str::to_owned)
                .to_vec()
        };
        let state = dir.path().join("bridge-state");
        let mut bridge = bus_flags("device-bridge-1");
        bridge.extend([
            "--adb-server".into(),
            adb.address(),
            "--adb-connect".into(),
            serials.join(","),
            "--state-dir".into(),
            state.display().to_string(),
        ]);
        let journal = dir.path().join("journal");
        let runs = dir.path().join("runs");
        let mut operator = bus_flags("operator-1");
        operator.extend(model_flags(&url));
        operator.extend(["--journal-dir".into(), journal.display().to_string()]);
        let mut children: Vec<(String, &str, Vec<String>)> = vec![
            ("device-bridge".into(), "mobileuse-device-bridge", bridge),
            ("operator".into(), "mobileuse-operator", operator),
        ];
        let action_urls: Vec<String> = if reflector_models.is_empty() {
            vec![url.clone()]
        } else {
            reflector_models.clone()
        };
        for (i, model_url) in action_urls.iter().enumerate() {
            let name = format!("action-reflector-{}", i + 1);
            let mut args = vec!["--role".to_owned(), "action".to_owned()];
            args.extend(bus_flags(&name));
            args.extend(model_flags(model_url));
            children.push((name, "mobileuse-reflector", args));
        }
        for role in ["trajectory", "global"] {
            let name = format!("{role}-reflector-1");
            let mut args = vec!["--role".to_owned(), role.to_owned()];
            args.extend(bus_flags(&name));
            args.extend(model_flags(&url));
            children.push((name, "mobileuse-reflector", args));
        }
        let mut progressor = bus_flags("progressor-1");
        progressor.extend(model_flags(&url));
        children.push(("progressor-1".into(), "mobileuse-progressor", progressor));
        let mut recorder = bus_flags("recorder-1");
        recorder.extend(["--runs-dir".into(), runs.display().to_string()]);
        children.push(("recorder-1".into(), "mobileuse-recorder", recorder));
        for (name, binary, args) in children {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            stack.push(Named {
                name,
                proc: Proc::spawn_with_env(binary, &args, &quiet),
            });
        }
        for role in [
            Role::Operator,
            Role::ActionReflector,
            Role::TrajectoryReflector,
            Role::GlobalReflector,
            Role::Progressor,
        ] {
            let pool = WorkerPool::new(&bus, role).await.expect("pool");
            let want = if role == Role::ActionReflector {
                action_urls.len()
            } else {
                1
            };
            assert!(
                pool.wait_for(want, Duration::from_secs(60)).await,
                "{role} did not join the bus"
            );
        }
        for serial in &serials {
            crate::wait_for_device(&bus, serial).await;
        }
        Rig {
            _dir: dir,
            adb,
            serials,
            phones,
            stack,
            model: url,
            reflector_models,
            bus,
        }
    }

    /// Every process to measure: the stack's, the phones (as one line), the adb server.
    pub fn pids(&self) -> Vec<(String, Vec<u32>)> {
        let mut out: Vec<(String, Vec<u32>)> = self
            .stack
            .iter()
            .map(|n| (n.name.clone(), vec![n.proc.pid()]))
            .collect();
        out.push((
            format!("simphone x{}", self.phones.len()),
            self.phones.iter().map(Proc::pid).collect(),
        ));
        if let Some(pid) = adb_server_pid(self.adb.port) {
            out.push(("adb server".into(), vec![pid]));
        }
        out
    }
}

/// The adb server listening on `port` (it forks away from the `adb start-server` we ran).
fn adb_server_pid(port: u16) -> Option<u32> {
    let port = port.to_string();
    std::fs::read_dir("/proc")
        .ok()?
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .find(|pid| {
            let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
            // `adb -L tcp:PORT fork-server server ...`
            args.iter().any(|a| *a == b"fork-server")
                && args
                    .iter()
                    .any(|a| a.ends_with(format!(":{port}").as_bytes()) || *a == port.as_bytes())
        })
}

/// A client session of the router at `endpoint`, retried until the router answers (30 s).
async fn open_client(endpoint: &str) -> Bus {
    within(30, "the router", async {
        loop {
            let instance = InstanceId::new("bench").expect("instance");
            match Bus::open(&client_config(endpoint), Role::Cli, instance).await {
                Ok(bus) => return bus,
                Err(_) => tokio::time::sleep(Duration::from_millis(200)).await,
            }
        }
    })
    .await
}
