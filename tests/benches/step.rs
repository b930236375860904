//! The whole-step bench (issue 18, item 5): where a step's time goes outside the model, what
//! an action reflection costs before its model request leaves, and the bytes of each image,
//! on one simulated phone, with animations off and on, next to the fixed-sleep baseline.
//!
//! Every process is a real release binary, started by [`mobileuse_e2e::bench::Rig`] (router,
//! one bridge, operator, the three reflectors, progressor, recorder, one `simphone` behind a
//! private adb server, `mobileuse-scripted-model` answering every call after a fixed
//! delay). For each animation mode (`simctl animations off`, then `simctl animations on
//! --transition-ms T`), on the phone reset before each task:
//!
//! 1. The Groceries task (9 steps) at the default theta, `MOBILEUSE_BENCH_REPEATS` times;
//!    the operator's replies are confident (action-type log-probability -0.0001 > theta), so
//!    no action reflection runs; the progressor (and a trajectory reflection when a trigger
//!    fires) does. **Outside the model per step** is, as in the scale bench, the step's wall time (its
//!    `StepStarted` to its `StepFinished` event, stamped as they arrive here) minus the
//!    latency of every model call of that step (`ModelCallRecord`s, every role). Its split
//!    comes from the step's `StepOutcomeRecord.timings`: capture = `settle_ms -
//!    settle_wait_ms` (the bridge capturing and comparing screens), settle wait =
//!    `settle_wait_ms` (the bridge's pauses between captures), execute = `execute_ms`, act bus
//!    = `act_ms - execute_ms - settle_ms` (the action's round trip minus the bridge's own
//!    time), image = `image_ms` (getting the screenshot in the model's encoding from the
//!    bridge, which encodes it), journal = `journal_ms`, and the rest (prompt, publishing,
//!    the reflectors' and the progressor's work outside their model calls, scheduling).
//! 2. The same task at theta 0 (every step reflected): per reflection that called its model,
//!    `ReflectionRecord.prepare_ms` (its request's arrival at the reflector until the model
//!    request left: fetching frames, Perception, drawing, encoding).
//! 3. The fixed-sleep baseline of the authors' toolkit, per step of the same task on the same
//!    phone through the same adb server: the step's `adb shell input ...` (`input tap X Y`
//!    for a click; `input text`, `input keyevent` and `monkey` for the others), a 2 s sleep,
//!    `adb exec-out screencap -p`. Each is an `adb` process, as the toolkit runs them.
//!
//! Bytes per image: `StepTimings.image_bytes` (the operator's screenshot as the model was
//! sent it), and every image in the requests the scripted model received
//! (`GET /scripted/requests`, base64 data URLs, decoded), per role. KB = 1000 bytes.
//!
//! Run (release): `cargo build --release --workspace --bins && cargo bench -p mobileuse-e2e
//! --bench step`. `MOBILEUSE_BENCH_MODEL_MS` (default `200`: every model call's latency),
//! `MOBILEUSE_BENCH_TRANSITION_MS` (`300`), `MOBILEUSE_BENCH_REPEATS` (`3`: tasks per mode
//! and theta) and `MOBILEUSE_BENCH_BASELINE_RUNS` (`1`: baseline tasks per mode) change it;
//! `MOBILEUSE_BENCH_RUST_LOG` sets the stack's log filter (default `warn`; e.g.
//! `warn,mobileuse_reflectors=debug` prints each action reflection's fetch, Perception and
//! encoding times), at some cost to the figures.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use base64::Engine as _;
use mobileuse_e2e::bench::{
    env_num, listen, load_average, mean, pct, recorded_requests, submit, task_options,
    wait_for_tasks, Board, Rig, Setup,
};
use mobileuse_e2e::groceries::{groceries_notes, note_actions, INSTRUCTION};
use mobileuse_protocol::{
    Action, DeviceSerial, Role, TaskId, TaskOptions, TaskOutcome, TaskRequest, WorkerPool,
};
use mobileuse_test_support::RecordedRequest;

/// The fixed sleep of the baseline after every action.
const BASELINE_SLEEP: Duration = Duration::from_secs(2);
/// The log-probability of the action type in the operator's replies: above the default
/// theta (-0.001), so at the default theta no step is reflected, as with a confident model.
const CONFIDENT: f64 = -0.0001;
/// The longest one task may take.
const TASK_SECONDS: u64 = 180;

