//! Harness for the multi-process tests in `tests/tests/`: a real Zenoh router on loopback,
//! the workspace's binaries started as child processes, and deadlines on everything.
//!
//! The binaries are found next to the test executable's `deps/` folder (the workspace's
//! `target/debug`). `cargo test` builds a crate's executable only for that crate's own
//! integration tests, so `cargo build --workspace` must run first (the README's test command
//! does).
//!
//! **Isolation:** every child starts with a clean environment ([`child_env`]): `PATH`,
//! `RUST_LOG` if set, a home of its own under the temporary folder (`HOME` and the XDG
//! folders, so a default journal or knowledge store lands there and is removed with it), the
//! adb server port of the test ([`test_adb_port`]), and what the test sets. Nothing of the
//! developer's shell (`MOBILEUSE_*`), journals, knowledge store or adb server reaches a test.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::OnceLock;
use std::time::Duration;

use mobileuse_protocol::{Bus, BusConfig, InstanceId, Mode, Role, Subscription, TaskEvent};
pub use mobileuse_test_support::{child_env, free_port, within, TempDir};

pub mod bench;
pub mod groceries;
pub mod script;
pub mod webdriver;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

/// The adb server port the children of this test are given (`ANDROID_ADB_SERVER_PORT`, and
/// `MOBILEUSE_ADB_SERVER` for a device bridge that is not told `--adb-server`): a port of its
/// own, where no server runs unless the test starts one, never a developer's 5037.
pub fn test_adb_port() -> u16 {
    static PORT: OnceLock<u16> = OnceLock::new();
    *PORT.get_or_init(free_port)
}

/// The whole environment of a child whose home is `home`: [`child_env`] and the test's adb
/// server port.
pub fn isolated_env(home: &std::path::Path, adb_port: u16) -> Vec<(&'static str, OsString)> {
    let mut env = child_env(home);
    env.push(("ANDROID_ADB_SERVER_PORT", adb_port.to_string().into()));
    env.push((
        "MOBILEUSE_ADB_SERVER",
        format!("127.0.0.1:{adb_port}").into(),
    ));
    env
}

/// The workspace's `target/debug` (or whatever profile built this test).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("current exe");
    let deps = exe.parent().expect("deps dir");
    deps.parent().expect("profile dir").to_owned()
}

/// The path of a workspace binary; panics with advice when it was not built.
pub fn bin(name: &str) -> PathBuf {
    let path = bin_dir().join(name);
    assert!(
        path.exists(),
        "{} is missing; build every binary first: `cargo build --workspace && cargo nextest run --workspace`",
        path.display()
    );
    path
}

/// Bus settings of a client of the router at `endpoint`.
pub fn client_config(endpoint: &str) -> BusConfig {
    BusConfig {
        mode: Mode::Client,
        connect: vec![endpoint.to_owned()],
        listen: Vec::new(),
        zenoh_config: None,
        root: "mobileuse".into(),
        multicast_scouting: false,
        identity: None,
        secure_router: None,
    }
}

/// A Zenoh router inside the test process, on a fresh loopback port.
pub struct Router {
    pub endpoint: String,
    pub bus: Bus,
}

impl Router {
    pub async fn start() -> Router {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let config = BusConfig {
            mode: Mode::Router,
            connect: Vec::new(),
            listen: vec![endpoint.clone()],
            ..client_config(&endpoint)
        };
        let bus = within(
            10,
            "router start",
            Bus::open(&config, Role::Test, InstanceId::new("router").unwrap()),
        )
        .await
        .expect("router opens");
        Router { endpoint, bus }
    }

    /// A client session of this router speaking as `role`.
    pub async fn client(&self, role: Role, instance: &str) -> Bus {
        within(
            10,
            "client open",
            Bus::open(
                &client_config(&self.endpoint),
                role,
                InstanceId::new(instance).unwrap(),
            ),
        )
        .await
        .expect("client opens")
    }
}

