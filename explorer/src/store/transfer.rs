//! JSON import and export: our own item list, and the reference implementation's
//! `{"App": "knowledge text"}` and `{"instruction": ["tip", ...]}`.

use mobileuse_protocol::KnowledgeItem;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::{Added, KnowledgeStore, StoreError, SCHEMA_VERSION};
use crate::apps;

impl KnowledgeStore {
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
            let result = self.add_at(super::items::NewItem {
                app: &entry.app,
                text: &entry.text,
                source_run: Some(&run),
                created_at_ms: entry
                    .created_at_ms
                    .unwrap_or_else(mobileuse_protocol::codec::now_ms),
                instruction: entry.instruction.as_deref(),
            })?;
            added.push(result);
        }
        Ok(added)
    }

    /// Every item as our own JSON export (an [`ExportFile`]).
    pub fn export_json(&self) -> Result<String, StoreError> {
        let export = ExportFile {
            schema: SCHEMA_VERSION,
            items: self.list_with_instructions()?,
        };
        serde_json::to_string_pretty(&export).map_err(|e| StoreError::Json(e.to_string()))
    }
}

/// Our own export: every item with its id, app, text, run and time, and the instruction of
/// a per-instruction tip.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExportFile {
    pub schema: i64,
    pub items: Vec<ExportItem>,
}

/// One exported item.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExportItem {
    #[serde(flatten)]
    pub item: KnowledgeItem,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instruction: Option<String>,
}

/// One item to import.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportEntry {
    pub app: String,
    pub text: String,
    pub source_run: Option<String>,
    pub created_at_ms: Option<u64>,
    /// For a per-instruction tip, the instruction it was written for (retrieved for
    /// similar instructions).
    pub instruction: Option<String>,
}

#[derive(Deserialize)]
struct LooseItem {
    app: String,
    text: String,
    #[serde(default)]
    source_run: Option<String>,
    #[serde(default)]
    created_at_ms: Option<u64>,
    #[serde(default)]
    instruction: Option<String>,
}

/// Reads the accepted import shapes:
/// - our export `{"schema": N, "items": [{"app", "text", ...}]}` or a bare item list;
/// - `{"App": "knowledge text"}` (one text per app, the reference implementation's app
///   knowledge; a list of texts is accepted too);
/// - `{"instruction": ["tip", ...]}` (the reference implementation's per-instruction tips):
///   a key that names no app is an instruction, and its tips go to the app it implies, or
///   to `General` when it implies none, keeping the instruction so that retrieval finds
///   them for similar instructions.
pub fn parse_import(json: &str) -> Result<Vec<ImportEntry>, StoreError> {
    let value: Value = serde_json::from_str(json).map_err(|e| StoreError::Json(e.to_string()))?;
    match value {
        Value::Array(_) => item_list(value),
        Value::Object(map) if map.contains_key("items") => {
            let items = map.get("items").cloned().unwrap_or_default();
            item_list(items)
        }
        Value::Object(map) => reference_shapes(map),
        other => Err(StoreError::Json(format!(
            "expected an object or a list, found {other}"
        ))),
    }
}

/// A list of `{"app", "text", ...}` items (our export's `items`).
fn item_list(value: Value) -> Result<Vec<ImportEntry>, StoreError> {
    let items: Vec<LooseItem> =
        serde_json::from_value(value).map_err(|e| StoreError::Json(format!("items: {e}")))?;
    Ok(items
        .into_iter()
        .map(|i| ImportEntry {
            app: i.app,
            text: i.text,
            source_run: i.source_run,
            created_at_ms: i.created_at_ms,
            instruction: i.instruction,
        })
        .collect())
}

/// `{"App": "text"}` and `{"instruction": ["tip", ...]}`: one entry per non-empty line.
fn reference_shapes(map: Map<String, Value>) -> Result<Vec<ImportEntry>, StoreError> {
    let mut out = Vec::new();
    for (key, value) in map {
        let texts = texts_of(&key, value)?;
        let is_instruction = apps::tokens(&key).len() > 3;
        let app = if is_instruction {
            apps::apps_in(&key, &[])
                .into_iter()
                .next()
                .unwrap_or_else(|| "General".to_owned())
        } else {
            apps::canonical_app(&key)
        };
        let instruction = is_instruction.then(|| key.trim().to_owned());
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
                        instruction: instruction.clone(),
                    });
                }
            }
        }
    }
    Ok(out)
}

/// The texts under `key`: one text, or a list of texts.
fn texts_of(key: &str, value: Value) -> Result<Vec<String>, StoreError> {
    match value {
        Value::String(s) => Ok(vec![s]),
        Value::Array(list) => list
            .into_iter()
            .map(|v| match v {
                Value::String(s) => Ok(s),
                other => Err(StoreError::Json(format!(
                    "\"{key}\": expected text, found {other}"
                ))),
            })
            .collect(),
        other => Err(StoreError::Json(format!(
            "\"{key}\": expected a text or a list of texts, found {other}"
        ))),
    }
}