/// The bench's knobs, from the environment.
#[derive(Clone, Copy)]
struct Knobs {
    model_ms: u64,
    transition_ms: u64,
    repeats: usize,
    baseline_runs: usize,
}

/// One step's time outside the model and its split, in milliseconds.
#[derive(Default, Clone)]
struct Split {
    step: u32,
    action: String,
    wall: f64,
    model: f64,
    model_calls: f64,
    outside: f64,
    capture: f64,
    settle_wait: f64,
    execute: f64,
    act_bus: f64,
    image: f64,
    journal: f64,
    rest: f64,
    image_bytes: f64,
}

/// One baseline step: its command, the sleep, the screenshot, in milliseconds; the PNG's size.
struct BaselineStep {
    input_ms: f64,
    screencap_ms: f64,
    total_ms: f64,
    png_bytes: f64,
}

/// One image the scripted model received: the role that sent it, its bytes and size.
struct SentImage {
    role: String,
    bytes: f64,
    size: Option<(u32, u32)>,
}

/// Everything measured with one animation setting.
struct Mode {
    /// `None`: animations off; else the transition time.
    transition_ms: Option<u64>,
    /// Default-theta tasks: every step.
    steps: Vec<Split>,
    /// Theta-0 tasks: every step.
    reflected_steps: Vec<Split>,
    /// Per reflection level, `prepare_ms` of every reflection that called its model.
    prepare_ms: BTreeMap<&'static str, Vec<f64>>,
    /// Tasks per theta.
    runs: usize,
    tasks_ok: usize,
    tasks: usize,
    baseline: Vec<BaselineStep>,
    baseline_notes_ok: usize,
    images: Vec<SentImage>,
}

impl Mode {
    fn label(&self) -> String {
        match self.transition_ms {
            None => "animations off".into(),
            Some(t) => format!("animations on ({t} ms)"),
        }
    }
}

/// `simctl` through the bench's adb server; its output.
async fn simctl(rig: &Rig, args: &str) -> String {
    rig.adb
        .shell(&rig.serials[0], &format!("simctl {args}"))
        .await
}

/// Back to the phone's first state (animations survive it), and a pause for a transition
/// the reset may have started to end.
async fn reset(rig: &Rig, knobs: Knobs) {
    simctl(rig, "reset").await;
    tokio::time::sleep(Duration::from_millis(knobs.transition_ms * 2 + 200)).await;
}

/// Whether the phone holds exactly one Groceries note with the items.
async fn note_made(rig: &Rig) -> bool {
    let text = simctl(rig, "state").await;
    let state: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    if state.is_null() {
        return false;
    }
    let notes = groceries_notes(&state);
    notes.len() == 1 && notes[0]["body"] == "milk and eggs"
}

/// Runs the Groceries task `knobs.repeats` times, one after the other on the reset phone;
/// the tasks' ids and how many made the note.
async fn run_tasks(
    rig: &Rig,
    operators: &Arc<WorkerPool>,
    board: &Board,
    knobs: Knobs,
    theta: f64,
) -> (Vec<TaskId>, usize) {
    static RUNS: AtomicUsize = AtomicUsize::new(1);
    let mut tasks = Vec::new();
    let mut ok = 0;
    for _ in 0..knobs.repeats {
        reset(rig, knobs).await;
        // The scripted model keeps a cursor per instruction: each run's is its own.
        let run = RUNS.fetch_add(1, Ordering::Relaxed);
        let request = TaskRequest {
            task_id: TaskId::random(),
            instruction: format!("{INSTRUCTION} (run {run})"),
            device: DeviceSerial::new(rig.serials[0].clone()).expect("serial"),
            options: task_options(theta),
        };
        let task = submit(operators, vec![request]).await;
        wait_for_tasks(board, &task, TASK_SECONDS).await;
        // Let the step's last records arrive.
        tokio::time::sleep(Duration::from_millis(300)).await;
        let success = board
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .get(&task[0])
            .and_then(|h| h.end)
            .is_some_and(|(_, outcome)| outcome == TaskOutcome::Success);
        if success && note_made(rig).await {
            ok += 1;
        } else {
            eprintln!("step bench: a task did not make the note (theta {theta})");
        }
        tasks.extend(task);
    }
    (tasks, ok)
}

