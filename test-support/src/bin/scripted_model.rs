//! `mobileuse-scripted-model --script FILE --listen 127.0.0.1:PORT`: the scripted model
//! server as a process. The first line on stdout is the bound address (`127.0.0.1:PORT`).

use std::io::Write as _;
use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::Parser;
use mobileuse_test_support::{Script, ScriptedModel};

#[derive(Debug, Parser)]
#[command(about = "An OpenAI-compatible model server that answers from a script (for tests)")]
struct Args {
    /// The script (JSON, see the mobileuse-test-support crate doc).
    #[arg(long)]
    script: PathBuf,
    /// Address to listen on; port 0 picks a free one.
    #[arg(long, default_value = "127.0.0.1:0")]
    listen: SocketAddr,
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();
    let args = Args::parse();
    let text = std::fs::read_to_string(&args.script)
        .with_context(|| format!("reading the script {}", args.script.display()))?;
    let script: Script = serde_json::from_str(&text)
        .with_context(|| format!("parsing the script {}", args.script.display()))?;
    let server = ScriptedModel::bind(script, args.listen)
        .await
        .with_context(|| format!("listening on {}", args.listen))?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", server.addr())?;
        out.flush()?;
    }
    tracing::info!(base_url = %server.base_url(), "scripted model server ready");
    // The same SIGTERM/Ctrl-C wait as every mobileuse process.
    mobileuse_runtime::shutdown::signal().await;
    tracing::info!("scripted model server stopping");
    drop(server);
    Ok(())
}