/// Every task's lifecycle events on a router, heard by a client of its own (kept here:
/// dropping the bus would close the session the subscription lives on). Derefs to the
/// subscription.
pub struct TaskEvents {
    events: Subscription<TaskEvent>,
    _bus: Bus,
}

impl std::ops::Deref for TaskEvents {
    type Target = Subscription<TaskEvent>;

    fn deref(&self) -> &Self::Target {
        &self.events
    }
}

impl TaskEvents {
    /// What `pick` makes of the first event it takes, within `seconds` (a panic naming `what`
    /// otherwise). Every event must decode.
    pub async fn first<T>(
        &self,
        seconds: u64,
        what: &str,
        mut pick: impl FnMut(&TaskEvent) -> Option<T>,
    ) -> T {
        within(seconds, what, async {
            loop {
                let (_, event) = self.events.recv().await.expect("task events");
                if let Some(found) = pick(&event.expect("a task event decodes").body) {
                    return found;
                }
            }
        })
        .await
    }
}

impl Router {
    /// A `cli` client named `instance` subscribed to every task's events; subscribe before
    /// starting what it is to hear.
    pub async fn task_events(&self, instance: &str) -> TaskEvents {
        let bus = self.client(Role::Cli, instance).await;
        let events = bus
            .subscribe::<TaskEvent>(&bus.keys().all_task_events())
            .await
            .expect("subscribed to task events");
        TaskEvents { events, _bus: bus }
    }

    /// Waits until at least one instance of `role` is alive on this router (30 s at most).
    pub async fn wait_for_role(&self, role: Role) {
        let caller = self.client(Role::Cli, "probe").await;
        let pool = mobileuse_protocol::WorkerPool::new(&caller, role)
            .await
            .expect("liveliness subscriber");
        assert!(
            pool.wait_for(1, Duration::from_secs(30)).await,
            "{role} alive"
        );
    }
}

/// An operator process connected to `router`, calling the model at `model_url` and keeping
/// its journal in `journal`.
pub fn spawn_operator(router: &Router, model_url: &str, journal: &std::path::Path) -> Proc {
    spawn_operator_as(router, model_url, journal, "qwen2.5-vl-scripted", &[])
}

/// [`spawn_operator`] with the served model's name (which `--model-family auto` reads) and
/// extra flags.
pub fn spawn_operator_as(
    router: &Router,
    model_url: &str,
    journal: &std::path::Path,
    model: &str,
    extra: &[&str],
) -> Proc {
    let mut args = vec![
        "--connect",
        &router.endpoint,
        "--instance",
        "operator-e2e",
        "--model-url",
        model_url,
        "--model",
        model,
        "--journal-dir",
        journal.to_str().expect("utf-8 journal path"),
    ];
    args.extend_from_slice(extra);
    Proc::spawn("mobileuse-operator", &args)
}

/// A recorder process connected to `router`, writing run records under `runs`.
pub fn spawn_recorder(router: &Router, runs: &std::path::Path) -> Proc {
    Proc::spawn(
        "mobileuse-recorder",
        &[
            "--connect",
            &router.endpoint,
            "--instance",
            "recorder-e2e",
            "--runs-dir",
            runs.to_str().expect("utf-8 runs path"),
        ],
    )
}

/// A child process that is killed when dropped, with its output collected line by line.
pub struct Proc {
    pub name: String,
    pub child: Child,
    pub lines: tokio::sync::mpsc::UnboundedReceiver<String>,
    /// The child's home (removed after the child is killed: fields drop in order).
    pub home: TempDir,
}

impl Proc {
    /// Starts `binary` with `args`; stdout and stderr lines arrive on `lines`, and are echoed
    /// to the test's stderr with the process name so failures can be read.
    pub fn spawn(binary: &str, args: &[&str]) -> Proc {
        Proc::spawn_with_env(binary, args, &[])
    }

    /// Like [`Proc::spawn`], with these environment variables set for the child (over the
    /// clean environment every child gets, see the crate's doc).
    pub fn spawn_with_env(binary: &str, args: &[&str], env: &[(&str, &str)]) -> Proc {
        Proc::spawn_program(bin(binary).as_os_str(), binary, args, env)
    }

