//! Retrieval: the items most relevant to an instruction, the app it names or implies first,
//! then by FTS5's bm25.

use std::collections::HashSet;

use mobileuse_protocol::{KnowledgeItem, ScoredKnowledge};
use rusqlite::params;

use super::{KnowledgeStore, StoreError};
use crate::apps;

/// Words too common to help a full-text match.
const STOPWORDS: &[&str] = &[
    "a", "an", "the", "and", "or", "to", "of", "in", "on", "for", "with", "at", "by", "from", "is",
    "it", "its", "be", "as", "that", "this", "my", "me", "i", "you", "your", "then", "please",
    "called", "named", "new", "set", "make", "open", "app", "all", "into", "up",
];

/// How alike (Jaccard over meaningful words) an instruction must be to a tip's own
/// instruction for the tip to be retrieved for it.
pub const TIP_LIKENESS: f64 = 0.3;

/// The words of `text` that say something (no stop words).
fn meaningful(text: &str) -> std::collections::BTreeSet<String> {
    super::items::token_set(text)
        .into_iter()
        .filter(|t| !STOPWORDS.contains(&t.as_str()))
        .collect()
}

/// The most distinct words a search matches on. An instruction is a sentence or two; a
/// longer text adds little to the ranking, and each word costs FTS5 a term lookup.
pub const MAX_MATCH_WORDS: usize = 64;

/// An FTS5 query matching any meaningful word of `text` (each word quoted, so nothing in
/// it is FTS syntax), each word once and at most [`MAX_MATCH_WORDS`] of them, in order;
/// `None` when no word is left.
pub(super) fn match_expression(text: &str) -> Option<String> {
    let mut seen = HashSet::new();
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
    /// The items most relevant to `instruction`, best first, at most `limit`.
    ///
    /// Ranking: per-instruction tips whose instruction is like this one come first (most
    /// alike first; their score is that likeness, 1 for the same words), as the reference
    /// retrieves its tips by instruction; then items of the app given in `app` or named or implied by the instruction come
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
        let mut wanted = self.wanted_apps(instruction, app)?;
        let mut scored = match match_expression(instruction) {
            Some(expression) => self.full_text_hits(&expression)?,
            None => Vec::new(),
        };
        if wanted.is_empty() {
            // No app named or implied by a word: the app whose items match best is the one
            // the instruction is about.
            wanted.extend(best_matching_app(&scored));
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
        sort_by_app_then_score(&mut scored, &wanted);
        let mut tips = self.tips_like(instruction)?;
        scored.retain(|s| {
            !tips
                .iter()
                .any(|t| t.item.knowledge_id == s.item.knowledge_id)
        });
        tips.extend(scored);
        tips.truncate(limit);
        Ok(tips)
    }

    /// The per-instruction tips whose instruction shares at least [`TIP_LIKENESS`] of its
    /// meaningful words with `instruction` (Jaccard), most alike first.
    fn tips_like(&self, instruction: &str) -> Result<Vec<ScoredKnowledge>, StoreError> {
        let words = meaningful(instruction);
        let mut like: Vec<ScoredKnowledge> = self
            .tips()?
            .into_iter()
            .filter_map(|(tip_for, item)| {
                let score = super::items::jaccard(&meaningful(&tip_for), &words);
                (score >= TIP_LIKENESS).then_some(ScoredKnowledge { item, score })
            })
            .collect();
        like.sort_by(|a, b| b.score.total_cmp(&a.score));
        Ok(like)
    }

    /// The app given, then the apps the instruction names or implies, each once.
    fn wanted_apps(&self, instruction: &str, app: Option<&str>) -> Result<Vec<String>, StoreError> {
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
        Ok(wanted)
    }

    /// The items matching the FTS5 `expression`, best first (score = bm25 negated), at most 200.
    fn full_text_hits(&self, expression: &str) -> Result<Vec<ScoredKnowledge>, StoreError> {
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
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.sql(e))
    }
}

/// The app whose items among the best 10 hits score highest together.
fn best_matching_app(scored: &[ScoredKnowledge]) -> Option<String> {
    let mut by_app: Vec<(String, f64)> = Vec::new();
    for hit in scored.iter().take(10) {
        match by_app.iter_mut().find(|(a, _)| *a == hit.item.app) {
            Some((_, total)) => *total += hit.score,
            None => by_app.push((hit.item.app.clone(), hit.score)),
        }
    }
    by_app
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(app, _)| app)
}

/// Items of the `wanted` apps first (in that order), then by score, then oldest first.
fn sort_by_app_then_score(scored: &mut [ScoredKnowledge], wanted: &[String]) {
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
}
