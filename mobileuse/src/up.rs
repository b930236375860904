//! `mobileuse up`: a whole stack on this machine. A Zenoh router runs inside this process;
//! every role runs as a child process connected to it, with its log lines prefixed by its
//! name. SIGTERM or Ctrl-C stops the children (SIGTERM, then SIGKILL after a grace period);
//! the children also get SIGTERM if this process dies.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use anyhow::{bail, Context};
use mobileuse_protocol::{Bus, BusConfig, Mode, Role};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::{process, Common};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};
use tracing::{error, info, warn};

#[derive(Debug, clap::Args)]
pub struct UpArgs {
    /// Where the router listens (children connect here) [default: tcp/127.0.0.1:7447].
    #[arg(long = "router-listen")]
    pub router_listen: Option<String>,
    /// Directory holding the role binaries [default: the directory of this executable].
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Seconds a child gets to stop after SIGTERM before it is killed.
    #[arg(long, default_value_t = 5)]
    pub grace_s: u64,
}

#[derive(Debug, clap::Args)]
pub struct RouterArgs {
    /// Where the router listens [default: tcp/0.0.0.0:7447].
    #[arg(long = "router-listen")]
    pub router_listen: Option<String>,
}

/// Runs a Zenoh router until shutdown.
pub async fn router(common: &Common, args: RouterArgs, shutdown: Shutdown) -> anyhow::Result<()> {
    let listen = args
        .router_listen
        .or_else(|| common.bus.listen.first().cloned())
        .unwrap_or_else(|| "tcp/0.0.0.0:7447".to_owned());
    let router = open_router(common, &listen).await?;
    shutdown.wait().await;
    let _ = tokio::time::timeout(Duration::from_secs(1), router.session().close()).await;
    Ok(())
}

async fn open_router(common: &Common, listen: &str) -> anyhow::Result<Bus> {
    let config = BusConfig {
        mode: Mode::Router,
        connect: Vec::new(),
        listen: vec![listen.to_owned()],
        ..common.bus.clone()
    };
    let router = Bus::open(&config, Role::Cli, common.instance.clone())
        .await
        .with_context(|| format!("cannot start the router on {listen}; is the port taken?"))?;
    info!(%listen, "router up");
    Ok(router)
}

/// One child of the stack: a display name, the binary, extra arguments.
struct ChildSpec {
    name: &'static str,
    binary: &'static str,
    args: &'static [&'static str],
}

const STACK: &[ChildSpec] = &[
    ChildSpec {
        name: "device-bridge",
        binary: "mobileuse-device-bridge",
        args: &[],
    },
    ChildSpec {
        name: "operator",
        binary: "mobileuse-operator",
        args: &[],
    },
    ChildSpec {
        name: "action-reflector",
        binary: "mobileuse-reflector",
        args: &["--role", "action"],
    },
    ChildSpec {
        name: "trajectory-reflector",
        binary: "mobileuse-reflector",
        args: &["--role", "trajectory"],
    },
    ChildSpec {
        name: "global-reflector",
        binary: "mobileuse-reflector",
        args: &["--role", "global"],
    },
    ChildSpec {
        name: "progressor",
        binary: "mobileuse-progressor",
        args: &[],
    },
    ChildSpec {
        name: "explorer",
        binary: "mobileuse-explorer",
        args: &[],
    },
];

pub async fn run(common: &Common, args: UpArgs, shutdown: Shutdown) -> anyhow::Result<()> {
    let grace = Duration::from_secs(args.grace_s);
    let mut stack = Stack::start(common, &args, &[]).await?;
    info!(children = stack.children.len(), "stack up; Ctrl-C to stop");
    stack.wait(&shutdown).await;
    stack.stop(grace).await;
    info!("stack stopped");
    Ok(())
}

