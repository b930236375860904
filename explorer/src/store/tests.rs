//! The store's tests: persistence and merging, schema refusals, import shapes, search time.

use std::path::PathBuf;

use mobileuse_protocol::codec::now_ms;
use rusqlite::Connection;

use super::search::match_expression;
use super::*;

pub(crate) fn temp_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "mobileuse-store-{name}-{}-{}",
        std::process::id(),
        now_ms()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("knowledge.sqlite")
}

#[test]
fn the_longest_instruction_is_searched_quickly() {
    let path = temp_path("long");
    let mut store = KnowledgeStore::open(&path).unwrap();
    for i in 0..50 {
        store
            .add("Notes", &format!("Tip {i}: word{i} is in the menu"), None)
            .unwrap();
    }
    // As long as a KnowledgeQuery may carry, every word different.
    let mut instruction = String::from("create a note with word7 ");
    let mut i = 0;
    while instruction.len() < mobileuse_protocol::limits::MAX_INSTRUCTION_CHARS - 16 {
        instruction.push_str(&format!("filler{i} "));
        i += 1;
    }
    assert!(
        match_expression(&instruction)
            .unwrap()
            .matches(" OR ")
            .count()
            < MAX_MATCH_WORDS
    );
    let started = std::time::Instant::now();
    let found = store.search(&instruction, None, 5).unwrap();
    assert!(
        started.elapsed() < std::time::Duration::from_secs(1),
        "{:?}",
        started.elapsed()
    );
    assert!(found[0].item.text.contains("word7"), "{found:?}");
}

#[test]
fn items_persist_and_near_duplicates_merge() {
    let path = temp_path("merge");
    {
        let mut store = KnowledgeStore::open(&path).unwrap();
        let a = store
            .add(
                "notes",
                "New notes are created with the + button at the bottom right.",
                Some("run-1"),
            )
            .unwrap();
        assert!(matches!(a, Added::New(_)));
        assert_eq!(a.item().app, "Notes");
        let b = store
            .add(
                "Notes",
                "new notes are created with the + button at the bottom right",
                Some("run-2"),
            )
            .unwrap();
        assert_eq!(b, Added::Merged(a.item().clone()));
        let c = store
            .add(
                "Clock",
                "New notes are created with the + button at the bottom right.",
                None,
            )
            .unwrap();
        assert!(
            matches!(c, Added::New(_)),
            "another app's item is not a duplicate"
        );
        let d = store
            .add(
                "Notes",
                "A note is deleted from its menu in the top bar.",
                None,
            )
            .unwrap();
        assert!(matches!(d, Added::New(_)));
    }
    let store = KnowledgeStore::open(&path).unwrap();
    let all = store.list(None).unwrap();
    assert_eq!(all.len(), 3);
    assert_eq!(all[0].source_run.as_deref(), Some("run-1"));
    assert_eq!(store.list(Some("notes")).unwrap().len(), 2);
}

#[test]
fn an_older_schema_is_refused_and_left_unchanged() {
    let path = temp_path("old");
    {
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch(
            "CREATE TABLE knowledge (app TEXT, text TEXT);
             INSERT INTO knowledge VALUES ('Notes', 'old fact');
             PRAGMA user_version = 1;",
        )
        .unwrap();
    }
    let before = std::fs::read(&path).unwrap();
    let err = KnowledgeStore::open(&path).unwrap_err();
    assert!(
        matches!(err, StoreError::OldSchema { found: 1, .. }),
        "{err}"
    );
    let message = err.to_string();
    assert!(
        message.contains("schema 1") && message.contains("export"),
        "{message}"
    );
    assert!(message.contains("left as it is"), "{message}");
    assert_eq!(
        std::fs::read(&path).unwrap(),
        before,
        "the file is unchanged"
    );
}

