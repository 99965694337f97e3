//! Who waits for the GPU, and who has been superseded: the two halves of
//! latest-wins (see `docs/serve.md`, *Latest wins*).
//!
//! - [`JobQueue`]: the jobs waiting for the render thread, in arrival order, with at
//!   most one job of each client in flight (a client's next job waits until its
//!   last one is done, and other clients' jobs go first meanwhile). A job whose
//!   requester has gone (its answer channel is closed: the connection closed, or the
//!   request was superseded and dropped) is skipped, never rendered.
//! - [`Clients`]: each client's latest sequence number. A request subscribes with
//!   its own; when a newer one arrives the older requests see it and end with
//!   `409`, which drops their futures, and so their queued work (the first half).
//!
//! Both are plain data behind a lock, tested without a device.

use std::collections::{HashMap, VecDeque};
use std::sync::{Condvar, Mutex, MutexGuard};
use tokio::sync::watch;

/// Whose job it is: a page's `client` id, or a request of its own.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ClientKey {
    /// The request's `client=` id (1 to 64 of `A-Z a-z 0-9 - _`).
    Named(String),
    /// A request without `client=`: a number of its own, counted up per request.
    Anonymous(u64),
}

/// What [`JobQueue::pop`] hands out.
#[derive(Debug)]
pub struct Popped<J> {
    /// Whose job it is: in flight until [`JobQueue::finish`].
    pub client: ClientKey,
    /// The job itself.
    pub job: J,
}

struct QueueState<J> {
    waiting: VecDeque<(ClientKey, J)>,
    in_flight: Vec<ClientKey>,
    /// Jobs dropped unstarted because their requester had gone.
    abandoned: u64,
    closed: bool,
}

/// The jobs waiting for one worker thread; see the module notes.
pub struct JobQueue<J> {
    state: Mutex<QueueState<J>>,
    changed: Condvar,
}

impl<J> Default for JobQueue<J> {
    fn default() -> Self {
        JobQueue {
            state: Mutex::new(QueueState {
                waiting: VecDeque::new(),
                in_flight: Vec::new(),
                abandoned: 0,
                closed: false,
            }),
            changed: Condvar::new(),
        }
    }
}

impl<J> JobQueue<J> {
    fn lock(&self) -> MutexGuard<'_, QueueState<J>> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues `job` for `client`; gives it back once the queue is closed.
    pub fn push(&self, client: ClientKey, job: J) -> Result<(), J> {
        let mut state = self.lock();
        if state.closed {
            return Err(job);
        }
        state.waiting.push_back((client, job));
        self.changed.notify_all();
        Ok(())
    }

