//! Opening the bus: a Zenoh session retried until the router is up, so processes start in
//! any order, and told apart from a router that is up but refuses this process.

use std::time::{Duration, Instant};

use tracing::{debug, warn};

use super::{Bus, BusConfig, BusError, Mode};
use crate::codec::{self, Sender};
use crate::ids::InstanceId;
use crate::keys::Keys;
use crate::role::Role;

impl Bus {
    /// Opens the bus. A peer or client retries with backoff until the router answers (race
    /// it against a shutdown signal: it does not give up on its own, except when the router
    /// refuses it, see [`Bus::open_within`]); a router fails at once when it cannot listen.
    pub async fn open(
        config: &BusConfig,
        role: Role,
        instance: InstanceId,
    ) -> Result<Bus, BusError> {
        Bus::open_within(config, role, instance, None).await
    }

    /// Like [`Bus::open`], giving up after `wait` (command-line tools) with an error that says
    /// how to start a router. A router that is reachable but refuses the session twice in a
    /// row (missing or wrong credentials, a certificate from another CA or an expired one) is
    /// [`BusError::Auth`] at once, whatever `wait` is: retrying would not help.
    pub async fn open_within(
        config: &BusConfig,
        role: Role,
        instance: InstanceId,
        wait: Option<Duration>,
    ) -> Result<Bus, BusError> {
        let keys = Keys::new(&config.root)?;
        let zconfig = config.zenoh_config()?;
        let started = Instant::now();
        let mut delay = Duration::from_millis(100);
        let mut attempt = 0u32;
        let mut refused = 0u32;
        let session = loop {
            attempt += 1;
            let error = match zenoh::open(zconfig.clone()).await {
                Ok(session) => break session,
                Err(e) => e,
            };
            // A router that cannot listen will not do better by waiting.
            if config.mode == Mode::Router {
                return Err(BusError::Zenoh(format!(
                    "cannot start a router listening on {:?}: {error}",
                    config.listen
                )));
            }
            if any_reachable(&config.connect).await {
                refused += 1;
                if refused >= 2 {
                    return Err(BusError::Auth(refusal_advice(config)));
                }
                tokio::time::sleep(Duration::from_millis(200)).await;
                continue;
            }
            refused = 0;
            if let Some(wait) = wait.filter(|wait| started.elapsed() >= *wait) {
                return Err(unreachable(config, wait));
            }
            // Zenoh's own error names its source files; keep it for debugging.
            debug!(connect = ?config.connect, "zenoh open failed: {error}");
            // A command line tool says it once, when it gives up; a role says it now and then
            // while it keeps trying.
            if wait.is_none() && (attempt == 1 || attempt.is_multiple_of(10)) {
                warn!(
                    connect = ?config.connect,
                    "cannot reach the Zenoh router yet; retrying. Is the router running \
                     (`mobileuse up` or `docker compose up router`) and is --connect right?"
                );
            }
            // A command line tool gives up on time: it never sleeps past its wait.
            let left = wait.map_or(delay, |wait| wait.saturating_sub(started.elapsed()));
            tokio::time::sleep(delay.min(left)).await;
            delay = (delay * 2).min(Duration::from_secs(2));
        };
        debug!(zid = %session.zid(), mode = config.mode.as_str(), "bus open");
        Ok(Bus {
            session,
            keys,
            sender: Sender { role, instance },
            client: config.mode == Mode::Client,
        })
    }

    /// Closes the session, waiting at most a second for Zenoh to say goodbye to the router.
    /// Every clone of this bus (and every [`Bus::as_role`] of it) is closed with it.
    pub async fn close(self) {
        let _ = tokio::time::timeout(Duration::from_secs(1), self.session.close()).await;
    }
}

/// What a command-line tool is told when no router answered within `wait`.
fn unreachable(config: &BusConfig, wait: Duration) -> BusError {
    BusError::Unreachable(format!(
        "no Zenoh router answered at {} within {} s; start one (`mobileuse up` for a whole \
         local stack, `mobileuse router`, or `docker compose -f deploy/compose.yaml up \
         router`) or point --connect at the one you run",
        config.connect.join(", "),
        wait.as_secs()
    ))
}

/// Whether any `tcp/` or `tls/` endpoint accepts a TCP connection (a router is there).
async fn any_reachable(endpoints: &[String]) -> bool {
    for endpoint in endpoints {
        let Some(address) = endpoint
            .strip_prefix("tcp/")
            .or_else(|| endpoint.strip_prefix("tls/"))
        else {
            continue;
        };
        let address = address.split(['#', '?']).next().unwrap_or(address);
        let connect = tokio::net::TcpStream::connect(address.to_owned());
        if let Ok(Ok(_)) = tokio::time::timeout(Duration::from_secs(1), connect).await {
            return true;
        }
    }
    false
}

/// What to tell a process whose router is up but refuses its session.
fn refusal_advice(config: &BusConfig) -> String {
    let at = config.connect.join(", ");
    let Some(identity) = &config.identity else {
        return format!(
            "the router at {at} is up but refused this process, which has no credentials; \
             it runs the secure profile: pass --identity DIR/identities/NAME (or set \
             MOBILEUSE_IDENTITY) with a directory made by `mobileuse secure init`"
        );
    };
    let name = &identity.name;
    let now_s = codec::now_ms() / 1000;
    if identity.not_after_s <= now_s {
        return format!(
            "the router at {at} refused identity {name}: its certificate expired {} s ago; \
             make a new one with `mobileuse secure rotate DIR {name}`",
            now_s - identity.not_after_s
        );
    }
    format!(
        "the router at {at} is up but refused identity {name} ({}); check that the identity \
         was made by the same `mobileuse secure init` as the router (same CA), that its \
         password matches the router's passwords.txt, and that the router's host name is one \
         its certificate names",
        identity.dir.display()
    )
}
