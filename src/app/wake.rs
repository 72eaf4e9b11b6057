//! Background work tells the app's driver when it finishes: cloud decoding
//! (on Bevy's asset threads), tile merging, scene building and planning
//! (on the compute pool) each signal [`TaskWake`] at their end. The
//! headless runner waits on it between frames while nothing is simulated,
//! so it neither spins nor sleeps through a finished task.

use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use bevy::prelude::*;

/// A count of finished background tasks, with a condition variable to wait
/// for the next one. Each app has its own.
#[derive(Resource, Clone, Default)]
pub struct TaskWake(Arc<(Mutex<u64>, Condvar)>);

impl TaskWake {
    /// A task has finished (called from any thread).
    pub fn notify(&self) {
        let (count, cond) = &*self.0;
        if let Ok(mut c) = count.lock() {
            *c += 1;
        }
        cond.notify_all();
    }

    /// Tasks finished so far.
    pub fn finished(&self) -> u64 {
        self.0.0.lock().map_or(0, |c| *c)
    }

    /// Block until more than `seen` tasks have finished, or `timeout`
    /// passes; returns at once if they already have.
    pub fn wait_past(&self, seen: u64, timeout: Duration) {
        let (count, cond) = &*self.0;
        let Ok(c) = count.lock() else { return };
        let _ = cond.wait_timeout_while(c, timeout, |c| *c <= seen);
    }

    /// Signals when dropped: a task's result, error or panic all wake.
    pub fn on_drop(&self) -> WakeOnDrop {
        WakeOnDrop(self.clone())
    }
}

/// Notifies its [`TaskWake`] when dropped.
pub struct WakeOnDrop(TaskWake);

impl Drop for WakeOnDrop {
    fn drop(&mut self) {
        self.0.notify();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finished_task_wakes_the_waiter_and_a_past_one_does_not_block() {
        let wake = TaskWake::default();
        let seen = wake.finished();
        let w = wake.clone();
        let t = std::thread::spawn(move || {
            let _signal = w.on_drop();
            std::thread::sleep(Duration::from_millis(20));
        });
        let t0 = std::time::Instant::now();
        wake.wait_past(seen, Duration::from_secs(30));
        assert!(wake.finished() > seen, "woke without the task finishing");
        assert!(t0.elapsed() < Duration::from_secs(30));
        t.join().unwrap();
        // Already past: returns at once even with a long timeout.
        let t0 = std::time::Instant::now();
        wake.wait_past(seen, Duration::from_secs(30));
        assert!(t0.elapsed() < Duration::from_secs(5));
    }
}