    /// Like [`Proc::spawn`], for a program installed on the system (found on `PATH`).
    pub fn spawn_installed(program: &str, args: &[&str]) -> Proc {
        Proc::spawn_program(std::ffi::OsStr::new(program), program, args, &[])
    }

    fn spawn_program(
        program: &std::ffi::OsStr,
        binary: &str,
        args: &[&str],
        env: &[(&str, &str)],
    ) -> Proc {
        let home = TempDir::new(&format!("home-{binary}"));
        let mut command = Command::new(program);
        command
            .args(args)
            .env_clear()
            .envs(isolated_env(home.path(), test_adb_port()))
            .envs(env.iter().copied())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .kill_on_drop(true);
        let mut child = command
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {binary}: {e}"));
        let (tx, lines) = tokio::sync::mpsc::unbounded_channel();
        let name = format!("{binary} {}", args.join(" "));
        for stream in [
            child
                .stdout
                .take()
                .map(|s| Box::new(s) as Box<dyn tokio::io::AsyncRead + Unpin + Send>),
            child
                .stderr
                .take()
                .map(|s| Box::new(s) as Box<dyn tokio::io::AsyncRead + Unpin + Send>),
        ]
        .into_iter()
        .flatten()
        {
            let tx = tx.clone();
            let label = binary.to_owned();
            tokio::spawn(async move {
                let mut reader = BufReader::new(stream).lines();
                while let Ok(Some(line)) = reader.next_line().await {
                    eprintln!("[{label}] {line}");
                    let _ = tx.send(line);
                }
            });
        }
        Proc {
            name,
            child,
            lines,
            home,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.id().expect("process still running")
    }

    /// Waits until a line containing `needle` is printed, returning it.
    pub async fn wait_for_line(&mut self, needle: &str, seconds: u64) -> String {
        let what = format!("{} printing {needle:?}", self.name);
        within(seconds, &what, async {
            while let Some(line) = self.lines.recv().await {
                if line.contains(needle) {
                    return line;
                }
            }
            panic!("{} ended its output without {needle:?}", self.name);
        })
        .await
    }

    /// SIGTERM, then the exit status, which must come within `seconds`.
    pub async fn terminate(&mut self, seconds: u64) -> std::process::ExitStatus {
        mobileuse_runtime::process::terminate(self.pid());
        let what = format!("{} exiting after SIGTERM", self.name);
        within(seconds, &what, self.child.wait())
            .await
            .expect("wait")
    }
}

/// Waits (`seconds` at most) for the process to exit; its exit code and every line it
/// printed, once both its streams closed.
pub async fn finish(proc: &mut Proc, seconds: u64) -> (Option<i32>, Vec<String>) {
    let what = format!("{} to exit", proc.name);
    let status = within(seconds, &what, proc.child.wait())
        .await
        .expect("wait");
    let mut lines = Vec::new();
    while let Some(line) = within(10, "its output to close", proc.lines.recv()).await {
        lines.push(line);
    }
    (status.code(), lines)
}

/// `mobileuse knowledge --db DB ARGS`.
pub fn knowledge(db: &std::path::Path, args: &[&str]) -> Proc {
    let mut all = vec!["knowledge", "--db", db.to_str().expect("utf-8 path")];
    all.extend_from_slice(args);
    Proc::spawn("mobileuse", &all)
}

/// The pids of the live children of `pid`, read from /proc.
pub fn children_of(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return out;
    };
    for entry in entries.flatten() {
        let Some(child) = entry
            .file_name()
            .to_str()
            .and_then(|s| s.parse::<u32>().ok())
        else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{child}/stat")) else {
            continue;
        };
        // Fields after the command name (which is in parentheses and may hold spaces).
        let Some(rest) = stat.rsplit_once(')').map(|(_, rest)| rest) else {
            continue;
        };
        let fields: Vec<&str> = rest.split_whitespace().collect();
        let (state, ppid) = (
            fields.first().copied(),
            fields.get(1).and_then(|p| p.parse::<u32>().ok()),
        );
        if ppid == Some(pid) && state != Some("Z") {
            out.push(child);
        }
    }
    out
}