    /// The next job whose client has none in flight, dropping on the way every job
    /// that is `abandoned` (counted: [`abandoned`](Self::abandoned)); waits for one.
    /// `None` once the queue is closed. The client is in flight until
    /// [`finish`](Self::finish).
    pub fn pop(&self, abandoned: impl Fn(&J) -> bool) -> Option<Popped<J>> {
        let mut state = self.lock();
        loop {
            if state.closed {
                return None;
            }
            let before = state.waiting.len();
            state.waiting.retain(|(_, job)| !abandoned(job));
            state.abandoned += (before - state.waiting.len()) as u64;
            let next = state.waiting.iter().position(|(client, _)| !state.in_flight.contains(client));
            if let Some((client, job)) = next.and_then(|i| state.waiting.remove(i)) {
                state.in_flight.push(client.clone());
                return Some(Popped { client, job });
            }
            state = self.changed.wait(state).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// The job `pop` gave out for `client` is done.
    pub fn finish(&self, client: &ClientKey) {
        let mut state = self.lock();
        if let Some(i) = state.in_flight.iter().position(|c| c == client) {
            state.in_flight.swap_remove(i);
        }
        self.changed.notify_all();
    }

    /// Refuses new jobs and ends `pop`; returns the jobs that were waiting.
    pub fn close(&self) -> Vec<J> {
        let mut state = self.lock();
        state.closed = true;
        self.changed.notify_all();
        state.waiting.drain(..).map(|(_, job)| job).collect()
    }

    /// How many jobs wait.
    pub fn len(&self) -> usize {
        self.lock().waiting.len()
    }

    /// Whether no job waits.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// How many jobs are in flight.
    pub fn in_flight(&self) -> usize {
        self.lock().in_flight.len()
    }

    /// How many jobs `pop` dropped unstarted, since the queue was made.
    pub fn abandoned(&self) -> u64 {
        self.lock().abandoned
    }
}

/// The most client ids remembered; beyond it, those no request waits on are forgotten.
const MAX_CLIENTS: usize = 1024;

/// Each named client's latest sequence number; see the module notes.
#[derive(Default)]
pub struct Clients {
    latest: Mutex<HashMap<String, watch::Sender<u64>>>,
}

/// A request admitted as its client's latest (so far).
pub struct Subscription {
    seq: u64,
    latest: watch::Receiver<u64>,
}

impl Subscription {
    /// Resolves with the newer sequence number once a newer request of the same
    /// client arrives; never, otherwise.
    pub async fn superseded(&mut self) -> u64 {
        loop {
            let latest = *self.latest.borrow_and_update();
            if latest > self.seq {
                return latest;
            }
            if self.latest.changed().await.is_err() {
                // The client was forgotten: nothing newer can arrive through it.
                return std::future::pending().await;
            }
        }
    }
}

impl Clients {
    /// Admits request `seq` of `client`: `Err(latest)` when the client already sent
    /// a newer one. A newer `seq` supersedes every request subscribed with an older
    /// one; requests with the same `seq` belong together and are all kept.
    pub fn admit(&self, client: &str, seq: u64) -> Result<Subscription, u64> {
        let mut map = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        if map.len() >= MAX_CLIENTS && !map.contains_key(client) {
            map.retain(|_, s| s.receiver_count() > 0);
        }
        let sender = map.entry(client.to_string()).or_insert_with(|| watch::channel(seq).0);
        let latest = *sender.borrow();
        if seq < latest {
            return Err(latest);
        }
        if seq > latest {
            sender.send_replace(seq);
        }
        Ok(Subscription { seq, latest: sender.subscribe() })
    }

    /// How many clients are remembered.
    pub fn len(&self) -> usize {
        self.latest.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    /// Whether no client is remembered.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::future::Future as _;
    use std::sync::Arc;

    fn named(s: &str) -> ClientKey {
        ClientKey::Named(s.into())
    }

    #[test]
    fn a_client_has_one_job_in_flight_while_the_others_go_first_in_arrival_order() {
        let queue = JobQueue::default();
        for (client, job) in [("a", 1), ("a", 2), ("b", 3), ("c", 4), ("b", 5)] {
            queue.push(named(client), job).unwrap();
        }
        let never = |_: &i32| false;
        let first = queue.pop(never).unwrap();
        assert_eq!((first.client.clone(), first.job), (named("a"), 1));
        // a is in flight: its second job waits, b and c go.
        assert_eq!(queue.pop(never).unwrap().job, 3);
        assert_eq!(queue.pop(never).unwrap().job, 4);
        assert_eq!(queue.in_flight(), 3);
        queue.finish(&named("a"));
        assert_eq!(queue.pop(never).unwrap().job, 2, "a's next, before b's second: b is still in flight");
        queue.finish(&named("b"));
        assert_eq!(queue.pop(never).unwrap().job, 5);
        assert!(queue.is_empty());
    }

    #[test]
    fn abandoned_jobs_are_skipped_and_counted_and_close_ends_pop_and_returns_the_rest() {
        let queue = Arc::new(JobQueue::default());
        for job in 1..=5 {
            queue.push(ClientKey::Anonymous(job), job as i32).unwrap();
        }
        let popped = queue.pop(|&job| job < 4).unwrap();
        assert_eq!((popped.job, queue.abandoned()), (4, 3));
        let waiter = {
            let queue = queue.clone();
            // Job 5's client is free, but it is abandoned too: pop waits.
            std::thread::spawn(move || queue.pop(|_| true).map(|p| p.job))
        };
        std::thread::sleep(std::time::Duration::from_millis(50));
        assert_eq!(queue.close(), Vec::<i32>::new(), "job 5 was dropped by the waiting pop");
        assert_eq!(queue.abandoned(), 4, "and counted at once");
        assert_eq!(waiter.join().unwrap(), None);
        assert_eq!(queue.push(ClientKey::Anonymous(9), 9), Err(9), "closed");
    }

    #[tokio::test(flavor = "current_thread")]
    async fn a_newer_seq_supersedes_older_requests_and_a_stale_one_is_refused() {
        let clients = Clients::default();
        let mut first = clients.admit("page", 1).unwrap();
        let mut sibling = clients.admit("page", 1).unwrap();
        let mut other = clients.admit("other", 1).unwrap();
        let newer = clients.admit("page", 3).unwrap();
        assert_eq!(first.superseded().await, 3);
        assert_eq!(sibling.superseded().await, 3);
        assert_eq!(clients.admit("page", 2).err(), Some(3), "older than the latest");
        let pending = |s: &mut Subscription| {
            let waker = std::task::Waker::noop();
            let mut cx = std::task::Context::from_waker(waker);
            let mut future = std::pin::pin!(s.superseded());
            future.as_mut().poll(&mut cx).is_pending()
        };
        assert!(pending(&mut other), "another client is not superseded");
        let mut newer = newer;
        assert!(pending(&mut newer), "nor is the latest");
        assert_eq!(clients.len(), 2);
    }
}