#[test]
fn a_corrupt_file_is_refused_and_left_unchanged() {
    let path = temp_path("corrupt");
    let garbage: Vec<u8> = (0..8192u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    std::fs::write(&path, &garbage).unwrap();
    let err = KnowledgeStore::open(&path).unwrap_err();
    assert!(matches!(err, StoreError::Corrupt { .. }), "{err}");
    let message = err.to_string();
    assert!(
        message.contains("not a knowledge store") && message.contains("mv "),
        "{message}"
    );
    assert_eq!(
        std::fs::read(&path).unwrap(),
        garbage,
        "the file is unchanged"
    );
    let dir = path.parent().unwrap();
    let files: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().collect();
    assert_eq!(files.len(), 1, "no journal or WAL file was left: {files:?}");
}

#[test]
fn a_newer_schema_says_upgrade() {
    let path = temp_path("newer");
    {
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch("CREATE TABLE x (a); PRAGMA user_version = 99;")
            .unwrap();
    }
    let err = KnowledgeStore::open(&path).unwrap_err();
    assert!(err.to_string().contains("upgrade mobileuse"), "{err}");
}

#[test]
fn the_reference_shapes_import() {
    let path = temp_path("import");
    let mut store = KnowledgeStore::open(&path).unwrap();
    let added = store
        .import_json(
            r#"{"Clock": "Alarms are on the Alarm tab.\nThe + button adds an alarm.",
                "Create a note called Groceries": ["Tap + to start a note.", "Save is at the top right."]}"#,
            "import",
        )
        .unwrap();
    assert_eq!(added.len(), 4);
    let clock = store.list(Some("Clock")).unwrap();
    assert_eq!(clock.len(), 2);
    assert_eq!(store.list(Some("Notes")).unwrap().len(), 2);
    // Our own export round-trips into a fresh store.
    let json = store.export_json().unwrap();
    let other_path = temp_path("import2");
    let mut other = KnowledgeStore::open(&other_path).unwrap();
    other.import_json(&json, "import").unwrap();
    assert_eq!(other.list(None).unwrap(), store.list(None).unwrap());
}

#[test]
fn per_instruction_tips_keep_their_instruction_and_come_first_for_a_similar_one() {
    // The reference keys its tips by instruction and retrieves them for similar ones.
    let path = temp_path("tips");
    let mut store = KnowledgeStore::open(&path).unwrap();
    store
        .add(
            "Notes",
            "The note list has a search field at the top.",
            None,
        )
        .unwrap();
    let tips = r#"{"Create a note titled Shopping with bread and butter":
        ["Tap the title field before typing the title.", "Save with the check mark."]}"#;
    store.import_json(tips, "test").unwrap();
    let found = store
        .search("Create a note titled Groceries with milk and eggs", None, 5)
        .unwrap();
    assert_eq!(
        found[0].item.text,
        "Tap the title field before typing the title."
    );
    assert_eq!(found[1].item.text, "Save with the check mark.");
    assert!(found[0].score >= search::TIP_LIKENESS);
    let unrelated = store
        .search("Turn on Bluetooth in Settings", None, 5)
        .unwrap();
    assert!(unrelated
        .iter()
        .all(|s| !s.item.text.contains("title field")));
    // The instruction survives export and import.
    let export = store.export_json().unwrap();
    assert!(export.contains("Create a note titled Shopping"), "{export}");
    let copy_path = temp_path("tips-copy");
    let mut copy = KnowledgeStore::open(&copy_path).unwrap();
    copy.import_json(&export, "copy").unwrap();
    let again = copy
        .search("Create a note titled Groceries with milk and eggs", None, 1)
        .unwrap();
    assert_eq!(
        again[0].item.text,
        "Tap the title field before typing the title."
    );
}

#[test]
fn a_schema_2_store_gains_the_instruction_column() {
    let path = temp_path("schema2");
    {
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch(
            "CREATE TABLE items (id INTEGER PRIMARY KEY, knowledge_id TEXT NOT NULL UNIQUE,
                app TEXT NOT NULL, text TEXT NOT NULL, source_run TEXT,
                created_at_ms INTEGER NOT NULL, seen INTEGER NOT NULL DEFAULT 1);
             CREATE INDEX items_app ON items(app);
             CREATE VIRTUAL TABLE items_fts USING fts5(text, app, tokenize = 'porter unicode61');
             INSERT INTO items VALUES (1, 'kn-1', 'Clock', 'Alarms are on the Alarm tab.', NULL, 1, 1);
             INSERT INTO items_fts (rowid, text, app) VALUES (1, 'Alarms are on the Alarm tab.', 'Clock');
             PRAGMA user_version = 2;",
        )
        .unwrap();
    }
    let mut store = KnowledgeStore::open(&path).unwrap();
    assert_eq!(store.list(None).unwrap().len(), 1, "nothing lost");
    store
        .import_json(
            r#"{"Set an alarm for seven in the morning": ["Use the + button."]}"#,
            "t",
        )
        .unwrap();
    let version: i64 = Connection::open(&path)
        .unwrap()
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .unwrap();
    assert_eq!(version, SCHEMA_VERSION);
}