/// Every step of `tasks`, split.
fn splits(board: &Board, tasks: &[TaskId]) -> Vec<Split> {
    let board = board
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut out = Vec::new();
    for heard in tasks.iter().filter_map(|t| board.get(t)) {
        for sample in heard.steps() {
            let mut split = Split {
                step: sample.step,
                wall: sample.wall_ms,
                model: sample.model_ms,
                model_calls: sample.model_calls as f64,
                outside: sample.outside_model_ms(),
                ..Split::default()
            };
            let mut accounted = 0.0;
            if let Some((_, o)) = sample.outcome {
                let t = &o.timings;
                let [act, execute, settle, wait, image, journal] = [
                    t.act_ms,
                    t.execute_ms,
                    t.settle_ms,
                    t.settle_wait_ms,
                    t.image_ms,
                    t.journal_ms,
                ]
                .map(f64::from);
                split.action = serde_json::from_str::<serde_json::Value>(&o.model_action)
                    .ok()
                    .and_then(|v| v["action"].as_str().map(str::to_owned))
                    .unwrap_or_default();
                split.capture = settle - wait;
                split.settle_wait = wait;
                split.execute = execute;
                split.act_bus = act - execute - settle;
                split.image = image;
                split.journal = journal;
                split.image_bytes = f64::from(t.image_bytes);
                accounted = act + image + journal;
            }
            split.rest = split.outside - accounted;
            out.push(split);
        }
    }
    out
}

/// Per reflection level, the `prepare_ms` of every reflection of `tasks` that called its
/// model.
fn prepares(board: &Board, tasks: &[TaskId]) -> BTreeMap<&'static str, Vec<f64>> {
    let board = board
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut out: BTreeMap<&'static str, Vec<f64>> = BTreeMap::new();
    for heard in tasks.iter().filter_map(|t| board.get(t)) {
        for (level, ms) in &heard.prepare_ms {
            out.entry(level.as_str()).or_default().push(f64::from(*ms));
        }
    }
    out
}

/// The `adb shell` command the authors' toolkit would send for `action` (`None` for the
/// operator's own actions, which never reach the phone).
fn toolkit_command(action: &Action) -> Option<String> {
    match action {
        Action::Click { coordinate: p } => Some(format!("input tap {} {}", p.x, p.y)),
        Action::Type { text } => Some(format!("input text {}", text.replace(' ', "%s"))),
        // KEYCODE_MOVE_END, then KEYCODE_DEL for "Untitled" and a few more.
        Action::ClearText => Some(format!("input keyevent 123{}", " 67".repeat(12))),
        Action::Open { .. } => {
            Some("monkey -p com.simphone.notes -c android.intent.category.LAUNCHER 1".into())
        }
        _ => None,
    }
}

/// The Groceries task the toolkit's way, `knobs.baseline_runs` times: per step its command,
/// 2 s of sleep, `screencap -p`; and how many runs made the note.
async fn run_baseline(rig: &Rig, knobs: Knobs) -> (Vec<BaselineStep>, usize) {
    let serial = rig.serials[0].as_str();
    let mut steps = Vec::new();
    let mut ok = 0;
    for _ in 0..knobs.baseline_runs {
        reset(rig, knobs).await;
        for command in note_actions()
            .iter()
            .filter_map(|(_, _, action)| toolkit_command(action))
        {
            let began = Instant::now();
            rig.adb.shell(serial, &command).await;
            let input_ms = ms_since(began);
            tokio::time::sleep(BASELINE_SLEEP).await;
            let shot = Instant::now();
            let png = rig.adb.exec_out(serial, &["screencap", "-p"]).await;
            assert!(png.starts_with(b"\x89PNG"), "screencap -p gave no PNG");
            steps.push(BaselineStep {
                input_ms,
                screencap_ms: ms_since(shot),
                total_ms: ms_since(began),
                png_bytes: png.len() as f64,
            });
        }
        if note_made(rig).await {
            ok += 1;
        } else {
            eprintln!("step bench: the baseline did not make the note");
        }
    }
    (steps, ok)
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}

/// Every image in `requests`: its role, decoded bytes and pixel size.
fn sent_images(requests: &[RecordedRequest]) -> Vec<SentImage> {
    let engine = base64::engine::general_purpose::STANDARD;
    requests
        .iter()
        .flat_map(|r| {
            r.image_urls()
                .into_iter()
                .map(move |url| (r.role.clone(), url))
        })
        .filter_map(|(role, url)| {
            let data = engine.decode(url.split_once(";base64,")?.1).ok()?;
            let size = image::ImageReader::new(std::io::Cursor::new(&data))
                .with_guessed_format()
                .ok()
                .and_then(|reader| reader.into_dimensions().ok());
            Some(SentImage {
                role,
                bytes: data.len() as f64,
                size,
            })
        })
        .collect()
}

