//! Results shared by every request for the same scene, computed once: the exact
//! reference (with its (s, t) map), the comparison. A value being computed is awaited by
//! each request that wants it (`tokio::sync::OnceCell`); if the request computing it
//! goes away (superseded, disconnected), its future is dropped and the next waiter
//! computes it instead, so no one waits on work that no one does.
//!
//! The last few values are kept, and at most a budget of pixels in all (a 4096²
//! reference holds about 750 MB with its (s, t) map), the newest always.

use crate::scene::Sha256Digest;
use std::collections::VecDeque;
use std::future::Future;
use std::sync::{Arc, Mutex};
use tokio::sync::OnceCell;

type Cell<V> = Arc<OnceCell<Arc<V>>>;

/// Values by scene identity; see the module notes.
pub struct Cache<V> {
    entries: Mutex<VecDeque<(Sha256Digest, u64, Cell<V>)>>,
    max_entries: usize,
    max_pixels: u64,
}

impl<V> Cache<V> {
    /// A cache of at most `max_entries` values and `max_pixels` pixels in all.
    pub fn new(max_entries: usize, max_pixels: u64) -> Cache<V> {
        Cache { entries: Mutex::new(VecDeque::new()), max_entries: max_entries.max(1), max_pixels }
    }

    fn cell(&self, key: Sha256Digest, pixels: u64) -> Cell<V> {
        let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = entries.iter().position(|(k, _, _)| *k == key) {
            let entry = entries.remove(i).expect("found");
            let cell = entry.2.clone();
            entries.push_back(entry);
            return cell;
        }
        let cell = Cell::default();
        entries.push_back((key, pixels, cell.clone()));
        while entries.len() > self.max_entries
            || (entries.len() > 1 && entries.iter().map(|e| e.1).sum::<u64>() > self.max_pixels)
        {
            entries.pop_front();
        }
        cell
    }

    /// The value for `key` (a scene of `pixels` pixels), computed by `compute` unless
    /// it is known or being computed; and whether it was known already.
    pub async fn get<E, F: Future<Output = Result<V, E>>>(
        &self,
        key: Sha256Digest,
        pixels: u64,
        compute: impl FnOnce() -> F,
    ) -> Result<(Arc<V>, bool), E> {
        let cell = self.cell(key, pixels);
        if let Some(v) = cell.get() {
            return Ok((v.clone(), true));
        }
        let value = cell.get_or_try_init(|| async { compute().await.map(Arc::new) }).await?;
        Ok((value.clone(), false))
    }

    /// How many values are kept (or being computed).
    #[cfg(test)]
    fn len(&self) -> usize {
        self.entries.lock().unwrap_or_else(|e| e.into_inner()).len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn key(n: u8) -> Sha256Digest {
        Sha256Digest([n; 32])
    }

    #[tokio::test(flavor = "current_thread")]
    async fn a_value_is_computed_once_for_every_waiter_and_kept() {
        let cache = Cache::new(4, 1000);
        let runs = AtomicUsize::new(0);
        let compute = || async {
            runs.fetch_add(1, Ordering::SeqCst);
            tokio::task::yield_now().await;
            Ok::<_, ()>(42)
        };
        let (a, b) = tokio::join!(cache.get(key(1), 10, compute), cache.get(key(1), 10, compute));
        assert_eq!((*a.unwrap().0, *b.unwrap().0), (42, 42));
        assert_eq!(runs.load(Ordering::SeqCst), 1);
        assert_eq!(cache.get(key(1), 10, compute).await.map(|(v, known)| (*v, known)), Ok((42, true)));
        assert_eq!(runs.load(Ordering::SeqCst), 1);
    }

    #[tokio::test(flavor = "current_thread")]
    async fn a_computation_dropped_by_its_requester_is_taken_over_by_the_next() {
        let cache = Cache::new(4, 1000);
        let (started, finished) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let compute = || async {
            started.fetch_add(1, Ordering::SeqCst);
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
            finished.fetch_add(1, Ordering::SeqCst);
            Ok::<_, ()>(7)
        };
        let abandoned = tokio::time::timeout(std::time::Duration::from_millis(1), cache.get(key(2), 1, compute)).await;
        assert!(abandoned.is_err(), "timed out, so dropped");
        assert_eq!(*cache.get(key(2), 1, compute).await.unwrap().0, 7);
        assert_eq!((started.load(Ordering::SeqCst), finished.load(Ordering::SeqCst)), (2, 1));
        // An error is not kept: the next request tries again.
        let failing = || async { Err::<i32, &str>("no") };
        assert_eq!(cache.get(key(3), 1, failing).await.err(), Some("no"));
        assert_eq!(*cache.get(key(3), 1, || async { Ok::<_, &str>(3) }).await.unwrap().0, 3);
    }

    #[tokio::test(flavor = "current_thread")]
    async fn the_oldest_values_go_beyond_the_count_or_the_pixel_budget_but_never_the_newest() {
        let cache = Cache::new(2, 100);
        let value = |v: i32| move || async move { Ok::<_, ()>(v) };
        for n in 1..=3 {
            cache.get(key(n), 10, value(n as i32)).await.unwrap();
        }
        assert_eq!(cache.len(), 2, "at most two");
        assert!(cache.get(key(1), 10, value(-1)).await.map(|(v, known)| (*v, known)) == Ok((-1, false)));
        cache.get(key(9), 500, value(9)).await.unwrap();
        assert_eq!(cache.len(), 1, "500 pixels alone are over the budget, and are kept: the newest");
        assert_eq!(cache.get(key(9), 500, value(0)).await.map(|(v, known)| (*v, known)), Ok((9, true)));
    }
}
