//! The in-memory queue of job ids waiting for a worker: bounded in total and per client,
//! failing fast when full, and fair between clients.
//!
//! The store is the truth (a queued job is a `queued` row); this queue only orders the ids
//! for the dispatcher. Submissions reserve a slot before their row is written, so a full
//! queue is refused before anything is stored and two submissions cannot both take the
//! last slot.
//!
//! Fairness: each client has its own FIFO, and the dispatcher takes the clients' oldest
//! jobs in turn (round robin), skipping a client that already runs its most jobs at once.
//! So one client's hundred waiting jobs delay another client's first by at most one job
//! per worker, not by a hundred.

use std::collections::{HashMap, VecDeque};
use std::sync::Mutex;

use tokio::sync::Notify;

use super::job::JobId;

/// Why a job cannot be queued.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum QueueError {
    #[error("the queue is full ({capacity} jobs wait)")]
    Full { capacity: usize },
    #[error(
        "this client has {limit} jobs waiting, the most one client may queue \
         (--max-queued-per-client); wait for some to start"
    )]
    ClientFull { limit: usize },
    #[error("the queue is closed: the server is shutting down")]
    Closed,
}

/// The queue's bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct QueueLimits {
    /// Jobs waiting in all.
    pub capacity: usize,
    /// Jobs one client may have waiting.
    pub per_client: usize,
    /// Jobs of one client that may run at once.
    pub running_per_client: usize,
}

#[derive(Debug, Default)]
struct Inner {
    /// Each client's waiting jobs, oldest first; a client with none has no entry.
    waiting: HashMap<String, VecDeque<JobId>>,
    /// Clients with waiting jobs, in the order of their next turn; each appears once.
    turns: VecDeque<String>,
    /// Slots taken by submissions that have not pushed their id yet, per client.
    reserved: HashMap<String, usize>,
    /// Jobs handed to the dispatcher and not yet reported done, per client.
    running: HashMap<String, usize>,
    closed: bool,
}

impl Inner {
    fn waiting_total(&self) -> usize {
        self.waiting.values().map(VecDeque::len).sum()
    }

    fn reserved_total(&self) -> usize {
        self.reserved.values().sum()
    }

    fn push(&mut self, id: JobId, client: &str) {
        let jobs = self.waiting.entry(client.to_owned()).or_default();
        if jobs.is_empty() {
            self.turns.push_back(client.to_owned());
        }
        jobs.push_back(id);
    }

    fn unreserve(&mut self, client: &str) {
        if let Some(count) = self.reserved.get_mut(client) {
            *count -= 1;
            if *count == 0 {
                self.reserved.remove(client);
            }
        }
    }
}

/// A bounded, fair queue of job ids with one consumer (the dispatcher).
#[derive(Debug)]
pub(crate) struct Queue {
    limits: QueueLimits,
    /// A `std` mutex: every critical section is a few map and pointer moves, never across an
    /// `.await`.
    inner: Mutex<Inner>,
    notify: Notify,
}

/// A reserved slot; [`Slot::fill`] queues the id, dropping it frees the slot.
#[derive(Debug)]
pub(crate) struct Slot<'a> {
    queue: &'a Queue,
    client: String,
    filled: bool,
}

impl Queue {
    pub(crate) fn new(limits: QueueLimits) -> Queue {
        Queue {
            limits,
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
        inner.waiting_total() + inner.reserved_total()
    }

    /// Takes a slot for a job of `client` about to be stored.
    ///
    /// # Errors
    /// [`QueueError::Full`] when `capacity` jobs wait, [`QueueError::ClientFull`] when this
    /// client has its most jobs waiting, [`QueueError::Closed`] after [`Queue::close`].
    pub(crate) fn reserve(&self, client: &str) -> Result<Slot<'_>, QueueError> {
        let mut inner = self.lock();
        if inner.closed {
            return Err(QueueError::Closed);
        }
        if inner.waiting_total() + inner.reserved_total() >= self.limits.capacity {
            return Err(QueueError::Full {
                capacity: self.limits.capacity,
            });
        }
        let own = inner.waiting.get(client).map_or(0, VecDeque::len)
            + inner.reserved.get(client).copied().unwrap_or(0);
        if own >= self.limits.per_client {
            return Err(QueueError::ClientFull {
                limit: self.limits.per_client,
            });
        }
        *inner.reserved.entry(client.to_owned()).or_default() += 1;
        Ok(Slot {
            queue: self,
            client: client.to_owned(),
            filled: false,
        })
    }

    /// Queues a job recovered from the store on start, whatever the bounds (it was accepted
    /// before).
    pub(crate) fn push_recovered(&self, id: JobId, client: &str) {
        self.lock().push(id, client);
        self.notify.notify_one();
    }

    /// Removes a waiting job (a cancel); `false` if it is not waiting.
    pub(crate) fn remove(&self, id: JobId) -> bool {
        let mut inner = self.lock();
        let Some(client) = inner
            .waiting
            .iter()
            .find(|(_, jobs)| jobs.contains(&id))
            .map(|(client, _)| client.clone())
        else {
            return false;
        };
        let jobs = inner.waiting.get_mut(&client).expect("found above");
        jobs.retain(|&queued| queued != id);
        if jobs.is_empty() {
            inner.waiting.remove(&client);
            inner.turns.retain(|turn| *turn != client);
        }
        true
    }

