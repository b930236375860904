//! A Python client (`eclipse-zenoh` + `msgpack`, in the virtualenv `deploy/setup-dev.sh`
//! makes) subscribes while the Rust side publishes one message of every kind, and decodes
//! each by field name, exactly as the Rust monitor does.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use mobileuse_e2e::{client_config, within, Router};
use mobileuse_protocol::{decode_dynamic, samples};
use mobileuse_test_support::{child_env, TempDir};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::Command;

fn venv_python() -> PathBuf {
    let python = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing: run `deploy/setup-dev.sh` once to create the Python virtualenv",
        python.display()
    );
    python
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn python_reads_every_kind_by_field_name() {
    let router = Router::start().await;
    let samples = samples::all();
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/reader.py");
    let home = TempDir::new("python-reader");
    let mut child = Command::new(venv_python())
        .env_clear()
        .envs(child_env(home.path()))
        .arg(script)
        .args([&router.endpoint, "wire/**", &samples.len().to_string()])
        .stdout(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("python starts");
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let ready = within(30, "python reader ready", lines.next_line())
        .await
        .unwrap();
    assert_eq!(ready.as_deref(), Some("ready"));

    // Publish under a test root so the samples' own keys stay distinct and valid. The
    // samples are encoded already: a raw Zenoh session puts their bytes as they are.
    let raw = client_config(&router.endpoint)
        .zenoh_config()
        .expect("a Zenoh config");
    let publisher = within(10, "raw session", async { zenoh::open(raw).await })
        .await
        .expect("a raw session");
    tokio::time::sleep(Duration::from_millis(300)).await; // subscription propagation
    for (i, sample) in samples.iter().enumerate() {
        let key = format!("wire/{i}/{}", sample.key.replace("mobileuse/", ""));
        publisher
            .put(key, sample.bytes.clone())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .await
            .unwrap();
    }

    let mut decoded = BTreeMap::new();
    within(30, "python decodes every sample", async {
        while decoded.len() < samples.len() {
            let line = lines.next_line().await.unwrap().expect("python output");
            let value: serde_json::Value = serde_json::from_str(&line).unwrap();
            assert!(value.get("error").is_none(), "python: {line}");
            decoded.insert(value["kind"].as_str().unwrap().to_owned(), value);
        }
    })
    .await;

    for sample in &samples {
        let py = &decoded[sample.kind];
        let rust = decode_dynamic(&sample.bytes).unwrap();
        assert_eq!(
            py["body"], rust.body,
            "{}: Python and Rust read the same fields",
            sample.kind
        );
        assert_eq!(py["sender"]["role"], rust.sender.role.as_str());
        assert_eq!(py["sent_at_ms"], rust.sent_at_ms);
    }
    assert_eq!(decoded["task.step"]["checks"]["action"], "click");
    assert_eq!(decoded["task.step"]["checks"]["x"], 540);
    assert_eq!(decoded["device.frame"]["checks"]["png_magic"], "PNG");
    assert_eq!(decoded["device.info"]["checks"]["screen_width"], 1080);
    assert_eq!(decoded["reflect.record"]["checks"]["verdict"], "no_change");
    assert_eq!(decoded["task.request"]["checks"]["theta"], -0.001);
    assert_eq!(decoded["task.status.reply"]["checks"]["state"], "finished");
    assert_eq!(decoded["task.status.reply"]["checks"]["outcome"], "success");
    let _ = within(10, "python exits", child.wait()).await;
}
