//! The scale bench (issue 17): one stack, many simulated phones, many reflectors.
//!
//! Every process is a real release binary, started by [`mobileuse_e2e::bench::Rig`]: one Zenoh
//! router (`mobileuse router`), one device bridge serving every phone (`--adb-connect` for
//! each), one operator, the three reflectors, the progressor and the recorder, N `simphone`
//! processes behind one private adb server, and `mobileuse-scripted-model` answering every
//! call after a fixed delay, each task from its own copy of the script (per-task cursors).
//! One task per phone, all submitted at once.
//!
//! 1. Scale: N = 1, 10, 25, 50 phones, the Groceries task (9 steps), every model call 1 s:
//!    tasks per minute, step time, time outside the model per step (the bridge's own time,
//!    the action's bus round trip, the rest), peak memory and CPU of every process, and the
//!    step throughput against the ideal (N times the one-phone rate).
//! 2. Reflection-bound: theta 0 (every step reflected), a 5-step task, each action reflector
//!    with a model of its own that serves one request at a time in 2 s; 1, 2 and 4 action
//!    reflector instances: how long each reflection waited for its model.
//!
//! Run (release): `cargo build --release --workspace --bins && cargo bench -p mobileuse-e2e
//! --bench scale`. `MOBILEUSE_BENCH_PHONES` (default `1,10,25,50`),
//! `MOBILEUSE_BENCH_REFLECTORS` (`1,2,4`), `MOBILEUSE_BENCH_REFLECTION_PHONES` (`8`),
//! `MOBILEUSE_BENCH_MODEL_MS` (`1000`), `MOBILEUSE_BENCH_REFLECTOR_MS` (`2000`) change it.

use std::sync::Arc;
use std::time::{Duration, Instant};

use mobileuse_e2e::bench::{
    env_list, env_num, listen, load_average, mean, pct, recorded_requests, submit, task_options,
    wait_for_tasks, Board, Rig, Setup,
};
use mobileuse_e2e::groceries::INSTRUCTION;
use mobileuse_protocol::{
    DeviceSerial, Role, TaskId, TaskOptions, TaskOutcome, TaskRequest, WorkerPool,
};

/// CPU seconds (user + system) so far, and the peak resident memory in MiB.
fn usage(pid: u32, ticks_per_s: f64) -> (f64, f64) {
    let cpu = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|stat| {
            let rest = stat.rsplit_once(')')?.1.to_owned();
            let fields: Vec<&str> = rest.split_whitespace().collect();
            let user: f64 = fields.get(11)?.parse().ok()?;
            let system: f64 = fields.get(12)?.parse().ok()?;
            Some((user + system) / ticks_per_s)
        })
        .unwrap_or(0.0);
    let peak_kib = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|status| {
            status
                .lines()
                .find(|l| l.starts_with("VmHWM:"))?
                .split_whitespace()
                .nth(1)?
                .parse::<f64>()
                .ok()
        })
        .unwrap_or(0.0);
    (cpu, peak_kib / 1024.0)
}

/// Seconds the process's live threads have spent runnable but waiting for a CPU
/// (`/proc/PID/task/*/schedstat`, second field, nanoseconds).
fn cpu_wait_s(pid: u32) -> f64 {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return 0.0;
    };
    tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().nth(1)?.parse::<f64>().ok())
        .sum::<f64>()
        / 1e9
}

fn ticks_per_s() -> f64 {
    std::process::Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8_lossy(&o.stdout).trim().parse().ok())
        .unwrap_or(100.0)
}

/// One row's measurements.
struct Row {
    setup: Setup,
    wall_s: f64,
    succeeded: usize,
    steps: usize,
    /// Per step sample: its index in its task.
    step_index: Vec<u32>,
    step_s: Vec<f64>,
    model_ms: Vec<f64>,
    bridge_ms: Vec<f64>,
    act_bus_ms: Vec<f64>,
    rest_ms: Vec<f64>,
    /// Per action reflection: the wait for its model, and its round trip as the bus showed.
    queued_ms: Vec<f64>,
    reflect_round_trip_ms: Vec<f64>,
    /// Per process: CPU seconds in the row, peak memory (MiB; summed over the phones),
    /// seconds runnable but waiting for a CPU.
    procs: Vec<(String, f64, f64, f64)>,
    /// The machine's 1-minute load average when the tasks were submitted.
    load: String,
}

