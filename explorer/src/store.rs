//! The knowledge store: one SQLite file (bundled SQLite, FTS5) of knowledge items.
//!
//! - Items carry an app, a text, the run that found them and a time. Adding an item whose
//!   normalized text is a near-duplicate of one the same app already has (token Jaccard
//!   >= [`DUPLICATE_JACCARD`]) merges it into that item instead (its `seen` count grows).
//! - [`KnowledgeStore::search`]: retrieval by instruction, ranked by FTS5's bm25, with the
//!   app the instruction names or implies ([`crate::apps`]) ranked first.
//! - The schema version sits in `PRAGMA user_version`. A file from another schema, or one
//!   that is not a SQLite database, is refused with an error that says what to do, and is
//!   never written to.
//! - Import and export as JSON: our own item list, and the reference implementation's
//!   shapes `{"App": "knowledge text"}` and `{"instruction": ["tip", ...]}`.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use mobileuse_protocol::{KnowledgeId, KnowledgeItem, ScoredKnowledge};
use rusqlite::{params, Connection, OpenFlags, OptionalExtension};
use serde::{Deserialize, Serialize};

use crate::apps;

/// The schema this build reads and writes.
pub const SCHEMA_VERSION: i64 = 2;
/// Two texts of one app whose token sets overlap at least this much are one item.
pub const DUPLICATE_JACCARD: f64 = 0.8;

const SCHEMA: &str = "
CREATE TABLE items (
    id INTEGER PRIMARY KEY,
    knowledge_id TEXT NOT NULL UNIQUE,
    app TEXT NOT NULL,
    text TEXT NOT NULL,
    source_run TEXT,
    created_at_ms INTEGER NOT NULL,
    seen INTEGER NOT NULL DEFAULT 1
);
CREATE INDEX items_app ON items(app);
CREATE VIRTUAL TABLE items_fts USING fts5(text, app, tokenize = 'porter unicode61');
";

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error(
        "{path} is not a knowledge store ({detail}); the file was left as it is. Move it aside \
         (e.g. `mv {path} {path}.bad`) to start an empty store, or pass another --knowledge-db"
    )]
    Corrupt { path: PathBuf, detail: String },
    #[error(
        "{path} holds knowledge store schema {found}, but this build reads schema {expected}; \
         the file was left as it is. Export it with the mobileuse version that wrote it \
         (`mobileuse knowledge export`), move it aside, and import the export into a new store"
    )]
    OldSchema {
        path: PathBuf,
        found: i64,
        expected: i64,
    },
    #[error(
        "{path} holds knowledge store schema {found}, newer than this build's {expected}; \
         upgrade mobileuse, or pass another --knowledge-db"
    )]
    NewerSchema {
        path: PathBuf,
        found: i64,
        expected: i64,
    },
    #[error("knowledge store {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("knowledge store {path}: {source}")]
    Sqlite {
        path: PathBuf,
        #[source]
        source: rusqlite::Error,
    },
    #[error("cannot read the knowledge JSON: {0}")]
    Json(String),
}

/// What [`KnowledgeStore::add`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Added {
    New(KnowledgeItem),
    /// A near-duplicate of this existing item; nothing new was stored.
    Merged(KnowledgeItem),
}

impl Added {
    pub fn item(&self) -> &KnowledgeItem {
        match self {
            Added::New(item) | Added::Merged(item) => item,
        }
    }
}

/// One open store file. Blocking: call it from `spawn_blocking` in async code.
#[derive(Debug)]
pub struct KnowledgeStore {
    conn: Connection,
    path: PathBuf,
}

/// The default store path: `$XDG_DATA_HOME/mobileuse/knowledge.sqlite` (or
/// `~/.local/share/...`).
pub fn default_path() -> PathBuf {
    let data = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
        .unwrap_or_else(|| PathBuf::from("."));
    data.join("mobileuse/knowledge.sqlite")
}

fn now_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as u64)
        .unwrap_or(0)
}

/// The normalized token set of a text, for duplicate detection.
fn token_set(text: &str) -> std::collections::BTreeSet<String> {
    apps::tokens(text).into_iter().collect()
}

fn jaccard(a: &std::collections::BTreeSet<String>, b: &std::collections::BTreeSet<String>) -> f64 {
    if a.is_empty() && b.is_empty() {
        return 1.0;
    }
    let inter = a.intersection(b).count() as f64;
    let union = a.union(b).count() as f64;
    inter / union
}

