//! Opening a store file and its schema: a fresh file gets the schema; an existing one is
//! checked (version, integrity) before anything is written to it.

use std::path::Path;

use rusqlite::{Connection, OpenFlags};

use super::{sql_error, KnowledgeStore, StoreError};

/// The schema this build reads and writes.
pub const SCHEMA_VERSION: i64 = 3;

const SCHEMA: &str = "
CREATE TABLE items (
    id INTEGER PRIMARY KEY,
    knowledge_id TEXT NOT NULL UNIQUE,
    app TEXT NOT NULL,
    text TEXT NOT NULL,
    source_run TEXT,
    created_at_ms INTEGER NOT NULL,
    seen INTEGER NOT NULL DEFAULT 1,
    instruction TEXT
);
CREATE INDEX items_app ON items(app);
CREATE VIRTUAL TABLE items_fts USING fts5(text, app, tokenize = 'porter unicode61');
";

impl KnowledgeStore {
    /// Opens the store at `path`, creating it (and its folder) when there is no file yet.
    /// An existing file is checked before anything is written to it.
    pub fn open(path: &Path) -> Result<KnowledgeStore, StoreError> {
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
            .map_err(|source| sql_error(path, source))?;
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
            // Schema 2 lacked the instruction a per-instruction tip was imported for.
            2 => {
                self.conn
                    .execute_batch(&format!(
                        "BEGIN; ALTER TABLE items ADD COLUMN instruction TEXT; \
                         PRAGMA user_version = {SCHEMA_VERSION}; COMMIT;"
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
}
