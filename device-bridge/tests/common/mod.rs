//! Test rig: a private adb server, simulated phones connected to it, a router-mode bus on
//! loopback and a bridge serving the phones. Every wait is bounded.
#![allow(dead_code)]

use std::process::Command;
use std::time::Duration;

use mobileuse_device_bridge::adb::AdbClient;
use mobileuse_device_bridge::BridgeConfig;
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionRequest, Bus, BusConfig, DeviceInfo, DeviceSerial,
    Frame, FrameRequest, Heartbeat, ImageFormat, InstanceId, Mode, Role, SettleOptions,
};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_test_support::{child_env, TempDir};
pub use mobileuse_test_support::{free_port, within};
use simphone::{SimPhone, SimPhoneConfig};

/// The deadline of one step of a test, in seconds.
pub const STEP_S: u64 = 30;
pub const STEP: Duration = Duration::from_secs(STEP_S);

/// A private adb server on its own port, with a home of its own, killed on drop.
pub struct AdbServer {
    pub port: u16,
    home: TempDir,
}

impl AdbServer {
    pub fn start() -> AdbServer {
        // Ports outside the emulator range and away from 5037.
        let port = loop {
            let p = free_port();
            if !(5550..=5590).contains(&p) && p != 5037 {
                break p;
            }
        };
        let server = AdbServer {
            port,
            home: TempDir::new("adb"),
        };
        server.start_again();
        server
    }

    /// `adb -P PORT ARGS` with a clean environment: the server it starts is this test's alone.
    fn adb(&self, args: &[&str]) -> Command {
        let mut command = Command::new("adb");
        command
            .env_clear()
            .envs(child_env(self.home.path()))
            .env("ANDROID_ADB_SERVER_PORT", self.port.to_string())
            .args(["-P", &self.port.to_string()])
            .args(args);
        command
    }

    pub fn start_again(&self) {
        let status = self
            .adb(&["start-server"])
            .output()
            .expect("run `adb start-server` (apt-get install adb)");
        assert!(
            status.status.success(),
            "adb start-server: {}",
            String::from_utf8_lossy(&status.stderr)
        );
    }

    pub fn kill(&self) {
        let _ = self.adb(&["kill-server"]).output();
    }

    pub fn address(&self) -> String {
        format!("127.0.0.1:{}", self.port)
    }

    pub fn client(&self) -> AdbClient {
        AdbClient::new(self.address())
    }
}

impl Drop for AdbServer {
    fn drop(&mut self) {
        self.kill();
    }
}

pub async fn phone() -> SimPhone {
    SimPhone::spawn(SimPhoneConfig::default())
        .await
        .expect("simphone")
}

/// A router bus and a client bus connected to it.
pub async fn buses(root: &str) -> (Bus, Bus) {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let router = BusConfig {
        mode: Mode::Router,
        connect: vec![],
        listen: vec![endpoint.clone()],
        zenoh_config: None,
        root: root.to_owned(),
        multicast_scouting: false,
        identity: None,
        secure_router: None,
    };
    let client = BusConfig {
        mode: Mode::Client,
        connect: vec![endpoint],
        listen: vec![],
        zenoh_config: None,
        root: root.to_owned(),
        multicast_scouting: false,
        identity: None,
        secure_router: None,
    };
    let bridge_bus = within(
        STEP_S,
        "router bus",
        Bus::open(
            &router,
            Role::DeviceBridge,
            InstanceId::new("bridge-test").unwrap(),
        ),
    )
    .await
    .expect("router");
    let cli = within(
        STEP_S,
        "client bus",
        Bus::open(&client, Role::Cli, InstanceId::new("cli-test").unwrap()),
    )
    .await
    .expect("client");
    (bridge_bus, cli)
}

/// A bridge serving `adb_connect` phones through `adb`.
pub struct Rig {
    pub adb: AdbServer,
    pub bus: Bus,
    pub shutdown: Shutdown,
    pub bridge: tokio::task::JoinHandle<anyhow::Result<()>>,
}

