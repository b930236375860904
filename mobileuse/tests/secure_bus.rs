//! The secure profile against a real Zenoh router: certificates from `mobileuse secure init`,
//! mutual TLS, passwords and the access-control list written from `protocol::acl`, with one
//! session per identity on loopback.

use std::path::{Path, PathBuf};
use std::time::Duration;

use mobileuse_protocol::secure::{ClientIdentity, SecureError};
use mobileuse_protocol::{
    Action, ActionOutcome, ActionRequest, ActionStatus, Bus, BusConfig, BusError, DeviceSerial,
    ErrorCode, InstanceId, Mode, Role, ServiceError, TaskEvent, TaskEventKind,
};
use mobileuse_runtime::secure::{identity_dir, router_security, IdentityDir};
use mobileuse_test_support::{free_port, within};

/// The identity in `dir`, read as `--identity DIR` reads it.
fn load_identity(dir: &Path) -> Result<ClientIdentity, SecureError> {
    let dir = IdentityDir::new(dir);
    Ok(dir.client_identity(&dir.load()?))
}

fn temp_dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("mu-{name}-{}", uuid::Uuid::new_v4()))
}

struct Deployment {
    dir: PathBuf,
    port: u16,
    router: Bus,
}

impl Deployment {
    async fn start() -> Deployment {
        let dir = temp_dir("secure");
        let port = free_port();
        mobileuse::secure::init(&dir, &["127.0.0.1".into()], port, 30, "mobileuse")
            .expect("secure init");
        let config = BusConfig {
            mode: Mode::Router,
            connect: vec![],
            listen: vec![format!("tls/127.0.0.1:{port}")],
            secure_router: Some(router_security(&dir).expect("the router's files")),
            ..BusConfig::default()
        };
        let router = within(
            10,
            "secure router",
            Bus::open(&config, Role::Cli, InstanceId::new("router").unwrap()),
        )
        .await
        .expect("secure router opens");
        Deployment { dir, port, router }
    }

    fn identity(&self, name: &str) -> PathBuf {
        identity_dir(&self.dir, name).dir
    }

    async fn open_as(&self, identity: &Path, role: Role) -> Result<Bus, BusError> {
        let config = BusConfig {
            connect: vec![format!("tls/127.0.0.1:{}", self.port)],
            identity: Some(load_identity(identity)?),
            ..BusConfig::default()
        };
        within(
            20,
            "secure client",
            Bus::open_within(
                &config,
                role,
                InstanceId::random(),
                Some(Duration::from_secs(5)),
            ),
        )
        .await
    }

    async fn client(&self, name: &str, role: Role) -> Bus {
        self.open_as(&self.identity(name), role)
            .await
            .unwrap_or_else(|e| panic!("{name} opens: {e}"))
    }
}