/// Words too common to help a full-text match.
const STOPWORDS: &[&str] = &[
    "a", "an", "the", "and", "or", "to", "of", "in", "on", "for", "with", "at", "by", "from", "is",
    "it", "its", "be", "as", "that", "this", "my", "me", "i", "you", "your", "then", "please",
    "called", "named", "new", "set", "make", "open", "app", "all", "into", "up",
];

/// The most distinct words a search matches on. An instruction is a sentence or two; a
/// longer text adds little to the ranking, and each word costs FTS5 a term lookup.
pub const MAX_MATCH_WORDS: usize = 64;

/// An FTS5 query matching any meaningful word of `text` (each word quoted, so nothing in
/// it is FTS syntax), each word once and at most [`MAX_MATCH_WORDS`] of them, in order;
/// `None` when no word is left.
fn match_expression(text: &str) -> Option<String> {
    let mut seen = std::collections::HashSet::new();
    let words: Vec<String> = apps::tokens(text)
        .into_iter()
        .filter(|t| t.len() > 1 && !STOPWORDS.contains(&t.as_str()))
        .filter(|t| seen.insert(t.clone()))
        .take(MAX_MATCH_WORDS)
        .map(|t| format!("\"{t}\""))
        .collect();
    (!words.is_empty()).then(|| words.join(" OR "))
}

