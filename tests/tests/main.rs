//! The multi-process end-to-end tests: real binaries, a real Zenoh router on loopback, the
//! real adb server and simulated phones. One module per area, all in one test binary (see
//! `Cargo.toml`); `cargo nextest run -p mobileuse-e2e -E 'test(/^secure_e2e::/)'` runs one.

mod act_spelling;
mod bounded_e2e;
mod cancel_e2e;
mod cli_e2e;
mod console_e2e;
mod demo_e2e;
mod doctor_e2e;
mod eval_e2e;
mod explore_e2e;
mod families_e2e;
mod models_check;
mod operator_e2e;
mod python_reader;
mod record_e2e;
mod reflection_e2e;
mod secure_e2e;
mod stack;
mod unforgeable_e2e;
mod worker_pool;