    /// The next job and its client: the oldest of the next client in turn that may run one
    /// more; `None` once the queue is closed. Each job popped counts as running for its
    /// client until [`Queue::done`].
    pub(crate) async fn pop(&self) -> Option<(JobId, String)> {
        loop {
            {
                let mut inner = self.lock();
                if inner.closed {
                    return None;
                }
                let limit = self.limits.running_per_client;
                let turn = inner
                    .turns
                    .iter()
                    .position(|client| inner.running.get(client).copied().unwrap_or(0) < limit);
                if let Some(turn) = turn {
                    let client = inner.turns.remove(turn).expect("a position in range");
                    let jobs = inner
                        .waiting
                        .get_mut(&client)
                        .expect("a client in turn waits");
                    let id = jobs.pop_front().expect("a client in turn has a job");
                    if jobs.is_empty() {
                        inner.waiting.remove(&client);
                    } else {
                        inner.turns.push_back(client.clone());
                    }
                    *inner.running.entry(client.clone()).or_default() += 1;
                    return Some((id, client));
                }
            }
            // One consumer: `notify_one` stores a permit when nobody waits, so a push or a
            // `done` between the check above and this await is not lost.
            self.notify.notified().await;
        }
    }

    /// Counts a job of `client` as running that did not come through this queue (claimed
    /// from a shared store); [`Queue::done`] ends it as for any other.
    pub(crate) fn count_running(&self, client: &str) {
        *self.lock().running.entry(client.to_owned()).or_default() += 1;
    }

    /// A job popped for `client` has ended (or was never run): it stops counting against
    /// the client's running jobs.
    pub(crate) fn done(&self, client: &str) {
        let mut inner = self.lock();
        if let Some(count) = inner.running.get_mut(client) {
            *count -= 1;
            if *count == 0 {
                inner.running.remove(client);
            }
        }
        drop(inner);
        self.notify.notify_one();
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
        inner.unreserve(&self.client);
        inner.push(id, &self.client);
        drop(inner);
        self.queue.notify.notify_one();
    }
}

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        if !self.filled {
            self.queue.lock().unreserve(&self.client);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(capacity: usize, per_client: usize, running_per_client: usize) -> QueueLimits {
        QueueLimits {
            capacity,
            per_client,
            running_per_client,
        }
    }

    fn runtime() -> tokio::runtime::Runtime {
        tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap()
    }

    #[test]
    fn a_full_queue_refuses_and_a_dropped_slot_frees_its_place() {
        let queue = Queue::new(limits(2, 2, 1));
        let (a, b) = (JobId::new(), JobId::new());
        queue.reserve("").unwrap().fill(a);
        let slot = queue.reserve("").unwrap();
        assert_eq!(
            queue.reserve("other").unwrap_err(),
            QueueError::Full { capacity: 2 }
        );
        drop(slot);
        queue.reserve("").unwrap().fill(b);
        assert_eq!(queue.len(), 2);
        assert!(queue.remove(a));
        assert!(!queue.remove(a));
        queue.close();
        assert_eq!(queue.reserve("").unwrap_err(), QueueError::Closed);
    }

    #[test]
    fn one_client_cannot_take_the_whole_queue() {
        let queue = Queue::new(limits(10, 2, 1));
        queue.reserve("alpha").unwrap().fill(JobId::new());
        let _slot = queue.reserve("alpha").unwrap();
        assert_eq!(
            queue.reserve("alpha").unwrap_err(),
            QueueError::ClientFull { limit: 2 }
        );
        queue.reserve("beta").unwrap().fill(JobId::new());
    }

    #[test]
    fn pop_returns_oldest_first_then_none_when_closed() {
        runtime().block_on(async {
            let queue = Queue::new(limits(4, 4, 4));
            let (a, b) = (JobId::new(), JobId::new());
            queue.reserve("").unwrap().fill(a);
            queue.push_recovered(b, "");
            assert_eq!(queue.pop().await, Some((a, String::new())));
            assert_eq!(queue.pop().await, Some((b, String::new())));
            queue.close();
            assert_eq!(queue.pop().await, None);
        });
    }

    #[test]
    fn clients_take_turns_and_each_runs_at_most_its_share() {
        runtime().block_on(async {
            let queue = Queue::new(limits(100, 100, 2));
            let alpha: Vec<JobId> = (0..5).map(|_| JobId::new()).collect();
            for &id in &alpha {
                queue.reserve("alpha").unwrap().fill(id);
            }
            let beta = JobId::new();
            queue.reserve("beta").unwrap().fill(beta);
            // alpha's first, then beta's (its turn), then alpha's second.
            assert_eq!(queue.pop().await.unwrap(), (alpha[0], "alpha".to_owned()));
            assert_eq!(queue.pop().await.unwrap(), (beta, "beta".to_owned()));
            assert_eq!(queue.pop().await.unwrap(), (alpha[1], "alpha".to_owned()));
            // alpha runs two: its third waits until one of them is done.
            let third = tokio::time::timeout(std::time::Duration::from_millis(50), queue.pop());
            assert!(
                third.await.is_err(),
                "a client past its running share got a job"
            );
            queue.done("alpha");
            assert_eq!(queue.pop().await.unwrap(), (alpha[2], "alpha".to_owned()));
        });
    }
}
