//! Equilibrium solves in flight: at most a set number at once, each with a
//! cancel flag that its client's departure, the time limit or shutdown
//! sets. A solve holds its place until its thread has returned, so the
//! limit counts cores really busy.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use serde::Serialize;

/// Why a solve was stopped before it ended on its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The client closed the connection.
    ClientGone,
    /// It ran for the server's `--equilibrium-timeout`.
    TimeLimit,
    /// The server is shutting down.
    Shutdown,
}

/// A solve's cancel flag and the first reason it was set for.
#[derive(Debug, Default)]
pub struct Cancel {
    flag: Arc<AtomicBool>,
    reason: OnceLock<StopReason>,
}

impl Cancel {
    /// Stop the solve (the first reason given is the one kept).
    pub fn stop(&self, reason: StopReason) {
        let _ = self.reason.set(reason);
        self.flag.store(true, Ordering::Release);
    }

    /// The flag the solver reads.
    pub fn flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.flag)
    }

    pub fn reason(&self) -> Option<StopReason> {
        self.reason.get().copied()
    }
}

/// Why a solve may not start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// As many as the limit are running.
    Busy(usize),
    ShuttingDown,
}

#[derive(Debug, Default)]
struct Running {
    solves: HashMap<u64, Arc<Cancel>>,
    next: u64,
    closed: bool,
}

/// The solves running now, and their limit.
#[derive(Debug)]
pub struct Solves {
    max: usize,
    running: Mutex<Running>,
}

impl Solves {
    pub fn new(max: usize) -> Self {
        Self {
            max,
            running: Mutex::new(Running::default()),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Running> {
        self.running.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A place for one more solve, held until the [`Slot`] is dropped.
    pub fn start(self: &Arc<Self>) -> Result<Slot, Refused> {
        let mut r = self.lock();
        if r.closed {
            return Err(Refused::ShuttingDown);
        }
        if r.solves.len() >= self.max {
            return Err(Refused::Busy(self.max));
        }
        r.next += 1;
        let id = r.next;
        let cancel = Arc::new(Cancel::default());
        r.solves.insert(id, Arc::clone(&cancel));
        Ok(Slot {
            solves: Arc::clone(self),
            id,
            cancel,
        })
    }

    /// Solves running now.
    pub fn running(&self) -> usize {
        self.lock().solves.len()
    }

    /// Refuse new solves and stop every running one.
    pub fn shut_down(&self) {
        let mut r = self.lock();
        r.closed = true;
        for c in r.solves.values() {
            c.stop(StopReason::Shutdown);
        }
    }
}

/// One running solve's place; dropping it frees the place.
#[derive(Debug)]
pub struct Slot {
    solves: Arc<Solves>,
    id: u64,
    pub cancel: Arc<Cancel>,
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.solves.lock().solves.remove(&self.id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn places_are_bounded_freed_on_drop_and_closed_at_shutdown() {
        let solves = Arc::new(Solves::new(2));
        let a = solves.start().expect("first");
        let b = solves.start().expect("second");
        assert_eq!(solves.start().expect_err("full"), Refused::Busy(2));
        drop(a);
        assert_eq!(solves.running(), 1);
        let c = solves.start().expect("a freed place");
        c.cancel.stop(StopReason::TimeLimit);
        solves.shut_down();
        assert_eq!(c.cancel.reason(), Some(StopReason::TimeLimit));
        assert_eq!(b.cancel.reason(), Some(StopReason::Shutdown));
        assert!(b.cancel.flag().load(Ordering::Acquire));
        assert_eq!(solves.start().expect_err("closed"), Refused::ShuttingDown);
    }
}
