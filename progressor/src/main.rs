//! `mobileuse-progressor`: the Progressor as a process of its own.

fn main() -> anyhow::Result<()> {
    mobileuse_runtime::role_main::<mobileuse_progressor::ProgressorArgs>()
}
