//! Writing and reading items: adding one (or merging it into a near-duplicate of the same
//! app), listing, fetching and removing.

use std::collections::BTreeSet;

use mobileuse_protocol::codec::now_ms;
use mobileuse_protocol::{KnowledgeId, KnowledgeItem};
use rusqlite::{params, OptionalExtension};

use super::{sql_error, KnowledgeStore, StoreError};
use crate::apps;

/// Two texts of one app whose token sets overlap at least this much are one item.
pub const DUPLICATE_JACCARD: f64 = 0.8;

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

/// The normalized token set of a text, for duplicate detection.
pub(super) fn token_set(text: &str) -> BTreeSet<String> {
    apps::tokens(text).into_iter().collect()
}

pub(super) fn jaccard(a: &BTreeSet<String>, b: &BTreeSet<String>) -> f64 {
    if a.is_empty() && b.is_empty() {
        return 1.0;
    }
    let inter = a.intersection(b).count() as f64;
    let union = a.union(b).count() as f64;
    inter / union
}

/// An item to add: what it says, where it came from, and for a per-instruction tip the
/// instruction it was written for.
#[derive(Debug, Clone, Copy)]
pub(super) struct NewItem<'a> {
    pub app: &'a str,
    pub text: &'a str,
    pub source_run: Option<&'a str>,
    pub created_at_ms: u64,
    pub instruction: Option<&'a str>,
}

impl KnowledgeStore {
    /// Adds one item, or merges it into a near-duplicate of the same app.
    pub fn add(
        &mut self,
        app: &str,
        text: &str,
        source_run: Option<&str>,
    ) -> Result<Added, StoreError> {
        self.add_at(NewItem {
            app,
            text,
            source_run,
            created_at_ms: now_ms(),
            instruction: None,
        })
    }

    /// [`KnowledgeStore::add`] with the item's time given (an import keeps its own) and,
    /// for a per-instruction tip, the instruction it was written for.
    pub(super) fn add_at(&mut self, new: NewItem<'_>) -> Result<Added, StoreError> {
        let app = apps::canonical_app(new.app);
        let text = new.text.trim();
        let (source_run, created_at_ms, instruction) =
            (new.source_run, new.created_at_ms, new.instruction);
        let words = token_set(text);
        if let Some(existing) = self
            .items_of(&app)?
            .into_iter()
            .find(|item| jaccard(&token_set(&item.text), &words) >= DUPLICATE_JACCARD)
        {
            self.conn
                .execute(
                    "UPDATE items SET seen = seen + 1, instruction = coalesce(instruction, ?2)
                     WHERE knowledge_id = ?1",
                    params![existing.knowledge_id.as_str(), instruction],
                )
                .map_err(|e| self.sql(e))?;
            return Ok(Added::Merged(existing));
        }
        let knowledge_id = self.insert(NewItem {
            app: &app,
            text,
            ..new
        })?;
        Ok(Added::New(KnowledgeItem {
            knowledge_id,
            app,
            text: text.to_owned(),
            source_run: source_run.map(str::to_owned),
            created_at_ms,
        }))
    }

    /// Inserts a new item and its full-text row in one transaction; returns its id.
    fn insert(&mut self, new: NewItem<'_>) -> Result<KnowledgeId, StoreError> {
        let NewItem {
            app,
            text,
            source_run,
            created_at_ms,
            instruction,
        } = new;
        let path = &self.path;
        let sql = |source| sql_error(path, source);
        let tx = self.conn.transaction().map_err(sql)?;
        let next: i64 = tx
            .query_row("SELECT coalesce(max(id), 0) + 1 FROM items", [], |r| {
                r.get(0)
            })
            .map_err(sql)?;
        let knowledge_id =
            KnowledgeId::new(format!("kn-{next}")).map_err(|e| StoreError::Json(e.to_string()))?;
        tx.execute(
            "INSERT INTO items (id, knowledge_id, app, text, source_run, created_at_ms, instruction)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![
                next,
                knowledge_id.as_str(),
                app,
                text,
                source_run,
                created_at_ms as i64,
                instruction
            ],
        )
        .map_err(sql)?;
        tx.execute(
            "INSERT INTO items_fts (rowid, text, app) VALUES (?1, ?2, ?3)",
            params![next, text, app],
        )
        .map_err(sql)?;
        tx.commit().map_err(sql)?;
        Ok(knowledge_id)
    }

    pub(super) fn item_of_row(row: &rusqlite::Row<'_>) -> rusqlite::Result<KnowledgeItem> {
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

    /// Every item with the instruction of a per-instruction tip, oldest first.
    pub(super) fn list_with_instructions(&self) -> Result<Vec<super::ExportItem>, StoreError> {
        let mut stmt = self
            .conn
            .prepare("SELECT * FROM items ORDER BY id")
            .map_err(|e| self.sql(e))?;
        let rows = stmt
            .query_map([], |row| {
                Ok(super::ExportItem {
                    item: Self::item_of_row(row)?,
                    instruction: row.get("instruction")?,
                })
            })
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.sql(e))
    }

    /// The per-instruction tips, with their instruction.
    pub(super) fn tips(&self) -> Result<Vec<(String, KnowledgeItem)>, StoreError> {
        let mut stmt = self
            .conn
            .prepare("SELECT * FROM items WHERE instruction IS NOT NULL ORDER BY id")
            .map_err(|e| self.sql(e))?;
        let rows = stmt
            .query_map([], |row| {
                Ok((row.get("instruction")?, Self::item_of_row(row)?))
            })
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.sql(e))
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

    pub(super) fn items_of(&self, app: &str) -> Result<Vec<KnowledgeItem>, StoreError> {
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
}