/// A running local stack: the router in this process and one child per role.
pub struct Stack {
    router: Bus,
    /// Where the children connect (and clients of this stack should too).
    pub connect: String,
    children: Vec<(&'static str, Child)>,
}

impl Stack {
    /// Starts the router and every role. `bridge_args` go to the device bridge (e.g.
    /// `--adb-connect 127.0.0.1:6520` for a simulated phone).
    pub async fn start(
        common: &Common,
        args: &UpArgs,
        bridge_args: &[String],
    ) -> anyhow::Result<Stack> {
        let listen = args
            .router_listen
            .clone()
            .or_else(|| common.bus.listen.first().cloned())
            .unwrap_or_else(|| mobileuse_protocol::bus::DEFAULT_ROUTER.to_owned());
        let bin_dir = match &args.bin_dir {
            Some(dir) => dir.clone(),
            None => sibling_dir()?,
        };
        for spec in STACK {
            let path = bin_dir.join(spec.binary);
            if !path.exists() {
                bail!(
                    "{} not found in {}; build the workspace first (`cargo build --workspace`) or pass --bin-dir",
                    spec.binary,
                    bin_dir.display()
                );
            }
        }
        let router = open_router(common, &listen).await?;
        let connect = listen.replace("0.0.0.0", "127.0.0.1");
        let mut stack = Stack {
            router,
            connect,
            children: Vec::new(),
        };
        for spec in STACK {
            let extra: &[String] = if spec.name == "device-bridge" {
                bridge_args
            } else {
                &[]
            };
            match spawn(&bin_dir, spec, extra, &stack.connect, &common.bus.root) {
                Ok(child) => stack.children.push((spec.name, child)),
                Err(e) => {
                    error!("{e:#}");
                    stack.stop(Duration::from_secs(args.grace_s)).await;
                    return Err(e);
                }
            }
        }
        Ok(stack)
    }

    /// The router's session, for clients inside this process.
    pub fn bus(&self) -> &Bus {
        &self.router
    }

    /// Waits for shutdown, noting children that die on their own.
    pub async fn wait(&mut self, shutdown: &Shutdown) {
        let mut watch = tokio::time::interval(Duration::from_millis(500));
        loop {
            tokio::select! {
                () = shutdown.wait() => break,
                _ = watch.tick() => {
                    self.children.retain_mut(|(name, child)| match child.try_wait() {
                        Ok(Some(status)) => {
                            warn!(child = *name, %status, "exited on its own");
                            false
                        }
                        _ => true,
                    });
                }
            }
        }
    }

    /// SIGTERM to every child, SIGKILL to those still running after `grace`, then the router.
    pub async fn stop(&mut self, grace: Duration) {
        stop_all(&mut self.children, grace).await;
        let _ = tokio::time::timeout(Duration::from_secs(1), self.router.session().close()).await;
    }
}

/// The directory of this executable, where the workspace's other binaries are built.
pub fn sibling_dir() -> anyhow::Result<PathBuf> {
    Ok(std::env::current_exe()?
        .parent()
        .context("executable has no directory")?
        .to_owned())
}

fn spawn(
    bin_dir: &Path,
    spec: &ChildSpec,
    extra: &[String],
    connect: &str,
    root: &str,
) -> anyhow::Result<Child> {
    let mut command = Command::new(bin_dir.join(spec.binary));
    command
        .args(spec.args)
        .args(extra)
        .args(["--mode", "client", "--connect", connect, "--bus-root", root])
        .args(["--instance", &format!("{}-1", spec.name)])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .kill_on_drop(true);
    process::die_with_parent(&mut command);
    let mut child = command
        .spawn()
        .with_context(|| format!("cannot start {}", spec.binary))?;
    let name = spec.name;
    if let Some(out) = child.stdout.take() {
        tokio::spawn(prefix_lines(name, out));
    }
    if let Some(err) = child.stderr.take() {
        tokio::spawn(prefix_lines(name, err));
    }
    Ok(child)
}

async fn prefix_lines(name: &'static str, stream: impl tokio::io::AsyncRead + Unpin) {
    let mut lines = BufReader::new(stream).lines();
    while let Ok(Some(line)) = lines.next_line().await {
        eprintln!("[{name:>20}] {line}");
    }
}

async fn stop_all(children: &mut [(&'static str, Child)], grace: Duration) {
    for (_, child) in children.iter() {
        if let Some(pid) = child.id() {
            process::terminate(pid);
        }
    }
    let deadline = tokio::time::Instant::now() + grace;
    for (name, child) in children.iter_mut() {
        match tokio::time::timeout_at(deadline, child.wait()).await {
            Ok(_) => {}
            Err(_) => {
                warn!(child = *name, "did not stop within {grace:?}; killing it");
                let _ = child.kill().await;
            }
        }
    }
}