impl Rig {
    pub async fn start(
        root: &str,
        phones: &[&SimPhone],
        tweak: impl FnOnce(&mut BridgeConfig),
    ) -> Rig {
        let adb = AdbServer::start();
        let (bridge_bus, bus) = buses(root).await;
        let mut config = BridgeConfig {
            adb_server: adb.address(),
            adb_connect: phones.iter().map(|p| p.serial()).collect(),
            devices: phones.iter().map(|p| p.serial()).collect(),
            reconnect_interval_ms: 300,
            // Each rig remembers its own action ids (not the developer's bridge's).
            state_dir: std::env::temp_dir().join(format!(
                "mu-bridge-state-{root}-{}-{}",
                std::process::id(),
                adb.address().replace([':', '.'], "-")
            )),
            ..BridgeConfig::default()
        };
        tweak(&mut config);
        let shutdown = Shutdown::manual();
        let bridge = tokio::spawn(mobileuse_device_bridge::run(
            config,
            bridge_bus,
            shutdown.clone(),
        ));
        let rig = Rig {
            adb,
            bus,
            shutdown,
            bridge,
        };
        for p in phones {
            rig.wait_online(&p.serial()).await;
        }
        rig
    }

    /// Waits until the bridge answers the device's info query.
    pub async fn wait_online(&self, serial: &str) -> DeviceInfo {
        let serial = DeviceSerial::new(serial).unwrap();
        let key = self.bus.keys().device_info(&serial);
        within(60, "device online on the bus", async {
            loop {
                let reply = self
                    .bus
                    .query::<Heartbeat, DeviceInfo>(
                        &key,
                        Heartbeat {
                            seq: 0,
                            note: "test".into(),
                        },
                        Duration::from_secs(2),
                    )
                    .await;
                if let Ok(env) = reply {
                    return env.body;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        })
        .await
    }

    pub async fn act_with_id(
        &self,
        serial: &str,
        action_id: ActionId,
        action: Action,
    ) -> ActionOutcome {
        let serial = DeviceSerial::new(serial).unwrap();
        let request = ActionRequest {
            action_id,
            action,
            settle: SettleOptions {
                max_ms: 2000,
                interval_ms: 60,
            },
            then_encode: None,
        };
        self.bus
            .query::<ActionRequest, ActionOutcome>(&self.bus.keys().act(&serial), request, STEP)
            .await
            .expect("act reply")
            .body
    }

    pub async fn act(&self, serial: &str, action: Action) -> ActionOutcome {
        self.act_with_id(serial, ActionId::random(), action).await
    }

    pub async fn frame(
        &self,
        serial: &str,
        outcome: &ActionOutcome,
        format: ImageFormat,
        max_side: Option<u32>,
    ) -> Frame {
        let serial = DeviceSerial::new(serial).unwrap();
        let meta = outcome.frame_after.as_ref().expect("frame after");
        self.bus
            .query::<FrameRequest, Frame>(
                &self.bus.keys().frame(&serial, &meta.frame_id),
                FrameRequest {
                    format,
                    max_side,
                    quality: None,
                    size: None,
                },
                STEP,
            )
            .await
            .expect("frame reply")
            .body
    }

    pub async fn stop(self) {
        self.shutdown.trigger();
        let _ = within(STEP_S, "bridge stop", self.bridge).await;
    }
}

/// Centre of the view whose resource id ends with `id`, on the phone's current screen.
pub fn center_of(phone: &SimPhone, id: &str) -> mobileuse_protocol::Point {
    phone.with_phone(|p| {
        let layout = p.layout();
        let node = layout
            .app
            .find_id(id)
            .or_else(|| layout.system.iter().find_map(|n| n.find_id(id)))
            .unwrap_or_else(|| panic!("no view {id} on screen"));
        let (x, y) = node.bounds.center();
        mobileuse_protocol::Point { x, y }
    })
}

pub fn assert_executed(outcome: &ActionOutcome) {
    assert_eq!(
        outcome.status,
        mobileuse_protocol::ActionStatus::Executed,
        "{outcome:?}"
    );
    assert!(outcome.frame_after.is_some());
}
