//! Values computed once and shared by the threads of one search: a key's value is the
//! same whichever thread asks, so a value computed twice by two threads at once is only
//! work lost, never a different answer.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Mutex;

/// A map from keys to the values computed for them.
pub struct Memo<K, V>(Mutex<HashMap<K, V>>);

impl<K, V> Default for Memo<K, V> {
    fn default() -> Self {
        Self(Mutex::new(HashMap::new()))
    }
}

impl<K: Eq + Hash, V: Copy> Memo<K, V> {
    /// The value kept for `key`, or `compute`'s, then kept. The lock is not held while
    /// computing.
    pub fn get_or_compute(&self, key: K, compute: impl FnOnce() -> V) -> V {
        // A poisoned lock only means another thread panicked mid-insert: compute again.
        if let Some(v) = self.0.lock().ok().and_then(|m| m.get(&key).copied()) {
            return v;
        }
        let v = compute();
        if let Ok(mut m) = self.0.lock() {
            m.insert(key, v);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_is_computed_once_per_key() {
        let memo = Memo::default();
        let mut calls = 0;
        for key in [1, 2, 1, 1, 2, 3] {
            let v = memo.get_or_compute(key, || {
                calls += 1;
                key * 10
            });
            assert_eq!(v, key * 10);
        }
        assert_eq!(calls, 3);
    }
}
