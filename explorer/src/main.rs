//! `mobileuse-explorer`: the Explorer and the knowledge service as a process of its own.

fn main() -> anyhow::Result<()> {
    mobileuse_runtime::role_main::<mobileuse_explorer::ExplorerArgs>()
}
