//! The one tracing setup of every binary: `RUST_LOG` through `EnvFilter` (default `info`,
//! noisy dependencies capped at `warn`, Zenoh's connection-retry chatter at `error`), to
//! stderr, text or JSON lines.

use tracing_subscriber::EnvFilter;

const NOISY: &[&str] = &[
    "zenoh",
    "zenoh_transport",
    "zenoh_link_tcp",
    "hyper",
    "reqwest",
    "rustls",
];

/// Zenoh modules that log each connection retry at WARN.
const RETRY_NOISE: &[&str] = &[
    "zenoh::net::runtime::orchestrator",
    "zenoh_transport::unicast::manager",
];

/// Installs the global subscriber. Safe to call twice (the second call does nothing).
pub fn init(json: bool) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        let mut filter = EnvFilter::new("info");
        for krate in NOISY {
            filter =
                filter.add_directive(format!("{krate}=warn").parse().expect("valid directive"));
        }
        // Zenoh warns on every failed connection attempt; our own bus code says once what
        // is wrong and what to do (router not up, or credentials refused).
        for quiet in RETRY_NOISE {
            filter =
                filter.add_directive(format!("{quiet}=error").parse().expect("valid directive"));
        }
        filter
    });
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = if json {
        builder.json().try_init()
    } else {
        builder.try_init()
    };
}
