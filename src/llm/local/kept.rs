//! The keys and values of recent sequences, kept for the next call whose prompt starts with
//! the same tokens: bounded by the positions held, the least recently used dropped first.

use super::model::KvCache;

/// Finished sequences' caches, oldest first.
pub struct KeptCaches {
    caches: Vec<KvCache>,
    /// Most positions held over all caches.
    budget: usize,
}

impl KeptCaches {
    pub fn new(budget: usize) -> Self {
        KeptCaches {
            caches: Vec::new(),
            budget,
        }
    }

    /// The cache that shares the longest prefix with `prompt`, cut to that prefix (at most
    /// `limit` tokens), and the prefix's length; `None` when no cache shares a token. A cache
    /// wholly inside the prefix is taken out (its sequence goes on); one that holds more is
    /// copied up to the prefix and stays, so a call sharing only the start of another
    /// sequence's tokens (a common system prompt) never cuts that sequence's cache short.
    pub fn take(&mut self, prompt: &[u32], limit: usize) -> Option<(KvCache, usize)> {
        let (best, shared) = self
            .caches
            .iter()
            .enumerate()
            .map(|(i, c)| (i, c.shared_prefix(prompt).min(limit)))
            // The most recent of equally long prefixes.
            .max_by_key(|&(i, n)| (n, i))?;
        if shared == 0 {
            return None;
        }
        if shared == self.caches[best].len() {
            return Some((self.caches.remove(best), shared));
        }
        Some((self.caches[best].prefix(shared), shared))
    }

    /// Keeps a finished sequence's cache as the most recent, dropping the kept caches whose
    /// tokens it begins with (it holds all they hold), then the oldest while the positions
    /// held exceed the budget (a cache larger than the budget is not kept).
    pub fn put(&mut self, cache: KvCache) {
        if cache.is_empty() {
            return;
        }
        self.caches
            .retain(|c| cache.shared_prefix(c.tokens()) < c.len());
        self.caches.push(cache);
        while self.positions() > self.budget {
            self.caches.remove(0);
        }
    }

    /// Positions held over all caches.
    pub fn positions(&self) -> usize {
        self.caches.iter().map(KvCache::len).sum()
    }

    pub fn len(&self) -> usize {
        self.caches.len()
    }

    pub fn is_empty(&self) -> bool {
        self.caches.is_empty()
    }

    pub fn clear(&mut self) {
        self.caches.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cache(tokens: &[u32]) -> KvCache {
        let mut c = KvCache::new(2, 8);
        c.push_for_tests(tokens);
        c
    }

    #[test]
    fn takes_the_longest_shared_prefix_cut_to_it() {
        let mut kept = KeptCaches::new(100);
        kept.put(cache(&[1, 2, 3, 4]));
        kept.put(cache(&[1, 2, 9]));
        kept.put(cache(&[7, 7]));
        let (c, n) = kept.take(&[1, 2, 3, 5, 6], 4).expect("a shared prefix");
        assert_eq!(n, 3);
        assert_eq!(c.tokens(), &[1, 2, 3]);
        assert_eq!(c.len(), 3);
        assert_eq!(
            kept.len(),
            3,
            "a cache holding more than the prefix stays, whole"
        );
        let (c, n) = kept.take(&[1, 2, 3, 4, 5], 4).expect("a shared prefix");
        assert_eq!((n, c.len()), (4, 4));
        assert_eq!(
            kept.len(),
            2,
            "a cache wholly inside the prefix is taken out"
        );
        assert!(kept.take(&[5], 1).is_none(), "nothing shares a first token");
        // The limit keeps at least one token to read.
        let (_, n) = kept.take(&[7, 7], 1).expect("shared");
        assert_eq!(n, 1);
    }

    #[test]
    fn drops_the_least_recently_used_over_the_budget() {
        let mut kept = KeptCaches::new(6);
        kept.put(cache(&[1, 1, 1]));
        kept.put(cache(&[2, 2, 2]));
        assert_eq!(kept.positions(), 6);
        kept.put(cache(&[3, 3]));
        assert_eq!(kept.positions(), 5);
        assert!(kept.take(&[1, 1], 1).is_none(), "the oldest went first");
        assert!(kept.take(&[2, 2], 1).is_some());
        kept.put(cache(&[4; 7]));
        assert!(kept.is_empty(), "a cache over the budget is not kept");
        kept.put(cache(&[]));
        assert!(kept.is_empty());
    }

    #[test]
    fn a_cache_that_holds_another_replaces_it() {
        let mut kept = KeptCaches::new(100);
        kept.put(cache(&[1, 2]));
        kept.put(cache(&[1, 3]));
        kept.put(cache(&[1, 2, 3]));
        assert_eq!(kept.len(), 2, "[1, 2] is inside [1, 2, 3]; [1, 3] is not");
        assert_eq!(kept.positions(), 5);
    }
}