impl Drop for Deployment {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A task event that says which step it is about: the real one says 1, forgeries 99.
fn event(step: u32) -> TaskEvent {
    TaskEvent {
        task_id: mobileuse_protocol::TaskId::new("t1").unwrap(),
        event: TaskEventKind::StepStarted { step },
    }
}

fn act_request() -> ActionRequest {
    ActionRequest {
        action_id: mobileuse_protocol::ActionId::random(),
        action: Action::Wait { time_ms: 1 },
        settle: Default::default(),
        then_encode: None,
    }
}

fn executed(request: ActionRequest) -> ActionOutcome {
    ActionOutcome {
        action_id: request.action_id,
        status: ActionStatus::Executed,
        frame_after: None,
        duplicate: false,
        execute_ms: 0,
        settle_ms: 0,
        settle: None,
    }
}

/// A device bridge identity serving `device/*/act` that counts what reaches it.
async fn fake_bridge(
    dep: &Deployment,
) -> (
    Bus,
    mobileuse_protocol::Service,
    tokio::sync::mpsc::UnboundedReceiver<String>,
) {
    let bridge = dep.client("device-bridge", Role::DeviceBridge).await;
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let key = bridge
        .keys()
        .act(&DeviceSerial::new("127.0.0.1:6520").unwrap());
    let service = bridge
        .serve::<ActionRequest, ActionOutcome, _, _>(&key, move |request| {
            let tx = tx.clone();
            async move {
                let _ = tx.send(request.sender.instance.to_string());
                Ok(executed(request.body))
            }
        })
        .await
        .expect("bridge serves act");
    (bridge, service, rx)
}

#[tokio::test(flavor = "multi_thread")]
async fn only_the_operator_and_admin_drive_a_phone() {
    let dep = Deployment::start().await;
    let (_bridge, _service, mut executed) = fake_bridge(&dep).await;
    let key = dep
        .router
        .keys()
        .act(&DeviceSerial::new("127.0.0.1:6520").unwrap());
    for name in ["operator", "admin"] {
        let bus = dep.client(name, Role::Operator).await;
        let reply = within(
            15,
            "allowed act",
            bus.query::<ActionRequest, ActionOutcome>(&key, act_request(), Duration::from_secs(5)),
        )
        .await;
        assert!(reply.is_ok(), "{name} may act: {reply:?}");
        assert!(
            executed.try_recv().is_ok(),
            "{name}'s act reached the bridge"
        );
    }
    for (name, role) in [
        ("monitor", Role::Cli),
        ("action-reflector", Role::ActionReflector),
        ("progressor", Role::Progressor),
        ("device-bridge", Role::DeviceBridge),
    ] {
        let bus = dep.client(name, role).await;
        let reply = within(
            15,
            "denied act",
            bus.query::<ActionRequest, ActionOutcome>(&key, act_request(), Duration::from_secs(2)),
        )
        .await;
        assert!(reply.is_err(), "{name} must not act");
        // Also the wildcard form the attack used.
        let wildcard = format!("{}/device/*/act", bus.keys().root());
        let _ = within(
            15,
            "denied wildcard act",
            bus.query::<ActionRequest, ActionOutcome>(
                &wildcard,
                act_request(),
                Duration::from_secs(2),
            ),
        )
        .await;
        tokio::time::sleep(Duration::from_millis(200)).await;
        assert!(
            executed.try_recv().is_err(),
            "{name}'s act must never reach the bridge"
        );
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn only_the_operator_writes_task_events_and_the_monitor_reads_them() {
    let dep = Deployment::start().await;
    let monitor = dep.client("monitor", Role::Cli).await;
    let key = monitor
        .keys()
        .task_event(&mobileuse_protocol::TaskId::new("t1").unwrap());
    let events = monitor.subscribe::<TaskEvent>(&key).await.unwrap();
    let operator = dep.client("operator", Role::Operator).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    for (name, role) in [
        ("monitor", Role::Cli),
        ("admin", Role::Operator),
        ("action-reflector", Role::Operator),
        ("explorer", Role::Operator),
    ] {
        let forger = dep.client(name, role).await;
        forger.publish(&key, event(99)).await.unwrap();
    }
    operator.publish(&key, event(1)).await.unwrap();
    let (_, first) = within(10, "the operator's event", events.recv())
        .await
        .expect("subscription open");
    let first = first.expect("decodes");
    assert_eq!(
        first.body.event,
        TaskEventKind::StepStarted { step: 1 },
        "a forged event arrived first"
    );
    let more = tokio::time::timeout(Duration::from_millis(500), events.recv()).await;
    assert!(more.is_err(), "no forged event may arrive");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_service_serves_only_its_own_role() {
    let dep = Deployment::start().await;
    let reflector = dep.client("action-reflector", Role::ActionReflector).await;
    let instance = InstanceId::new("operator-1").unwrap();
    let stolen = reflector.keys().service(Role::Operator, &instance);
    let _service = reflector
        .serve::<ActionRequest, ActionOutcome, _, _>(&stolen, |_| async {
            Err(ServiceError::new(ErrorCode::Internal, "impostor"))
        })
        .await
        .expect("declaring is local; the router drops it");
    let own = reflector.keys().service(Role::ActionReflector, &instance);
    let _own = reflector
        .serve::<ActionRequest, ActionOutcome, _, _>(&own, |request| async move {
            Ok(executed(request.body))
        })
        .await
        .unwrap();
    let admin = dep.client("admin", Role::Cli).await;
    let operator = dep.client("operator", Role::Operator).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let impostor = admin
        .query::<ActionRequest, ActionOutcome>(&stolen, act_request(), Duration::from_secs(2))
        .await;
    assert!(
        !matches!(&impostor, Err(mobileuse_protocol::QueryError::Service(e)) if e.message == "impostor"),
        "the reflector must not answer the operator's key: {impostor:?}"
    );
    let real = operator
        .query::<ActionRequest, ActionOutcome>(&own, act_request(), Duration::from_secs(5))
        .await;
    assert!(
        real.is_ok(),
        "the operator reaches the reflector's own key: {real:?}"
    );
}

async fn assert_refused(dep: &Deployment, identity: Option<&Path>, what: &str) {
    let started = std::time::Instant::now();
    let config = BusConfig {
        connect: vec![if identity.is_some() {
            format!("tls/127.0.0.1:{}", dep.port)
        } else {
            format!("tcp/127.0.0.1:{}", dep.port)
        }],
        identity: identity.map(|dir| load_identity(dir).expect("a readable identity")),
        ..BusConfig::default()
    };
    let result = within(
        20,
        what,
        Bus::open_within(
            &config,
            Role::Cli,
            InstanceId::random(),
            Some(Duration::from_secs(8)),
        ),
    )
    .await;
    match result {
        Err(BusError::Auth(message)) => {
            let text = BusError::Auth(message).to_string();
            assert!(
                text.starts_with("authentication failed: "),
                "{what}: {text}"
            );
            assert!(
                started.elapsed() < Duration::from_secs(8),
                "{what}: refused only after the wait"
            );
        }
        Err(other) => panic!("{what}: expected an authentication failure, got {other}"),
        Ok(_) => panic!("{what}: the router let it in"),
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_credentials_are_refused_with_a_clear_error() {
    let dep = Deployment::start().await;

    assert_refused(&dep, None, "no credentials").await;

    let wrong = temp_dir("wrong-password");
    copy_dir(&dep.identity("admin"), &wrong);
    let file = wrong.join("identity.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let password_line = text.lines().find(|l| l.starts_with("password")).unwrap();
    std::fs::write(&file, text.replace(password_line, "password = \"guessed\"")).unwrap();
    assert_refused(&dep, Some(&wrong), "wrong password").await;

    let other = temp_dir("other-ca");
    mobileuse::secure::init(&other, &["127.0.0.1".into()], dep.port, 30, "mobileuse").unwrap();
    assert_refused(&dep, Some(&identity_dir(&other, "admin").dir), "another CA").await;

    let past = time::OffsetDateTime::now_utc() - time::Duration::days(1);
    mobileuse::secure::rotate(&dep.dir, "monitor", past).unwrap();
    let expired = dep.open_as(&dep.identity("monitor"), Role::Cli).await;
    match expired {
        Err(BusError::Auth(message)) => assert!(message.contains("expired"), "{message}"),
        Err(other) => panic!("expired: {other}"),
        Ok(_) => panic!("an expired certificate got in"),
    }

    // The genuine identity still gets in.
    dep.client("admin", Role::Cli).await;
    let _ = std::fs::remove_dir_all(&wrong);
    let _ = std::fs::remove_dir_all(&other);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_command_gives_up_after_its_wait_when_no_router_runs() {
    let config = BusConfig {
        connect: vec![format!("tcp/127.0.0.1:{}", free_port())],
        ..BusConfig::default()
    };
    let started = std::time::Instant::now();
    let result = Bus::open_within(
        &config,
        Role::Cli,
        InstanceId::random(),
        Some(Duration::from_secs(2)),
    )
    .await;
    let elapsed = started.elapsed();
    match result {
        Err(BusError::Unreachable(message)) => {
            assert!(message.contains("mobileuse up"), "{message}")
        }
        Err(other) => panic!("expected unreachable, got {other}"),
        Ok(_) => panic!("no router runs"),
    }
    assert!(elapsed < Duration::from_secs(6), "waited {elapsed:?}");
}
