//! The bridge's main loop: follow the adb server's device list (`track-devices`), bring each
//! online phone onto the bus and take it off when it goes, keep `adb connect`ing the
//! configured network phones, and survive adb server restarts by reconnecting with backoff.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use mobileuse_protocol::{Bus, DeviceInfo, DeviceSerial, DeviceState};
use mobileuse_runtime::shutdown::Shutdown;
use tracing::{debug, info, warn, Instrument};

use crate::adb::{AdbClient, AdbState, DeviceEntry};
use crate::config::BridgeConfig;
use crate::device::Device;
use crate::lease::Leases;
use crate::once::OnceTable;
use crate::once_log::OnceLog;
use crate::serve;

/// A device being brought up or served.
struct Served {
    task: tokio::task::JoinHandle<()>,
    info: Arc<Mutex<Option<DeviceInfo>>>,
}

impl Drop for Served {
    fn drop(&mut self) {
        self.task.abort();
    }
}

pub struct Bridge {
    config: Arc<BridgeConfig>,
    bus: Bus,
    adb: AdbClient,
    once: Arc<OnceTable>,
    leases: Arc<Leases>,
    served: HashMap<String, Served>,
    online: Arc<Mutex<HashSet<String>>>,
}

impl Bridge {
    pub fn new(config: BridgeConfig, bus: Bus) -> Bridge {
        let adb = AdbClient::new(config.adb_server.clone());
        let once = match OnceLog::open(&config.state_dir, config.remembered_actions) {
            Ok(log) => {
                info!(path = %log.path().display(), "action ids kept across restarts");
                OnceTable::with_log(config.remembered_actions, log)
            }
            Err(e) => {
                warn!("{e}; action ids are kept in memory only, so a restart forgets them");
                OnceTable::new(config.remembered_actions)
            }
        };
        let once = Arc::new(once);
        Bridge {
            config: Arc::new(config),
            bus,
            adb,
            once,
            leases: Arc::default(),
            served: HashMap::new(),
            online: Arc::new(Mutex::new(HashSet::new())),
        }
    }

    /// Runs until `shutdown`.
    pub async fn run(mut self, shutdown: Shutdown) -> anyhow::Result<()> {
        info!(adb_server = %self.config.adb_server, "device bridge starting");
        let connector = (!self.config.adb_connect.is_empty()).then(|| {
            tokio::spawn(keep_connected(
                self.adb.clone(),
                self.config.clone(),
                self.online.clone(),
            ))
        });
        let mut backoff = Duration::from_millis(100);
        let mut failures = 0u32;
        let mut warn_at = 1u32;
        loop {
            let tracker = tokio::select! {
                () = shutdown.wait() => break,
                t = self.adb.track_devices(self.config.command_timeout()) => t,
            };
            let mut tracker = match tracker {
                Ok(t) => {
                    if failures > 0 {
                        info!("adb server at {} is back", self.config.adb_server);
                    }
                    failures = 0;
                    warn_at = 1;
                    backoff = Duration::from_millis(100);
                    t
                }
                Err(e) => {
                    failures += 1;
                    if failures >= warn_at {
                        warn!("{e}; retrying");
                        warn_at = failures + 20;
                    }
                    tokio::select! {
                        () = shutdown.wait() => break,
                        () = tokio::time::sleep(backoff) => {}
                    }
                    backoff = (backoff * 2).min(self.config.reconnect_interval());
                    continue;
                }
            };
            loop {
                let list = tokio::select! {
                    () = shutdown.wait() => break,
                    list = tracker.next() => list,
                };
                match list {
                    Ok(list) => self.reconcile(&list).await,
                    Err(e) => {
                        warn!("lost the adb server's device list ({e}); every device is off the bus until it is back");
                        self.reconcile(&[]).await;
                        break;
                    }
                }
            }
            if shutdown.is_triggered() {
                break;
            }
        }
        if let Some(c) = connector {
            c.abort();
        }
        let serials: Vec<String> = self.served.keys().cloned().collect();
        for serial in serials {
            self.remove(&serial).await;
        }
        Ok(())
    }

