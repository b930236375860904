//! Fault injection for reliability tests: drop the connection after N commands, delay every
//! response, freeze the screen. Shared by the protocol layer and the phone; set from the
//! shell (`simctl fault ...`), from flags, or through [`crate::SimPhone::faults`].

use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};

use serde::Serialize;

/// The faults in force. All fields are atomics, so any task may change them at any time.
#[derive(Debug, Default)]
pub struct Faults {
    /// Commands left before the connection is dropped; negative means never.
    drop_after: AtomicI64,
    delay_ms: AtomicU64,
    frozen: AtomicBool,
}

/// A snapshot of [`Faults`], as `simctl fault` prints it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FaultSnapshot {
    /// Commands left before a drop, if armed.
    pub drop_after_commands: Option<u64>,
    /// Delay added before each response.
    pub delay_ms: u64,
    /// Whether screencap returns the frame frozen at the time of freezing.
    pub frozen: bool,
}

/// What the protocol layer must do with the command it just received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandFate {
    /// Run it.
    Run,
    /// Drop the whole host connection instead (the fault then disarms itself).
    DropConnection,
}

impl Faults {
    /// No faults.
    pub fn new() -> Self {
        Self {
            drop_after: AtomicI64::new(-1),
            delay_ms: AtomicU64::new(0),
            frozen: AtomicBool::new(false),
        }
    }

    /// Let `n` more commands run, then drop the connection on the one after (`n = 0` drops
    /// on the next command received).
    pub fn drop_after_commands(&self, n: u64) {
        self.drop_after
            .store(i64::try_from(n).unwrap_or(i64::MAX), Ordering::SeqCst);
    }

    /// Delay each response by `ms` milliseconds (0 turns it off).
    pub fn set_delay_ms(&self, ms: u64) {
        self.delay_ms.store(ms, Ordering::SeqCst);
    }

    /// Freeze or unfreeze the screen.
    pub fn set_frozen(&self, frozen: bool) {
        self.frozen.store(frozen, Ordering::SeqCst);
    }

    /// Removes every fault.
    pub fn clear(&self) {
        self.drop_after.store(-1, Ordering::SeqCst);
        self.delay_ms.store(0, Ordering::SeqCst);
        self.frozen.store(false, Ordering::SeqCst);
    }

    /// Current delay.
    pub fn delay_ms(&self) -> u64 {
        self.delay_ms.load(Ordering::SeqCst)
    }

    /// Whether the screen is frozen.
    pub fn frozen(&self) -> bool {
        self.frozen.load(Ordering::SeqCst)
    }

    /// Counts one incoming command and says whether to run it.
    pub fn on_command(&self) -> CommandFate {
        let mut current = self.drop_after.load(Ordering::SeqCst);
        loop {
            if current < 0 {
                return CommandFate::Run;
            }
            let next = if current == 0 { -1 } else { current - 1 };
            match self.drop_after.compare_exchange(
                current,
                next,
                Ordering::SeqCst,
                Ordering::SeqCst,
            ) {
                Ok(_) if current == 0 => return CommandFate::DropConnection,
                Ok(_) => return CommandFate::Run,
                Err(actual) => current = actual,
            }
        }
    }

    /// A snapshot for printing.
    pub fn snapshot(&self) -> FaultSnapshot {
        let drop = self.drop_after.load(Ordering::SeqCst);
        FaultSnapshot {
            drop_after_commands: u64::try_from(drop).ok(),
            delay_ms: self.delay_ms(),
            frozen: self.frozen(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drop_fires_once_after_n_commands() {
        let f = Faults::new();
        assert_eq!(f.on_command(), CommandFate::Run);
        f.drop_after_commands(2);
        assert_eq!(f.on_command(), CommandFate::Run);
        assert_eq!(f.on_command(), CommandFate::Run);
        assert_eq!(f.on_command(), CommandFate::DropConnection);
        assert_eq!(f.on_command(), CommandFate::Run);
        assert_eq!(f.snapshot().drop_after_commands, None);
    }
}
