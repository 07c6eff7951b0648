//! The bounded queue between Zenoh's receiving task and our readers (a client's frame
//! subscriber, a camera's queryables): it never blocks the receiving task. When the reader falls
//! behind, the oldest entry is dropped and counted (latest wins).
//!
//! Zenoh's default FIFO handler blocks the session's receiving task once it is full, and that
//! task also carries query replies and keep-alives: one slow reader then stalls every reply to
//! the session until its queries time out.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use tokio::sync::Notify;

struct Inner<T> {
    entries: Mutex<VecDeque<T>>,
    capacity: usize,
    ready: Notify,
    dropped: Arc<AtomicU64>,
    closed: AtomicBool,
}

/// The reading end: entries oldest first.
pub struct Reader<T>(Arc<Inner<T>>);

/// The writing end, moved into a Zenoh callback; dropping it (Zenoh drops the callback when the
/// declaration is undeclared or the session closed) closes the queue.
pub struct Writer<T>(Arc<Inner<T>>);

/// A queue of at most `capacity` (at least 1) entries whose drops are added to `dropped`.
pub fn bounded<T>(capacity: usize, dropped: Arc<AtomicU64>) -> (Writer<T>, Reader<T>) {
    let inner = Arc::new(Inner {
        entries: Mutex::new(VecDeque::with_capacity(capacity.max(1))),
        capacity: capacity.max(1),
        ready: Notify::new(),
        dropped,
        closed: AtomicBool::new(false),
    });
    (Writer(Arc::clone(&inner)), Reader(inner))
}

impl<T> Writer<T> {
    /// Adds `entry`, dropping the oldest when full. Never blocks beyond the queue's lock.
    pub fn push(&self, entry: T) {
        let mut entries = self
            .0
            .entries
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let old = if entries.len() >= self.0.capacity {
            self.0.dropped.fetch_add(1, Ordering::Relaxed);
            entries.pop_front()
        } else {
            None
        };
        entries.push_back(entry);
        drop(entries);
        self.0.ready.notify_one();
        // Dropped outside the lock: dropping a Zenoh query sends its final message.
        drop(old);
    }
}

impl<T> Drop for Writer<T> {
    fn drop(&mut self) {
        self.0.closed.store(true, Ordering::Release);
        self.0.ready.notify_one();
    }
}

impl<T> Reader<T> {
    /// The oldest entry; `None` once the writer is gone and everything has been read.
    pub async fn recv(&self) -> Option<T> {
        loop {
            if let Some(entry) = self
                .0
                .entries
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .pop_front()
            {
                return Some(entry);
            }
            if self.0.closed.load(Ordering::Acquire) {
                return None;
            }
            // `notify_one` leaves a permit when nobody waits: no wake-up is lost between the
            // check above and this wait.
            self.0.ready.notified().await;
        }
    }

    /// Entries dropped so far (the shared counter given to [`bounded`]).
    pub fn dropped(&self) -> u64 {
        self.0.dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn the_oldest_entries_are_dropped_and_counted_then_the_queue_closes() {
        let dropped = Arc::new(AtomicU64::new(0));
        let (writer, reader) = bounded(3, Arc::clone(&dropped));
        for i in 0..5 {
            writer.push(i);
        }
        assert_eq!(reader.dropped(), 2);
        assert_eq!(reader.recv().await, Some(2));
        writer.push(5);
        drop(writer);
        let mut rest = Vec::new();
        while let Some(i) = reader.recv().await {
            rest.push(i);
        }
        assert_eq!(rest, [3, 4, 5]);
        assert_eq!(dropped.load(Ordering::Relaxed), 2);
    }

    #[tokio::test]
    async fn a_waiting_reader_is_woken_by_a_push_from_another_thread() {
        let (writer, reader) = bounded(2, Arc::new(AtomicU64::new(0)));
        let t = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(50));
            writer.push("late");
        });
        let got = tokio::time::timeout(std::time::Duration::from_secs(10), reader.recv()).await;
        assert_eq!(got.unwrap(), Some("late"));
        t.join().unwrap();
        assert_eq!(reader.recv().await, None);
    }
}