    async fn reconcile(&mut self, list: &[DeviceEntry]) {
        let online: HashSet<String> = list
            .iter()
            .filter(|d| d.state == AdbState::Device)
            .map(|d| d.serial.clone())
            .collect();
        debug!(?online, "device list");
        *self.online.lock().unwrap_or_else(PoisonError::into_inner) = online.clone();
        let gone: Vec<String> = self
            .served
            .keys()
            .filter(|s| !online.contains(*s))
            .cloned()
            .collect();
        for serial in gone {
            self.remove(&serial).await;
        }
        for serial in online {
            if self.served.contains_key(&serial) || !self.config.serves(&serial) {
                continue;
            }
            match DeviceSerial::new(serial.clone()) {
                Ok(id) => {
                    let served = self.spawn_device(id);
                    self.served.insert(serial, served);
                }
                Err(e) => warn!("cannot serve device {serial:?}: {e}"),
            }
        }
    }

    async fn remove(&mut self, serial: &str) {
        let Some(served) = self.served.remove(serial) else {
            return;
        };
        let last = served
            .info
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        drop(served);
        info!(device = serial, "device gone; off the bus");
        if let Some(mut info) = last {
            info.state = DeviceState::Offline;
            let key = self.bus.keys().device_info(&info.serial);
            if let Err(e) = self.bus.publish(&key, info).await {
                debug!("cannot publish offline state: {e}");
            }
        }
    }

    fn spawn_device(&self, serial: DeviceSerial) -> Served {
        let info = Arc::new(Mutex::new(None));
        let slot = info.clone();
        let adb = self.adb.clone();
        let config = self.config.clone();
        let once = self.once.clone();
        let leases = self.leases.clone();
        let bus = self.bus.clone();
        let span = tracing::info_span!("device", device = %serial);
        let task = tokio::spawn(
            async move {
                let mut backoff = Duration::from_millis(200);
                let device = loop {
                    match Device::probe(
                        adb.clone(),
                        serial.clone(),
                        config.clone(),
                        once.clone(),
                        bus.sender().instance.clone(),
                    )
                    .await
                    {
                        Ok(d) => break Arc::new(d),
                        Err(e) => {
                            warn!(
                                "cannot read the device yet ({e}); retrying in {} ms",
                                backoff.as_millis()
                            );
                            tokio::time::sleep(backoff).await;
                            backoff = (backoff * 2).min(Duration::from_secs(5));
                        }
                    }
                };
                let presence = match serve::present(&bus, device.clone(), leases.clone()).await {
                    Ok(p) => p,
                    Err(e) => {
                        warn!("cannot put the device on the bus: {e}");
                        return;
                    }
                };
                let info = device.info();
                info!(
                    model = %info.model,
                    screen = %format!("{}x{}", info.screen.width, info.screen.height),
                    apps = info.apps.len(),
                    capture = %info.capture_method,
                    "device online"
                );
                *slot.lock().unwrap_or_else(PoisonError::into_inner) = Some(info);
                // Serve until this task is aborted (the device went away or the bridge stops).
                let _presence = presence;
                std::future::pending::<()>().await;
            }
            .instrument(span),
        );
        Served { task, info }
    }
}

/// `adb connect`s every configured address that is not online, now and every
/// `reconnect_interval_ms`.
async fn keep_connected(
    adb: AdbClient,
    config: Arc<BridgeConfig>,
    online: Arc<Mutex<HashSet<String>>>,
) {
    let mut reported: HashSet<String> = HashSet::new();
    loop {
        for address in &config.adb_connect {
            let is_online = online
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .contains(address);
            if is_online {
                reported.remove(address);
                continue;
            }
            match adb.connect_device(address, config.command_timeout()).await {
                Ok(message) => {
                    debug!(%address, "{message}");
                    reported.remove(address);
                }
                Err(e) => {
                    if reported.insert(address.clone()) {
                        warn!(%address, "adb connect failed: {e}; retrying every {} ms", config.reconnect_interval_ms);
                    }
                }
            }
        }
        tokio::time::sleep(config.reconnect_interval()).await;
    }
}
