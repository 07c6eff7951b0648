//! A latest-wins slot of capacity one between a camera's source thread and its inference thread:
//! putting a frame while one is waiting replaces it (the replaced frame is handed back, to be
//! counted as dropped and its buffers reused). Closing wakes the taker.

use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Duration;

#[derive(Debug)]
struct Inner<T> {
    value: Option<T>,
    closed: bool,
}

/// Holds at most one value; the newest wins.
#[derive(Debug)]
pub struct LatestSlot<T> {
    inner: Mutex<Inner<T>>,
    ready: Condvar,
}

impl<T> Default for LatestSlot<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> LatestSlot<T> {
    pub fn new() -> Self {
        Self {
            inner: Mutex::new(Inner {
                value: None,
                closed: false,
            }),
            ready: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner<T>> {
        // A panic while holding this lock cannot leave the Option inconsistent: recover it.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Puts `value`, returning the value it replaced (a dropped frame) if one was waiting.
    /// After [`LatestSlot::close`] the value is handed straight back.
    pub fn put(&self, value: T) -> Option<T> {
        let mut g = self.lock();
        if g.closed {
            return Some(value);
        }
        let old = g.value.replace(value);
        drop(g);
        self.ready.notify_one();
        old
    }

    /// Takes the waiting value without blocking.
    pub fn try_take(&self) -> Option<T> {
        self.lock().value.take()
    }

    /// Waits up to `timeout` for a value. `Err(())` once the slot is closed and empty.
    #[allow(clippy::result_unit_err)]
    pub fn take_timeout(&self, timeout: Duration) -> Result<Option<T>, ()> {
        let mut g = self.lock();
        if g.value.is_none() && !g.closed {
            g = self
                .ready
                .wait_timeout_while(g, timeout, |i| i.value.is_none() && !i.closed)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
        match g.value.take() {
            Some(v) => Ok(Some(v)),
            None if g.closed => Err(()),
            None => Ok(None),
        }
    }

    /// Closes the slot: a waiting value can still be taken, new puts are refused.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn newest_wins_and_replaced_values_come_back() {
        let s = LatestSlot::new();
        assert_eq!(s.put(1), None);
        assert_eq!(s.put(2), Some(1));
        assert_eq!(s.take_timeout(Duration::from_millis(1)), Ok(Some(2)));
        assert_eq!(s.take_timeout(Duration::from_millis(1)), Ok(None));
        s.put(3);
        s.close();
        assert_eq!(s.put(4), Some(4));
        assert_eq!(s.take_timeout(Duration::from_millis(1)), Ok(Some(3)));
        assert_eq!(s.take_timeout(Duration::from_millis(1)), Err(()));
    }

    #[test]
    fn a_waiting_taker_is_woken() {
        let s = Arc::new(LatestSlot::new());
        let s2 = Arc::clone(&s);
        let t = std::thread::spawn(move || s2.take_timeout(Duration::from_secs(10)));
        std::thread::sleep(Duration::from_millis(20));
        s.put(7);
        assert_eq!(t.join().unwrap(), Ok(Some(7)));
    }
}