async fn run_row(setup: Setup) -> Row {
    let rig = Rig::start(&setup).await;
    let ticks = ticks_per_s();
    let board: Board = Arc::default();
    let listener = listen(&rig.bus, board.clone()).await;
    let operators = WorkerPool::new(&rig.bus, Role::Operator)
        .await
        .expect("pool");
    let cpu_before: Vec<Vec<(f64, f64)>> = rig
        .pids()
        .iter()
        .map(|(_, pids)| {
            pids.iter()
                .map(|p| (usage(*p, ticks).0, cpu_wait_s(*p)))
                .collect()
        })
        .collect();
    let load = load_average();
    let began = Instant::now();
    let operators = Arc::new(operators);
    let requests = rig
        .serials
        .iter()
        .enumerate()
        .map(|(i, serial)| TaskRequest {
            task_id: TaskId::random(),
            instruction: if setup.short_task {
                format!("Open a new note and clear its title (phone {})", i + 1)
            } else {
                format!("{INSTRUCTION} (phone {})", i + 1)
            },
            device: DeviceSerial::new(serial.clone()).expect("serial"),
            options: task_options(setup.theta),
        })
        .collect();
    let tasks = submit(&operators, requests).await;
    wait_for_tasks(&board, &tasks, 60 * 15).await;
    let pids = rig.pids();
    let procs: Vec<(String, f64, f64, f64)> = pids
        .iter()
        .zip(&cpu_before)
        .map(|((name, pids), before)| {
            let now: Vec<(f64, f64)> = pids.iter().map(|p| usage(*p, ticks)).collect();
            let cpu =
                now.iter().map(|u| u.0).sum::<f64>() - before.iter().map(|b| b.0).sum::<f64>();
            let waited = pids.iter().map(|p| cpu_wait_s(*p)).sum::<f64>()
                - before.iter().map(|b| b.1).sum::<f64>();
            let rss = now.iter().map(|u| u.1).sum::<f64>();
            (name.clone(), cpu, rss, waited.max(0.0))
        })
        .collect();
    // Let the last records arrive, then stop listening.
    tokio::time::sleep(Duration::from_millis(300)).await;
    listener.abort();
    let mut row = Row {
        setup,
        wall_s: 0.0,
        succeeded: 0,
        steps: 0,
        step_index: Vec::new(),
        step_s: Vec::new(),
        model_ms: Vec::new(),
        bridge_ms: Vec::new(),
        act_bus_ms: Vec::new(),
        rest_ms: Vec::new(),
        queued_ms: Vec::new(),
        reflect_round_trip_ms: Vec::new(),
        procs,
        load,
    };
    let last_end = {
        let board = board
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut last_end = began;
        for task in &tasks {
            let Some(heard) = board.get(task) else {
                continue;
            };
            if let Some((at, outcome)) = heard.end {
                last_end = last_end.max(at);
                row.succeeded += usize::from(outcome == TaskOutcome::Success);
            }
            for sample in heard.steps() {
                row.steps += 1;
                row.step_index.push(sample.step);
                row.step_s.push(sample.wall_ms / 1000.0);
                row.model_ms.push(sample.model_ms);
                let (act, own) = sample
                    .outcome
                    .map(|(_, o)| {
                        let t = &o.timings;
                        (f64::from(t.act_ms), f64::from(t.execute_ms + t.settle_ms))
                    })
                    .unwrap_or((0.0, 0.0));
                row.bridge_ms.push(own);
                row.act_bus_ms.push((act - own).max(0.0));
                row.rest_ms.push(sample.outside_model_ms() - act);
                if let (Some((sent, _)), Some(back)) = (sample.outcome, sample.reflected) {
                    row.reflect_round_trip_ms
                        .push(back.duration_since(*sent).as_secs_f64() * 1000.0);
                }
            }
        }
        last_end
    };
    row.wall_s = last_end.duration_since(began).as_secs_f64();
    for url in &rig.reflector_models {
        row.queued_ms.extend(model_waits(url).await);
    }
    if row.succeeded < tasks.len() {
        eprintln!(
            "scale bench: only {} of {} tasks succeeded",
            row.succeeded,
            tasks.len()
        );
    }
    rig.bus.clone().close().await;
    drop(rig);
    row
}

