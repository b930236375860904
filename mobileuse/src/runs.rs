//! `mobileuse runs list|show|rm`: the run records the recorder wrote (one folder per task id
//! under `--runs-dir`, default `$XDG_DATA_HOME/mobileuse/runs`).

use std::path::PathBuf;

use anyhow::Context;
use mobileuse_protocol::TaskResult;
use mobileuse_recorder::record::Record;
use mobileuse_recorder::store::default_runs_dir;
use mobileuse_runtime::Common;

/// Where the records are; shared by `runs`, `report` and `replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunsDir {
    /// The runs directory [default: the config file's `[recorder] runs_dir`, else
    /// $XDG_DATA_HOME/mobileuse/runs or ~/.local/share/mobileuse/runs].
    #[arg(long, env = "MOBILEUSE_RUNS_DIR")]
    pub runs_dir: Option<PathBuf>,
}

impl RunsDir {
    /// Fills in the folder the recorder writes to when no flag named one: the config file's
    /// `[recorder] runs_dir`, else the default. Every command reading records calls it first.
    pub fn resolve(&mut self, common: &Common) -> anyhow::Result<()> {
        self.runs_dir = Some(mobileuse_recorder::runs_dir(self.runs_dir.take(), common)?);
        Ok(())
    }

    pub fn path(&self) -> PathBuf {
        self.runs_dir.clone().unwrap_or_else(default_runs_dir)
    }

    /// The record `run` names (a task id, or a record folder's path), with advice when none.
    pub fn find(&self, run: &str) -> anyhow::Result<Record> {
        Record::find(&self.path(), run).with_context(|| {
            format!(
                "no run record {run:?} in {}; `mobileuse runs list` shows the records",
                self.path().display()
            )
        })
    }
}

#[derive(Debug, clap::Args)]
pub struct RunsArgs {
    #[command(flatten)]
    pub dir: RunsDir,
    #[command(subcommand)]
    pub command: RunsCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum RunsCommand {
    /// One line per record: task id, outcome, steps, instruction.
    List,
    /// A record's steps, reflections and model calls, as text.
    Show { run: String },
    /// Delete a record.
    Rm { run: String },
}

/// `success`, `failure`, ... or `running` for a task with no result yet.
pub fn outcome_name(result: Option<&TaskResult>) -> String {
    match result {
        Some(r) => serde_json::to_value(r.outcome)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default(),
        None => "running (or stopped)".to_owned(),
    }
}

fn instruction(record: &Record) -> &str {
    record
        .request
        .as_ref()
        .map(|r| r.instruction.as_str())
        .unwrap_or("(instruction not recorded)")
}

pub fn run(args: RunsArgs) -> anyhow::Result<()> {
    match args.command {
        RunsCommand::List => {
            let records = Record::list(&args.dir.path())?;
            if records.is_empty() {
                eprintln!("no run records in {}", args.dir.path().display());
            }
            for r in records {
                println!(
                    "{}\t{}\t{} steps\t{}",
                    r.name,
                    outcome_name(r.result()),
                    r.steps().len(),
                    instruction(&r)
                );
            }
        }
        RunsCommand::Show { run } => show(&args.dir.find(&run)?),
        RunsCommand::Rm { run } => {
            let record = args.dir.find(&run)?;
            std::fs::remove_dir_all(&record.dir)
                .with_context(|| format!("cannot delete {}", record.dir.display()))?;
            eprintln!("deleted {}", record.dir.display());
        }
    }
    Ok(())
}

fn show(record: &Record) {
    println!("run {}: {}", record.name, instruction(record));
    println!("outcome: {}", outcome_name(record.result()));
    for step in record.steps() {
        if let Some(s) = step.record {
            println!(
                "step {}: {} | {}",
                step.step,
                s.description.trim(),
                serde_json::to_string(&s.action).unwrap_or_default()
            );
        }
        if let Some(o) = step.outcome {
            let t = &o.timings;
            println!(
                "  timings: model {} ms, act {} ms (execute {} ms, settle {} ms)",
                t.model_ms, t.act_ms, t.execute_ms, t.settle_ms
            );
        }
        for r in &step.reflections {
            println!(
                "  {} reflection: {}",
                r.level.as_str(),
                serde_json::to_string(&r.outcome).unwrap_or_default()
            );
        }
        if let Some(p) = step.progress.and_then(|p| p.progress.as_deref()) {
            println!("  progress: {}", p.trim());
        }
        for c in &step.calls {
            println!(
                "  model call {}: {} {} ({} + {} tokens, {} ms)",
                c.seq,
                c.role,
                c.call.model,
                c.call.prompt_tokens,
                c.call.completion_tokens,
                c.call.latency_ms
            );
        }
    }
    if let Some(result) = record.result() {
        println!("result: {}", result.reason);
    }
}