impl KnowledgeStore {
    /// Opens the store at `path`, creating it (and its folder) when there is no file yet.
    /// An existing file is checked before anything is written to it.
    pub fn open(path: &Path) -> Result<KnowledgeStore, StoreError> {
        let sql = |source| StoreError::Sqlite {
            path: path.to_owned(),
            source,
        };
        let fresh = match std::fs::metadata(path) {
            Ok(meta) => meta.len() == 0,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
            Err(source) => {
                return Err(StoreError::Io {
                    path: path.to_owned(),
                    source,
                })
            }
        };
        if fresh {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|source| StoreError::Io {
                    path: dir.to_owned(),
                    source,
                })?;
            }
        }
        let flags = if fresh {
            OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_CREATE
        } else {
            OpenFlags::SQLITE_OPEN_READ_WRITE
        };
        let conn = Connection::open_with_flags(path, flags | OpenFlags::SQLITE_OPEN_NO_MUTEX)
            .map_err(sql)?;
        let store = KnowledgeStore {
            conn,
            path: path.to_owned(),
        };
        store.check_or_create()?;
        Ok(store)
    }

    fn check_or_create(&self) -> Result<(), StoreError> {
        let corrupt = |e: rusqlite::Error| StoreError::Corrupt {
            path: self.path.clone(),
            detail: e.to_string(),
        };
        // Reading the header and the schema writes nothing; a file that is not a database
        // fails here.
        let version: i64 = self
            .conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(corrupt)?;
        let tables: i64 = self
            .conn
            .query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))
            .map_err(corrupt)?;
        match version {
            0 if tables == 0 => {
                self.conn
                    .execute_batch(&format!(
                        "BEGIN; {SCHEMA} PRAGMA user_version = {SCHEMA_VERSION}; COMMIT;"
                    ))
                    .map_err(|source| self.sql(source))?;
            }
            v if v == SCHEMA_VERSION => {
                let ok: String = self
                    .conn
                    .query_row("PRAGMA quick_check", [], |r| r.get(0))
                    .map_err(corrupt)?;
                if ok != "ok" {
                    return Err(StoreError::Corrupt {
                        path: self.path.clone(),
                        detail: ok,
                    });
                }
            }
            v if v > SCHEMA_VERSION => {
                return Err(StoreError::NewerSchema {
                    path: self.path.clone(),
                    found: v,
                    expected: SCHEMA_VERSION,
                })
            }
            v => {
                return Err(StoreError::OldSchema {
                    path: self.path.clone(),
                    found: v,
                    expected: SCHEMA_VERSION,
                })
            }
        }
        self.conn
            .busy_timeout(std::time::Duration::from_secs(5))
            .map_err(|source| self.sql(source))?;
        Ok(())
    }

    fn sql(&self, source: rusqlite::Error) -> StoreError {
        StoreError::Sqlite {
            path: self.path.clone(),
            source,
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Adds one item, or merges it into a near-duplicate of the same app.
    pub fn add(
        &mut self,
        app: &str,
        text: &str,
        source_run: Option<&str>,
    ) -> Result<Added, StoreError> {
        self.add_at(app, text, source_run, now_ms())
    }

    fn add_at(
        &mut self,
        app: &str,
        text: &str,
        source_run: Option<&str>,
        created_at_ms: u64,
    ) -> Result<Added, StoreError> {
        let app = apps::canonical_app(app);
        let text = text.trim();
        let words = token_set(text);
        if let Some(existing) = self
            .items_of(&app)?
            .into_iter()
            .find(|item| jaccard(&token_set(&item.text), &words) >= DUPLICATE_JACCARD)
        {
            self.conn
                .execute(
                    "UPDATE items SET seen = seen + 1 WHERE knowledge_id = ?1",
                    params![existing.knowledge_id.as_str()],
                )
                .map_err(|e| self.sql(e))?;
            return Ok(Added::Merged(existing));
        }
        let tx = self
            .conn
            .transaction()
            .map_err(|source| StoreError::Sqlite {
                path: self.path.clone(),
                source,
            })?;
        let next: i64 = tx
            .query_row("SELECT coalesce(max(id), 0) + 1 FROM items", [], |r| {
                r.get(0)
            })
            .map_err(|source| StoreError::Sqlite {
                path: self.path.clone(),
                source,
            })?;
        let knowledge_id =
            KnowledgeId::new(format!("kn-{next}")).map_err(|e| StoreError::Json(e.to_string()))?;
        let run = |r: Result<usize, rusqlite::Error>| {
            r.map_err(|source| StoreError::Sqlite {
                path: self.path.clone(),
                source,
            })
        };
        run(tx.execute(
            "INSERT INTO items (id, knowledge_id, app, text, source_run, created_at_ms)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![
                next,
                knowledge_id.as_str(),
                app,
                text,
                source_run,
                created_at_ms as i64
            ],
        ))?;
        run(tx.execute(
            "INSERT INTO items_fts (rowid, text, app) VALUES (?1, ?2, ?3)",
            params![next, text, app],
        ))?;
        tx.commit().map_err(|source| StoreError::Sqlite {
            path: self.path.clone(),
            source,
        })?;
        Ok(Added::New(KnowledgeItem {
            knowledge_id,
            app,
            text: text.to_owned(),
            source_run: source_run.map(str::to_owned),
            created_at_ms,
        }))
    }

    fn item_of_row(row: &rusqlite::Row<'_>) -> rusqlite::Result<KnowledgeItem> {
        let id: String = row.get("knowledge_id")?;
        let created: i64 = row.get("created_at_ms")?;
        Ok(KnowledgeItem {
            knowledge_id: KnowledgeId::new(id).map_err(|e| {
                rusqlite::Error::FromSqlConversionFailure(
                    0,
                    rusqlite::types::Type::Text,
                    Box::new(e),
                )
            })?,
            app: row.get("app")?,
            text: row.get("text")?,
            source_run: row.get("source_run")?,
            created_at_ms: created.max(0) as u64,
        })
    }

    fn select(
        &self,
        sql: &str,
        args: &[&dyn rusqlite::ToSql],
    ) -> Result<Vec<KnowledgeItem>, StoreError> {
        let mut stmt = self.conn.prepare(sql).map_err(|e| self.sql(e))?;
        let rows = stmt
            .query_map(args, Self::item_of_row)
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.sql(e))
    }

    /// Every item, oldest first; only `app`'s when given.
    pub fn list(&self, app: Option<&str>) -> Result<Vec<KnowledgeItem>, StoreError> {
        match app {
            Some(app) => self.items_of(&apps::canonical_app(app)),
            None => self.select("SELECT * FROM items ORDER BY id", &[]),
        }
    }

    fn items_of(&self, app: &str) -> Result<Vec<KnowledgeItem>, StoreError> {
        self.select(
            "SELECT * FROM items WHERE app = ?1 COLLATE NOCASE ORDER BY id",
            &[&app],
        )
    }

    pub fn get(&self, knowledge_id: &KnowledgeId) -> Result<Option<KnowledgeItem>, StoreError> {
        self.conn
            .query_row(
                "SELECT * FROM items WHERE knowledge_id = ?1",
                params![knowledge_id.as_str()],
                Self::item_of_row,
            )
            .optional()
            .map_err(|e| self.sql(e))
    }

    /// The apps the store has items for.
    pub fn apps(&self) -> Result<Vec<String>, StoreError> {
        let mut stmt = self
            .conn
            .prepare("SELECT DISTINCT app FROM items ORDER BY app")
            .map_err(|e| self.sql(e))?;
        let rows = stmt
            .query_map([], |r| r.get::<_, String>(0))
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.sql(e))
    }

    /// The items most relevant to `instruction`, best first, at most `limit`.
    ///
    /// Ranking: items of the app given in `app` or named or implied by the instruction come
    /// first (the first-named app before the others; with none named, the app whose items
    /// match best), then by bm25 relevance (the score is
    /// bm25 negated, so higher is better). Items of that app that match no word still
    /// qualify (with score 0), so a task in an app gets that app's knowledge.
    pub fn search(
        &self,
        instruction: &str,
        app: Option<&str>,
        limit: usize,
    ) -> Result<Vec<ScoredKnowledge>, StoreError> {
        let known = self.apps()?;
        let mut wanted: Vec<String> = Vec::new();
        if let Some(app) = app.filter(|a| !a.trim().is_empty()) {
            wanted.push(apps::canonical_app(app));
        }
        for implied in apps::apps_in(instruction, &known) {
            if !wanted.iter().any(|w| w.eq_ignore_ascii_case(&implied)) {
                wanted.push(implied);
            }
        }
        let mut scored: Vec<ScoredKnowledge> = Vec::new();
        if let Some(expression) = match_expression(instruction) {
            let mut stmt = self
                .conn
                .prepare(
                    "SELECT items.*, bm25(items_fts, 1.0, 0.5) AS rank FROM items_fts
                     JOIN items ON items.id = items_fts.rowid
                     WHERE items_fts MATCH ?1 ORDER BY rank LIMIT 200",
                )
                .map_err(|e| self.sql(e))?;
            let rows = stmt
                .query_map(params![expression], |row| {
                    let rank: f64 = row.get("rank")?;
                    Ok(ScoredKnowledge {
                        item: Self::item_of_row(row)?,
                        score: -rank,
                    })
                })
                .map_err(|e| self.sql(e))?;
            for row in rows {
                scored.push(row.map_err(|e| self.sql(e))?);
            }
        }
        if wanted.is_empty() {
            // No app named or implied by a word: the app whose items match best is the one
            // the instruction is about.
            let mut by_app: Vec<(String, f64)> = Vec::new();
            for hit in scored.iter().take(10) {
                match by_app.iter_mut().find(|(a, _)| *a == hit.item.app) {
                    Some((_, total)) => *total += hit.score,
                    None => by_app.push((hit.item.app.clone(), hit.score)),
                }
            }
            if let Some((app, _)) = by_app.into_iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
                wanted.push(app);
            }
        }
        for app in &wanted {
            for item in self.items_of(app)? {
                if !scored
                    .iter()
                    .any(|s| s.item.knowledge_id == item.knowledge_id)
                {
                    scored.push(ScoredKnowledge { item, score: 0.0 });
                }
            }
        }
        let app_rank = |item: &KnowledgeItem| {
            wanted
                .iter()
                .position(|w| w.eq_ignore_ascii_case(&item.app))
                .unwrap_or(wanted.len())
        };
        scored.sort_by(|a, b| {
            app_rank(&a.item)
                .cmp(&app_rank(&b.item))
                .then(b.score.total_cmp(&a.score))
                .then(a.item.created_at_ms.cmp(&b.item.created_at_ms))
        });
        scored.truncate(limit);
        Ok(scored)
    }

    /// Removes one item; false when there was none.
    pub fn remove(&mut self, knowledge_id: &KnowledgeId) -> Result<bool, StoreError> {
        let Some(id) = self
            .conn
            .query_row(
                "SELECT id FROM items WHERE knowledge_id = ?1",
                params![knowledge_id.as_str()],
                |r| r.get::<_, i64>(0),
            )
            .optional()
            .map_err(|e| self.sql(e))?
        else {
            return Ok(false);
        };
        self.conn
            .execute_batch(&format!(
                "BEGIN; DELETE FROM items WHERE id = {id}; DELETE FROM items_fts WHERE rowid = {id}; COMMIT;"
            ))
            .map_err(|e| self.sql(e))?;
        Ok(true)
    }

    /// Imports JSON in any of the accepted shapes (see [`ImportFile`]); returns what was
    /// added or merged, in order.
    pub fn import_json(&mut self, json: &str, source: &str) -> Result<Vec<Added>, StoreError> {
        let entries = parse_import(json)?;
        let mut added = Vec::with_capacity(entries.len());
        for entry in entries {
            let run = entry
                .source_run
                .clone()
                .unwrap_or_else(|| source.to_owned());
            let result = match entry.created_at_ms {
                Some(at) => self.add_at(&entry.app, &entry.text, Some(&run), at)?,
                None => self.add(&entry.app, &entry.text, Some(&run))?,
            };
            added.push(result);
        }
        Ok(added)
    }

    /// Every item as our own JSON export (an [`ExportFile`]).
    pub fn export_json(&self) -> Result<String, StoreError> {
        let export = ExportFile {
            schema: SCHEMA_VERSION,
            items: self.list(None)?,
        };
        serde_json::to_string_pretty(&export).map_err(|e| StoreError::Json(e.to_string()))
    }
}