/// How many requests the scripted model at `url` has received.
async fn request_count(url: &str) -> usize {
    recorded_requests(url).await.len()
}

/// One animation mode: the tasks at the default theta and at 0, then the baseline.
async fn run_mode(
    rig: &Rig,
    operators: &Arc<WorkerPool>,
    board: &Board,
    knobs: Knobs,
    transition_ms: Option<u64>,
) -> Mode {
    let switch = match transition_ms {
        None => "animations off".to_owned(),
        Some(t) => format!("animations on --transition-ms {t}"),
    };
    let said = simctl(rig, &switch).await;
    assert!(said.starts_with("animations"), "simctl {switch}: {said}");
    let first_request = request_count(&rig.model).await;
    let default_theta = TaskOptions::default().theta;
    let (plain, plain_ok) = run_tasks(rig, operators, board, knobs, default_theta).await;
    let (reflected, reflected_ok) = run_tasks(rig, operators, board, knobs, 0.0).await;
    let requests = recorded_requests(&rig.model).await;
    let (baseline, baseline_notes_ok) = run_baseline(rig, knobs).await;
    Mode {
        transition_ms,
        steps: splits(board, &plain),
        reflected_steps: splits(board, &reflected),
        prepare_ms: prepares(board, &reflected),
        runs: knobs.repeats,
        tasks_ok: plain_ok + reflected_ok,
        tasks: plain.len() + reflected.len(),
        baseline,
        baseline_notes_ok,
        images: sent_images(requests.get(first_request..).unwrap_or_default()),
    }
}

/// The mean of `f` over `items`.
fn mean_of<T>(items: &[T], f: impl Fn(&T) -> f64) -> f64 {
    mean(&items.iter().map(f).collect::<Vec<f64>>())
}