/// How long each action-reflection request waited for a slot of the model at `url`.
async fn model_waits(url: &str) -> Vec<f64> {
    recorded_requests(url)
        .await
        .iter()
        .filter(|r| r.role == "action_reflector")
        .map(|r| r.queued_ms as f64)
        .collect()
}

fn print_scale(rows: &[Row]) {
    let one = rows
        .iter()
        .find(|r| r.setup.phones == 1)
        .map(|r| r.steps as f64 / r.wall_s);
    println!();
    println!("| phones | tasks ok | wall s | tasks/min | steps/min | ideal steps/min (N x 1 phone) | % of ideal | step p50 s | step p95 s | model/step s | outside the model/step ms (mean) | bridge own ms | act bus ms | rest ms |");
    println!(
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in rows {
        let rate = r.steps as f64 / r.wall_s * 60.0;
        let ideal = one.map(|o| o * 60.0 * r.setup.phones as f64);
        let outside: Vec<f64> = r
            .step_s
            .iter()
            .zip(&r.model_ms)
            .map(|(s, m)| s * 1000.0 - m)
            .collect();
        println!(
            "| {} | {}/{} | {:.1} | {:.1} | {:.1} | {} | {} | {:.2} | {:.2} | {:.2} | {:.0} | {:.0} | {:.0} | {:.0} |",
            r.setup.phones,
            r.succeeded,
            r.setup.phones,
            r.wall_s,
            r.setup.phones as f64 / r.wall_s * 60.0,
            rate,
            ideal.map_or("-".into(), |i| format!("{i:.1}")),
            ideal.map_or("-".into(), |i| format!("{:.0}%", rate / i * 100.0)),
            pct(&r.step_s, 0.5),
            pct(&r.step_s, 0.95),
            mean(&r.model_ms) / 1000.0,
            mean(&outside),
            mean(&r.bridge_ms),
            mean(&r.act_bus_ms),
            mean(&r.rest_ms),
        );
    }
    println!();
    println!("Peak memory (MiB, VmHWM), CPU seconds used, and seconds runnable but waiting for a CPU (schedstat), during the run, per process:");
    println!();
    let names: Vec<String> = rows
        .last()
        .map(|r| r.procs.iter().map(|p| p.0.clone()).collect())
        .unwrap_or_default();
    let mut header = "| process |".to_owned();
    let mut rule = "| --- |".to_owned();
    for r in rows {
        let n = r.setup.phones;
        header.push_str(&format!(" N={n} MiB | N={n} CPU s | N={n} CPU wait s |"));
        rule.push_str(" --- | --- | --- |");
    }
    println!("{header}");
    println!("{rule}");
    for name in names {
        let base = name.split(" x").next().unwrap_or(&name).to_owned();
        let mut line = format!("| {base} |");
        for r in rows {
            match r
                .procs
                .iter()
                .find(|p| p.0.split(" x").next() == Some(base.as_str()))
            {
                Some((_, cpu, rss, waited)) => {
                    line.push_str(&format!(" {rss:.0} | {cpu:.1} | {waited:.1} |"))
                }
                None => line.push_str(" - | - | - |"),
            }
        }
        println!("{line}");
    }
    let mut total = "| all of these |".to_owned();
    let mut share = "| CPU used, % of 2 cores over the run |".to_owned();
    let mut load = "| load average at the start (1 min) |".to_owned();
    for r in rows {
        let cpu: f64 = r.procs.iter().map(|p| p.1).sum();
        let rss: f64 = r.procs.iter().map(|p| p.2).sum();
        let waited: f64 = r.procs.iter().map(|p| p.3).sum();
        total.push_str(&format!(" {rss:.0} | {cpu:.1} | {waited:.1} |"));
        share.push_str(&format!(" | {:.0}% | |", cpu / (r.wall_s * 2.0) * 100.0));
        load.push_str(&format!(" | {} | |", r.load));
    }
    println!("{total}");
    println!("{share}");
    println!("{load}");
}

/// Where the time of `row`'s steps went, by the step's index in its task (the tail of a
/// many-phone row is told apart here: a burst at the start, or one kind of step).
fn print_by_step(row: &Row) {
    println!();
    println!(
        "Per step index, N = {} (ms, over the {} tasks):",
        row.setup.phones, row.setup.phones
    );
    println!();
    println!("| step | steps | wall p50 | wall p95 | wall max | model mean | outside the model mean | bridge own mean | act bus mean | rest mean |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let last = row.step_index.iter().copied().max().unwrap_or(0);
    for step in 0..=last {
        let pick = |values: &[f64]| -> Vec<f64> {
            values
                .iter()
                .zip(&row.step_index)
                .filter(|(_, i)| **i == step)
                .map(|(v, _)| *v)
                .collect()
        };
        let wall: Vec<f64> = pick(&row.step_s).iter().map(|s| s * 1000.0).collect();
        if wall.is_empty() {
            continue;
        }
        let model = pick(&row.model_ms);
        let outside: Vec<f64> = wall.iter().zip(&model).map(|(w, m)| w - m).collect();
        println!(
            "| {step} | {} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            wall.len(),
            pct(&wall, 0.5),
            pct(&wall, 0.95),
            pct(&wall, 1.0),
            mean(&model),
            mean(&outside),
            mean(&pick(&row.bridge_ms)),
            mean(&pick(&row.act_bus_ms)),
            mean(&pick(&row.rest_ms)),
        );
    }
}

fn print_reflection(rows: &[Row]) {
    println!();
    println!("| action reflectors | phones | tasks ok | wall s | reflections | queued p50 ms | queued mean ms | queued p95 ms | round trip p50 ms | step p50 s | load at start |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for r in rows {
        println!(
            "| {} | {} | {}/{} | {:.1} | {} | {:.0} | {:.0} | {:.0} | {:.0} | {:.2} | {} |",
            r.setup.own_reflector_models,
            r.setup.phones,
            r.succeeded,
            r.setup.phones,
            r.wall_s,
            r.queued_ms.len(),
            pct(&r.queued_ms, 0.5),
            mean(&r.queued_ms),
            pct(&r.queued_ms, 0.95),
            pct(&r.reflect_round_trip_ms, 0.5),
            pct(&r.step_s, 0.5),
            r.load,
        );
    }
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let model_ms = env_num("MOBILEUSE_BENCH_MODEL_MS", 1000);
    let reflector_ms = env_num("MOBILEUSE_BENCH_REFLECTOR_MS", 2000);
    let began = Instant::now();
    let mut scale = Vec::new();
    for phones in env_list("MOBILEUSE_BENCH_PHONES", "1,10,25,50") {
        eprintln!("scale bench: {phones} phone(s)");
        scale.push(
            run_row(Setup {
                phones,
                own_reflector_models: 0,
                short_task: false,
                operator_action_logprob: None,
                theta: TaskOptions::default().theta,
                model_ms,
                reflector_ms,
            })
            .await,
        );
    }
    let reflection_phones = env_num("MOBILEUSE_BENCH_REFLECTION_PHONES", 8) as usize;
    let mut reflection = Vec::new();
    for reflectors in env_list("MOBILEUSE_BENCH_REFLECTORS", "1,2,4") {
        eprintln!("scale bench: {reflectors} action reflector(s)");
        reflection.push(
            run_row(Setup {
                phones: reflection_phones,
                own_reflector_models: reflectors,
                short_task: true,
                operator_action_logprob: None,
                theta: 0.0,
                model_ms,
                reflector_ms,
            })
            .await,
        );
    }
    println!("Scale: one stack, N phones, one task each (Groceries, 9 steps), every model call {model_ms} ms");
    print_scale(&scale);
    if let Some(largest) = scale.iter().max_by_key(|r| r.setup.phones) {
        print_by_step(largest);
    }
    println!();
    println!("Reflection-bound: {reflection_phones} phones, 5-step task, theta 0, each action reflector with its own model serving one request at a time in {reflector_ms} ms");
    print_reflection(&reflection);
    println!();
    println!("(bench wall time {:.0} s)", began.elapsed().as_secs_f64());
}
