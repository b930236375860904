//! Golden bytes: the encoding of one message of every kind is pinned in
//! `tests/golden/{kind}.hex`. A change in field names, order or types fails here; when the
//! change is intended (and the schema version says so), regenerate with
//! `MOBILEUSE_UPDATE_GOLDEN=1 cargo test -p mobileuse-protocol --test golden`.

use std::collections::BTreeSet;
use std::path::PathBuf;

use mobileuse_protocol::{decode_dynamic, samples, ALL_KINDS};

fn golden_path(kind: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{kind}.hex"))
}

#[test]
fn every_kind_has_a_sample() {
    let sampled: BTreeSet<&str> = samples::all().iter().map(|s| s.kind).collect();
    let all: BTreeSet<&str> = ALL_KINDS.iter().copied().collect();
    assert_eq!(sampled, all, "add a sample for every message kind");
}

#[test]
fn encodings_match_golden_files() {
    let update = std::env::var_os("MOBILEUSE_UPDATE_GOLDEN").is_some();
    let mut mismatched = Vec::new();
    for sample in samples::all() {
        let path = golden_path(sample.kind);
        let hex = hex::encode(&sample.bytes);
        if update {
            std::fs::write(&path, format!("{hex}\n")).unwrap();
            continue;
        }
        let expected = std::fs::read_to_string(&path)
            .unwrap_or_else(|_| panic!("{} missing; see this file's doc", path.display()));
        if expected.trim() != hex {
            mismatched.push(sample.kind);
        }
    }
    assert!(
        mismatched.is_empty(),
        "wire format changed for {mismatched:?}"
    );
}

#[test]
fn golden_bytes_decode_with_named_fields() {
    for sample in samples::all() {
        let env = decode_dynamic(&sample.bytes).unwrap();
        assert_eq!(env.kind, sample.kind);
        assert_eq!(env.sender.instance.as_str(), "golden-1");
        assert!(
            env.body.is_object(),
            "{} body is a map with named fields",
            sample.kind
        );
    }
    // Spot checks that the bytes hold field names, not positions.
    let step = samples::all()
        .into_iter()
        .find(|s| s.kind == "task.step")
        .unwrap();
    let body = decode_dynamic(&step.bytes).unwrap().body;
    assert_eq!(body["action"]["action"], "click");
    assert_eq!(body["action"]["coordinate"]["x"], 540);
    assert_eq!(body["execution"]["status"], "executed");
}