/// The live (not zombie) processes whose environment holds `NAME=VALUE`: a test sets a
/// variable of its own on a child, and every process that child started inherits it, also
/// one that was re-parented after a double fork (an adb server).
pub fn processes_with_env(name: &str, value: &str) -> Vec<u32> {
    let wanted = format!("{name}={value}");
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|entry| entry.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/environ"))
                .map(|env| env.split(|b| *b == 0).any(|var| var == wanted.as_bytes()))
                .unwrap_or(false)
        })
        .filter(|pid| is_running(*pid))
        .collect()
}

/// Whether a process with this pid exists and is not a zombie.
pub fn is_running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|stat| {
            let state = stat
                .rsplit_once(')')
                .and_then(|(_, rest)| rest.split_whitespace().next());
            state != Some("Z")
        })
        .unwrap_or(false)
}

/// A private adb server on a fresh port, with a home of its own, killed when dropped, so
/// tests never share one.
pub struct AdbServer {
    pub port: u16,
    home: TempDir,
}

impl AdbServer {
    pub async fn start() -> AdbServer {
        let server = AdbServer {
            port: free_port(),
            home: TempDir::new("adb"),
        };
        let status = within(
            30,
            "adb start-server",
            server
                .adb(&["start-server"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status(),
        )
        .await
        .expect("`adb` is not installed: run `deploy/setup-dev.sh` (it installs Debian's adb)");
        assert!(status.success(), "adb start-server failed");
        server
    }

    /// `adb -P PORT ARGS` with a clean environment.
    fn adb(&self, args: &[&str]) -> Command {
        let mut command = Command::new("adb");
        command
            .env_clear()
            .envs(isolated_env(self.home.path(), self.port))
            .args(["-P", &self.port.to_string()])
            .args(args);
        command
    }

    pub fn address(&self) -> String {
        format!("127.0.0.1:{}", self.port)
    }

    /// `adb connect SERIAL` through this server, waiting until it lists the phone.
    pub async fn connect(&self, serial: &str) {
        within(30, "adb connect", async {
            loop {
                let out = self
                    .adb(&["connect", serial])
                    .output()
                    .await
                    .expect("adb runs");
                let text = String::from_utf8_lossy(&out.stdout).into_owned();
                if text.contains("connected to") && !text.contains("failed") {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
        })
        .await;
    }

    /// `adb -s SERIAL shell COMMAND` through this server, returning stdout.
    pub async fn shell(&self, serial: &str, command: &str) -> String {
        let out = within(
            30,
            "adb shell",
            self.adb(&["-s", serial, "shell", command]).output(),
        )
        .await
        .expect("adb runs");
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// `adb -s SERIAL exec-out ARGS` through this server, returning stdout as bytes (a
    /// `screencap -p` PNG).
    pub async fn exec_out(&self, serial: &str, args: &[&str]) -> Vec<u8> {
        let mut all = vec!["-s", serial, "exec-out"];
        all.extend_from_slice(args);
        let out = within(30, "adb exec-out", self.adb(&all).output())
            .await
            .expect("adb runs");
        out.stdout
    }
}

impl Drop for AdbServer {
    fn drop(&mut self) {
        let _ = std::process::Command::new("adb")
            .env_clear()
            .envs(isolated_env(self.home.path(), self.port))
            .args(["-P", &self.port.to_string(), "kill-server"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
    }
}

/// Waits (60 s at most) until a bridge answers for the phone `serial` on `bus`.
pub async fn wait_for_device(bus: &Bus, serial: &str) {
    let device = mobileuse_protocol::DeviceSerial::new(serial).unwrap();
    let key = bus.keys().device_info(&device);
    within(60, "the bridge serving the phone", async {
        loop {
            let info = bus
                .query::<mobileuse_protocol::Heartbeat, mobileuse_protocol::DeviceInfo>(
                    &key,
                    mobileuse_protocol::Heartbeat {
                        seq: 0,
                        note: "test".into(),
                    },
                    Duration::from_secs(2),
                )
                .await;
            if info.is_ok() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    })
    .await;
}

/// A simulated phone process behind a private adb server, and a device bridge serving it.
pub struct PhoneRig {
    pub adb: AdbServer,
    pub serial: String,
    pub phone: Proc,
    pub bridge: Proc,
}

/// A device bridge for `serial` with a state directory of its own (the same one on a
/// restart, so its action ids survive it).
fn spawn_bridge(router: &Router, adb: &AdbServer, serial: &str) -> Proc {
    let state = std::env::temp_dir().join(format!(
        "mu-bridge-state-{}-{}",
        std::process::id(),
        serial.replace([':', '.'], "-")
    ));
    Proc::spawn(
        "mobileuse-device-bridge",
        &[
            "--connect",
            &router.endpoint,
            "--adb-server",
            &adb.address(),
            "--adb-connect",
            serial,
            "--state-dir",
            state.to_str().unwrap_or("."),
        ],
    )
}

/// The address a `mobileuse console` announces in its "console on http://..." line (also
/// when `up` prefixes it), without a token placeholder: `http://127.0.0.1:PORT/`.
pub fn console_url(line: &str) -> String {
    line.split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no console address in {line:?}"))
        .trim_end_matches("?token=...")
        .to_owned()
}

/// SIGKILL for a child process.
fn process_kill(pid: u32) -> bool {
    mobileuse_runtime::process::kill(pid)
}

impl PhoneRig {
    /// Starts simphone, the adb server and a bridge connected to `router`, and waits until
    /// the bridge publishes the phone.
    pub async fn start(router: &Router) -> PhoneRig {
        let adb = AdbServer::start().await;
        let serial = format!("127.0.0.1:{}", free_port());
        let mut phone = Proc::spawn("simphone", &["--listen", &serial]);
        phone.wait_for_line("listening", 20).await;
        let bridge = spawn_bridge(router, &adb, &serial);
        wait_for_device(&router.bus, &serial).await;
        PhoneRig {
            adb,
            serial,
            phone,
            bridge,
        }
    }

    /// SIGKILLs the device bridge and starts it again with the same flags and state
    /// directory, then waits until it serves the phone again.
    pub async fn restart_bridge(&mut self, router: &Router) {
        let _ = crate::process_kill(self.bridge.pid());
        let _ = within(10, "the bridge dies", self.bridge.child.wait()).await;
        self.bridge = spawn_bridge(router, &self.adb, &self.serial);
        wait_for_device(&router.bus, &self.serial).await;
    }

    /// The phone's app state (`simctl state`).
    pub async fn state(&self) -> serde_json::Value {
        let text = self.adb.shell(&self.serial, "simctl state").await;
        serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("simctl state is not JSON ({e}): {text}"))
    }
}

/// The plan-playing model server's responder (`mobileuse-plan-player`).
pub mod plan_player;

/// An image the model was sent as a `data:image/jpeg;base64,` URL: its width, height and RGB
/// pixels (read with `perception::encode::decode`, as a model server's libjpeg would). Panics with what was sent instead when it is no JPEG.
pub fn jpeg_sent(url: &str) -> (u32, u32, Vec<u8>) {
    let b64 = url
        .strip_prefix("data:image/jpeg;base64,")
        .unwrap_or_else(|| panic!("not a JPEG: {}", &url[..40.min(url.len())]));
    let bytes =
        base64::Engine::decode(&base64::engine::general_purpose::STANDARD, b64).expect("base64");
    let decoded = mobileuse_perception::encode::decode(&bytes).expect("a JPEG a model can read");
    let rgb = decoded
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (decoded.width, decoded.height, rgb)
}