/// Per step of the task: the mean of every split over the runs, then all steps together.
fn print_steps(mode: &Mode) {
    println!();
    println!(
        "Per step, {}, default theta (no action reflection), {} runs (ms, mean over the runs):",
        mode.label(),
        mode.runs
    );
    println!();
    println!("| step | action | wall | model calls | model | outside the model | capture | settle wait | execute | act bus | image (encode) | journal | rest | image KB |");
    println!(
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    let mut by_step: BTreeMap<u32, Vec<Split>> = BTreeMap::new();
    for s in &mode.steps {
        by_step.entry(s.step).or_default().push(s.clone());
    }
    let row = |label: String, action: &str, s: &[Split]| {
        println!(
            "| {label} | {action} | {:.0} | {:.1} | {:.0} | **{:.0}** | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            mean_of(s, |x| x.wall),
            mean_of(s, |x| x.model_calls),
            mean_of(s, |x| x.model),
            mean_of(s, |x| x.outside),
            mean_of(s, |x| x.capture),
            mean_of(s, |x| x.settle_wait),
            mean_of(s, |x| x.execute),
            mean_of(s, |x| x.act_bus),
            mean_of(s, |x| x.image),
            mean_of(s, |x| x.journal),
            mean_of(s, |x| x.rest),
            mean_of(s, |x| x.image_bytes) / 1000.0,
        );
    };
    for (step, s) in &by_step {
        let action = s.first().map_or("", |x| x.action.as_str());
        row(step.to_string(), action, s);
    }
    row("all".into(), "mean per step", &mode.steps);
}

/// Ours next to the fixed-sleep baseline, both modes side by side.
fn print_side_by_side(modes: &[Mode], knobs: Knobs) {
    println!();
    println!("Per step, ours next to the fixed-sleep baseline (ms):");
    println!();
    let mut header = "| per step |".to_owned();
    let mut rule = "| --- |".to_owned();
    for m in modes {
        header.push_str(&format!(" {} |", m.label()));
        rule.push_str(" --- |");
    }
    println!("{header}");
    println!("{rule}");
    let line = |label: &str, f: &dyn Fn(&Mode) -> String| {
        let mut out = format!("| {label} |");
        for m in modes {
            out.push_str(&format!(" {} |", f(m)));
        }
        println!("{out}");
    };
    let outside = |s: &[Split]| s.iter().map(|x| x.outside).collect::<Vec<f64>>();
    line("tasks that made the note (default theta + theta 0)", &|m| {
        format!("{}/{}", m.tasks_ok, m.tasks)
    });
    line(
        &format!("ours: step wall time, mean (a {} ms model)", knobs.model_ms),
        &|m| format!("{:.0}", mean_of(&m.steps, |x| x.wall)),
    );
    line("ours: outside the model, mean", &|m| {
        format!("{:.0}", mean(&outside(&m.steps)))
    });
    line("ours: outside the model, p50 / p95 / max", &|m| {
        let o = outside(&m.steps);
        format!(
            "{:.0} / {:.0} / {:.0}",
            pct(&o, 0.5),
            pct(&o, 0.95),
            pct(&o, 1.0)
        )
    });
    line(
        "ours at theta 0 (every step reflected): outside the model, mean",
        &|m| format!("{:.0}", mean(&outside(&m.reflected_steps))),
    );
    line(
        "baseline: input + sleep 2 s + screencap -p, mean (no model)",
        &|m| format!("{:.0}", mean_of(&m.baseline, |b| b.total_ms)),
    );
    line(
        "baseline: of which the input command / screencap -p",
        &|m| {
            format!(
                "{:.0} / {:.0}",
                mean_of(&m.baseline, |b| b.input_ms),
                mean_of(&m.baseline, |b| b.screencap_ms)
            )
        },
    );
    line("baseline steps (runs that made the note)", &|m| {
        format!(
            "{} ({}/{})",
            m.baseline.len(),
            m.baseline_notes_ok,
            knobs.baseline_runs
        )
    });
    line("baseline / ours, outside the model", &|m| {
        format!(
            "{:.1}x",
            mean_of(&m.baseline, |b| b.total_ms) / mean(&outside(&m.steps))
        )
    });
}

/// `prepare_ms` per reflection level and mode.
fn print_prepare(modes: &[Mode]) {
    println!();
    println!(
        "Per reflection at theta 0, the time before its model request left (`prepare_ms`, ms):"
    );
    println!();
    println!("| reflection | mode | reflections | p50 | p95 | mean | max |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for level in ["action", "trajectory", "global"] {
        for m in modes {
            let v = m.prepare_ms.get(level).cloned().unwrap_or_default();
            if v.is_empty() {
                println!("| {level} | {} | 0 | - | - | - | - |", m.label());
                continue;
            }
            println!(
                "| {level} | {} | {} | {:.0} | {:.0} | {:.1} | {:.0} |",
                m.label(),
                v.len(),
                pct(&v, 0.5),
                pct(&v, 0.95),
                mean(&v),
                pct(&v, 1.0)
            );
        }
    }
}

/// Bytes per image: the operator's (its step timings), every role's as the model received
/// them, and the baseline's PNGs.
fn print_bytes(modes: &[Mode]) {
    println!();
    println!("Bytes per image (KB = 1000 bytes), both modes together:");
    println!();
    println!("| image | images | mean KB | max KB | pixels |");
    println!("| --- | --- | --- | --- | --- |");
    let row = |label: &str, bytes: &[f64], pixels: String| {
        println!(
            "| {label} | {} | {:.1} | {:.1} | {pixels} |",
            bytes.len(),
            mean(bytes) / 1000.0,
            pct(bytes, 1.0) / 1000.0
        );
    };
    let operator = operator_image_bytes(modes);
    row(
        "operator screenshot (`StepTimings.image_bytes`)",
        &operator,
        "-".into(),
    );
    let mut roles: BTreeMap<&str, Vec<&SentImage>> = BTreeMap::new();
    for image in modes.iter().flat_map(|m| &m.images) {
        roles.entry(image.role.as_str()).or_default().push(image);
    }
    for (role, images) in &roles {
        let bytes: Vec<f64> = images.iter().map(|i| i.bytes).collect();
        let mut sizes: Vec<String> = images
            .iter()
            .filter_map(|i| i.size)
            .map(|(w, h)| format!("{w}x{h}"))
            .collect();
        sizes.sort();
        sizes.dedup();
        row(
            &format!("{role} (data URLs the model received)"),
            &bytes,
            sizes.join(", "),
        );
    }
    let png: Vec<f64> = modes
        .iter()
        .flat_map(|m| &m.baseline)
        .map(|b| b.png_bytes)
        .collect();
    row(
        "baseline `screencap -p` PNG (before any resizing of the toolkit's)",
        &png,
        "1080x2400".into(),
    );
}

/// The bytes of the operator's screenshot of every default-theta step, both modes.
fn operator_image_bytes(modes: &[Mode]) -> Vec<f64> {
    modes
        .iter()
        .flat_map(|m| &m.steps)
        .map(|s| s.image_bytes)
        .filter(|b| *b > 0.0)
        .collect()
}

/// The goals, each against the figure measured in this run.
fn print_goals(modes: &[Mode]) {
    println!();
    println!("Goals (issue 18):");
    println!();
    println!("| goal | target | measured | met |");
    println!("| --- | --- | --- | --- |");
    let goal = |what: String, target: f64, measured: f64, unit: &str| {
        let met = if measured <= target {
            "met"
        } else {
            "**not met**"
        };
        println!("| {what} | <= {target:.0} {unit} | {measured:.1} {unit} | {met} |");
    };
    for m in modes {
        let outside = mean_of(&m.steps, |x| x.outside);
        match m.transition_ms {
            None => goal(
                "outside the model per step (mean), animations off".into(),
                120.0,
                outside,
                "ms",
            ),
            Some(t) => goal(
                format!("outside the model per step (mean), animations on: 1.2 x {t} ms"),
                1.2 * t as f64,
                outside,
                "ms",
            ),
        }
    }
    for m in modes {
        let v = m.prepare_ms.get("action").cloned().unwrap_or_default();
        goal(
            format!(
                "action reflection, time before its model request (mean), {}",
                m.label()
            ),
            40.0,
            if v.is_empty() { f64::NAN } else { mean(&v) },
            "ms",
        );
    }
    let operator = operator_image_bytes(modes);
    goal(
        "bytes per image (mean), the operator's screenshot".into(),
        160.0,
        mean(&operator) / 1000.0,
        "KB",
    );
    let action: Vec<f64> = modes
        .iter()
        .flat_map(|m| &m.images)
        .filter(|i| i.role == "action_reflector")
        .map(|i| i.bytes)
        .collect();
    goal(
        "bytes per image (mean), the action reflector's images".into(),
        160.0,
        if action.is_empty() {
            f64::NAN
        } else {
            mean(&action) / 1000.0
        },
        "KB",
    );
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let knobs = Knobs {
        model_ms: env_num("MOBILEUSE_BENCH_MODEL_MS", 200),
        transition_ms: env_num("MOBILEUSE_BENCH_TRANSITION_MS", 300),
        repeats: env_num("MOBILEUSE_BENCH_REPEATS", 3) as usize,
        baseline_runs: env_num("MOBILEUSE_BENCH_BASELINE_RUNS", 1) as usize,
    };
    let began = Instant::now();
    let load = load_average();
    let rig = Rig::start(&Setup {
        phones: 1,
        own_reflector_models: 0,
        short_task: false,
        operator_action_logprob: Some(CONFIDENT),
        theta: TaskOptions::default().theta,
        model_ms: knobs.model_ms,
        reflector_ms: knobs.model_ms,
    })
    .await;
    let board: Board = Arc::default();
    let listener = listen(&rig.bus, board.clone()).await;
    let operators = Arc::new(
        WorkerPool::new(&rig.bus, Role::Operator)
            .await
            .expect("pool"),
    );
    let mut modes = Vec::new();
    for transition_ms in [None, Some(knobs.transition_ms)] {
        eprintln!("step bench: transitions {transition_ms:?} ms");
        modes.push(run_mode(&rig, &operators, &board, knobs, transition_ms).await);
    }
    listener.abort();
    rig.bus.clone().close().await;
    drop(rig);
    println!(
        "The whole step: one simulated phone, the Groceries task (9 steps), every model call {} ms; {} cores; load average at the start {load}",
        knobs.model_ms,
        std::thread::available_parallelism().map_or(0, |n| n.get()),
    );
    print_goals(&modes);
    for m in &modes {
        print_steps(m);
    }
    print_side_by_side(&modes, knobs);
    print_prepare(&modes);
    print_bytes(&modes);
    println!();
    println!("(bench wall time {:.0} s)", began.elapsed().as_secs_f64());
}
