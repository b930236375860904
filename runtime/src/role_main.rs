//! The whole `main` of a role process: [`role_main`] parses the role's flags and the common
//! ones, builds the Tokio runtime and hands over to [`crate::start`]. A role crate implements
//! [`RoleArgs`] for its flags; its `main.rs` is one call.

use std::fmt::Debug;
use std::future::Future;

use clap::{CommandFactory, FromArgMatches};
use mobileuse_protocol::{Bus, Role};

use crate::config::{print_common, Common, CommonArgs};
use crate::shutdown::Shutdown;

/// The flags of one role process, and what the shared `main` needs to run it.
pub trait RoleArgs: clap::Args + Sized {
    /// The role's settings, resolved from its flags and its table of the TOML file.
    type Config: Debug;
    /// What the binary does, the first line of its `--help`.
    const ABOUT: &'static str;

    /// The role this process plays (a reflector's depends on `--role`).
    fn role(&self) -> Role;

    /// The name of the role's table in the TOML file (`[operator]`).
    fn table(&self) -> &'static str {
        self.role().as_str()
    }

    /// The role's settings: flag > environment variable > its TOML table > default.
    fn resolve(&self, common: &Common) -> anyhow::Result<Self::Config>;

    /// `--print-config`: the common settings, then the role's table (secrets masked).
    fn print_config(&self, common: &Common, config: &Self::Config) -> String {
        format!("{}\n[{}]\n{config:#?}", print_common(common), self.table())
    }

    /// The role's work, until `shutdown`.
    fn run(
        config: Self::Config,
        bus: Bus,
        shutdown: Shutdown,
    ) -> impl Future<Output = anyhow::Result<()>>;
}

/// A role's flags next to the common ones.
#[derive(Debug, clap::Parser)]
#[command(version)]
struct RoleCli<A: clap::Args> {
    #[command(flatten)]
    role: A,
    #[command(flatten)]
    common: CommonArgs,
}

/// The `main` of a role process: flags (a usage error exits as clap does), then
/// [`crate::start`] on a multi-threaded Tokio runtime.
pub fn role_main<A: RoleArgs>() -> anyhow::Result<()> {
    crate::memory::keep_freed_buffers();
    let binary = std::env::args()
        .next()
        .and_then(|path| {
            std::path::Path::new(&path)
                .file_name()
                .map(|name| name.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "mobileuse-role".to_owned());
    let matches = RoleCli::<A>::command()
        .display_name(binary)
        .about(A::ABOUT)
        .get_matches();
    let cli = RoleCli::<A>::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    let args = cli.role;
    runtime.block_on(crate::start(
        args.role(),
        &cli.common,
        |common| args.resolve(common),
        |common, config| args.print_config(common, config),
        A::run,
    ))
}