/// Our own export: every item with its id, app, text, run and time.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExportFile {
    pub schema: i64,
    pub items: Vec<KnowledgeItem>,
}

/// One item to import.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportEntry {
    pub app: String,
    pub text: String,
    pub source_run: Option<String>,
    pub created_at_ms: Option<u64>,
}

#[derive(Deserialize)]
struct LooseItem {
    app: String,
    text: String,
    #[serde(default)]
    source_run: Option<String>,
    #[serde(default)]
    created_at_ms: Option<u64>,
}

/// Reads the accepted import shapes:
/// - our export `{"schema": N, "items": [{"app", "text", ...}]}` or a bare item list;
/// - `{"App": "knowledge text"}` (one text per app, the reference implementation's app
///   knowledge; a list of texts is accepted too);
/// - `{"instruction": ["tip", ...]}` (the reference implementation's per-instruction tips):
///   a key that names no app is an instruction, and its tips go to the app it implies, or
///   to `General` when it implies none.
pub fn parse_import(json: &str) -> Result<Vec<ImportEntry>, StoreError> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| StoreError::Json(e.to_string()))?;
    let loose = |v: serde_json::Value| -> Result<Vec<ImportEntry>, StoreError> {
        let items: Vec<LooseItem> =
            serde_json::from_value(v).map_err(|e| StoreError::Json(format!("items: {e}")))?;
        Ok(items
            .into_iter()
            .map(|i| ImportEntry {
                app: i.app,
                text: i.text,
                source_run: i.source_run,
                created_at_ms: i.created_at_ms,
            })
            .collect())
    };
    match value {
        serde_json::Value::Array(_) => loose(value),
        serde_json::Value::Object(map) if map.contains_key("items") => {
            let items = map.get("items").cloned().unwrap_or_default();
            loose(items)
        }
        serde_json::Value::Object(map) => {
            let mut out = Vec::new();
            for (key, value) in map {
                let texts: Vec<String> = match value {
                    serde_json::Value::String(s) => vec![s],
                    serde_json::Value::Array(list) => list
                        .into_iter()
                        .map(|v| match v {
                            serde_json::Value::String(s) => Ok(s),
                            other => Err(StoreError::Json(format!(
                                "\"{key}\": expected text, found {other}"
                            ))),
                        })
                        .collect::<Result<_, _>>()?,
                    other => {
                        return Err(StoreError::Json(format!(
                            "\"{key}\": expected a text or a list of texts, found {other}"
                        )))
                    }
                };
                let app = if apps::tokens(&key).len() <= 3 {
                    apps::canonical_app(&key)
                } else {
                    apps::apps_in(&key, &[])
                        .into_iter()
                        .next()
                        .unwrap_or_else(|| "General".to_owned())
                };
                for text in texts {
                    // A reference app-knowledge text may hold several facts, one per line.
                    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
                        let line = line.trim_start_matches(['-', '*', ' ']).trim();
                        if !line.is_empty() {
                            out.push(ImportEntry {
                                app: app.clone(),
                                text: line.to_owned(),
                                source_run: None,
                                created_at_ms: None,
                            });
                        }
                    }
                }
            }
            Ok(out)
        }
        other => Err(StoreError::Json(format!(
            "expected an object or a list, found {other}"
        ))),
    }
}

#[cfg(test)]
mod tests {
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
}
