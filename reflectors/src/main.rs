//! `mobileuse-reflector`: one reflector (action, trajectory or global) as a process of its own.

fn main() -> anyhow::Result<()> {
    mobileuse_runtime::role_main::<mobileuse_reflectors::ReflectorArgs>()
}
