//! Exactly-once execution of actions by id.
//!
//! The first request with an action id runs; every later request with the same id (also one
//! that arrives while the first is still running) waits for it and gets the first outcome
//! with `duplicate = true`. The table outlives device reconnects (it belongs to the bridge,
//! not to a device) and keeps the last `capacity` ids.

use std::collections::{HashMap, VecDeque};
use std::future::Future;
use std::sync::{Arc, Mutex, PoisonError};

use mobileuse_protocol::{ActionId, ActionOutcome};
use tokio::sync::OnceCell;

#[derive(Debug)]
pub struct OnceTable {
    capacity: usize,
    inner: Mutex<Inner>,
}

#[derive(Debug, Default)]
struct Inner {
    order: VecDeque<ActionId>,
    cells: HashMap<ActionId, Arc<OnceCell<ActionOutcome>>>,
}

impl OnceTable {
    pub fn new(capacity: usize) -> OnceTable {
        OnceTable {
            capacity: capacity.max(1),
            inner: Mutex::new(Inner::default()),
        }
    }

    fn cell(&self, id: &ActionId) -> Arc<OnceCell<ActionOutcome>> {
        let mut inner = self.inner.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(cell) = inner.cells.get(id) {
            return cell.clone();
        }
        let cell = Arc::new(OnceCell::new());
        inner.cells.insert(id.clone(), cell.clone());
        inner.order.push_back(id.clone());
        while inner.order.len() > self.capacity {
            if let Some(old) = inner.order.pop_front() {
                inner.cells.remove(&old);
            }
        }
        cell
    }

    /// Runs `execute` unless `id` ran (or is running) already; then returns the first
    /// outcome marked as a duplicate.
    pub async fn run<F, Fut>(&self, id: &ActionId, execute: F) -> ActionOutcome
    where
        F: FnOnce() -> Fut,
        Fut: Future<Output = ActionOutcome>,
    {
        let cell = self.cell(id);
        let mut ran = false;
        let outcome = cell
            .get_or_init(|| {
                ran = true;
                execute()
            })
            .await;
        let mut outcome = outcome.clone();
        outcome.duplicate = !ran;
        outcome
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mobileuse_protocol::ActionStatus;
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::time::Duration;

    fn outcome(id: &ActionId) -> ActionOutcome {
        ActionOutcome {
            action_id: id.clone(),
            status: ActionStatus::Executed,
            frame_after: None,
            duplicate: false,
            execute_ms: 1,
            settle_ms: 2,
        }
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn concurrent_duplicates_run_once() {
        let table = Arc::new(OnceTable::new(8));
        let runs = Arc::new(AtomicU32::new(0));
        let id = ActionId::new("a1").unwrap();
        let mut tasks = Vec::new();
        for _ in 0..5 {
            let (table, runs, id) = (table.clone(), runs.clone(), id.clone());
            tasks.push(tokio::spawn(async move {
                table
                    .run(&id, || async {
                        runs.fetch_add(1, Ordering::SeqCst);
                        tokio::time::sleep(Duration::from_millis(50)).await;
                        outcome(&id)
                    })
                    .await
            }));
        }
        let mut duplicates = 0;
        for t in tasks {
            let o = tokio::time::timeout(Duration::from_secs(5), t)
                .await
                .unwrap()
                .unwrap();
            duplicates += u32::from(o.duplicate);
            assert_eq!(o.execute_ms, 1);
        }
        assert_eq!(runs.load(Ordering::SeqCst), 1);
        assert_eq!(duplicates, 4);
    }

    #[tokio::test]
    async fn old_ids_are_forgotten() {
        let table = OnceTable::new(1);
        let a = ActionId::new("a").unwrap();
        let b = ActionId::new("b").unwrap();
        assert!(!table.run(&a, || async { outcome(&a) }).await.duplicate);
        assert!(table.run(&a, || async { outcome(&a) }).await.duplicate);
        assert!(!table.run(&b, || async { outcome(&b) }).await.duplicate);
        assert!(!table.run(&a, || async { outcome(&a) }).await.duplicate);
    }
}
