//! The in-memory queue of job ids waiting for a worker: bounded, and failing fast when full.
//!
//! The store is the truth (a queued job is a `queued` row); this queue only orders the ids
//! for the dispatcher. Submissions reserve a slot before their row is written, so a full
//! queue is refused before anything is stored and two submissions cannot both take the
//! last slot.

use std::collections::VecDeque;
use std::sync::Mutex;

use tokio::sync::Notify;

use super::job::JobId;

/// Why a job cannot be queued.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum QueueError {
    #[error("the queue is full ({capacity} jobs wait)")]
    Full { capacity: usize },
    #[error("the queue is closed: the server is shutting down")]
    Closed,
}

#[derive(Debug, Default)]
struct Inner {
    items: VecDeque<JobId>,
    /// Slots taken by submissions that have not pushed their id yet.
    reserved: usize,
    closed: bool,
}

/// A bounded FIFO of job ids with one consumer (the dispatcher).
#[derive(Debug)]
pub(crate) struct Queue {
    capacity: usize,
    /// A `std` mutex: every critical section is a few pointer moves, never across an `.await`.
    inner: Mutex<Inner>,
    notify: Notify,
}

/// A reserved slot; [`Slot::fill`] queues the id, dropping it frees the slot.
#[derive(Debug)]
pub(crate) struct Slot<'a> {
    queue: &'a Queue,
    filled: bool,
}

impl Queue {
    pub(crate) fn new(capacity: usize) -> Queue {
        Queue {
            capacity,
            inner: Mutex::new(Inner::default()),
            notify: Notify::new(),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Jobs waiting (reserved slots included).
    pub(crate) fn len(&self) -> usize {
        let inner = self.lock();
        inner.items.len() + inner.reserved
    }

    /// Takes a slot for a job about to be stored.
    ///
    /// # Errors
    /// [`QueueError::Full`] when `capacity` jobs wait, [`QueueError::Closed`] after [`Queue::close`].
    pub(crate) fn reserve(&self) -> Result<Slot<'_>, QueueError> {
        let mut inner = self.lock();
        if inner.closed {
            return Err(QueueError::Closed);
        }
        if inner.items.len() + inner.reserved >= self.capacity {
            return Err(QueueError::Full {
                capacity: self.capacity,
            });
        }
        inner.reserved += 1;
        Ok(Slot {
            queue: self,
            filled: false,
        })
    }

    /// Queues a job recovered from the store on start, whatever the capacity (it was
    /// accepted before).
    pub(crate) fn push_recovered(&self, id: JobId) {
        self.lock().items.push_back(id);
        self.notify.notify_one();
    }

    /// Removes a waiting job (a cancel); `false` if it is not waiting.
    pub(crate) fn remove(&self, id: JobId) -> bool {
        let mut inner = self.lock();
        let before = inner.items.len();
        inner.items.retain(|&queued| queued != id);
        inner.items.len() != before
    }

    /// The next job, oldest first; `None` once the queue is closed.
    pub(crate) async fn pop(&self) -> Option<JobId> {
        loop {
            {
                let mut inner = self.lock();
                if inner.closed {
                    return None;
                }
                if let Some(id) = inner.items.pop_front() {
                    return Some(id);
                }
            }
            // One consumer: `notify_one` stores a permit when nobody waits, so a push between
            // the check above and this await is not lost.
            self.notify.notified().await;
        }
    }

    /// Refuses new jobs and ends [`Queue::pop`]; the ids still waiting stay `queued` in the
    /// store and are picked up again on the next start.
    pub(crate) fn close(&self) {
        self.lock().closed = true;
        self.notify.notify_one();
    }
}

impl Slot<'_> {
    pub(crate) fn fill(mut self, id: JobId) {
        self.filled = true;
        let mut inner = self.queue.lock();
        inner.reserved -= 1;
        inner.items.push_back(id);
        drop(inner);
        self.queue.notify.notify_one();
    }
}

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        if !self.filled {
            self.queue.lock().reserved -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_queue_refuses_and_a_dropped_slot_frees_its_place() {
        let queue = Queue::new(2);
        let (a, b) = (JobId::new(), JobId::new());
        queue.reserve().unwrap().fill(a);
        let slot = queue.reserve().unwrap();
        assert_eq!(
            queue.reserve().unwrap_err(),
            QueueError::Full { capacity: 2 }
        );
        drop(slot);
        queue.reserve().unwrap().fill(b);
        assert_eq!(queue.len(), 2);
        assert!(queue.remove(a));
        assert!(!queue.remove(a));
        queue.close();
        assert_eq!(queue.reserve().unwrap_err(), QueueError::Closed);
    }

    #[test]
    fn pop_returns_oldest_first_then_none_when_closed() {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        runtime.block_on(async {
            let queue = Queue::new(4);
            let (a, b) = (JobId::new(), JobId::new());
            queue.reserve().unwrap().fill(a);
            queue.push_recovered(b);
            assert_eq!(queue.pop().await, Some(a));
            assert_eq!(queue.pop().await, Some(b));
            queue.close();
            assert_eq!(queue.pop().await, None);
        });
    }
}
