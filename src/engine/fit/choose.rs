//! Choosing among a search level's candidates: scored in parallel, taken in order.

use rayon::prelude::*;

/// The first of the highest scoring of `candidates` that beats `centre`, else `centre`: what
/// scoring them one by one in order and keeping any that beats the best so far gives, but
/// scored in parallel. A candidate equal to the centre or to an earlier one (clamped at a
/// limit) is not scored again: it cannot beat itself.
pub(crate) fn best_of<T: Copy + PartialEq + Send + Sync>(
    centre: T,
    candidates: impl IntoIterator<Item = T>,
    score: impl Fn(&T) -> f64 + Sync,
) -> T {
    let mut distinct: Vec<T> = Vec::new();
    for c in candidates {
        if c != centre && !distinct.contains(&c) {
            distinct.push(c);
        }
    }
    let (mut best_score, scores) = rayon::join(
        || score(&centre),
        || distinct.par_iter().map(&score).collect::<Vec<f64>>(),
    );
    let mut best = centre;
    for (c, s) in distinct.into_iter().zip(scores) {
        if s > best_score {
            best_score = s;
            best = c;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::best_of;

    /// One by one in order, keeping any that beats the best so far.
    fn one_by_one(centre: i32, candidates: &[i32], score: impl Fn(&i32) -> f64) -> i32 {
        let (mut best, mut best_score) = (centre, score(&centre));
        for c in candidates {
            let s = score(c);
            if s > best_score {
                best_score = s;
                best = *c;
            }
        }
        best
    }

    #[test]
    fn the_parallel_choice_is_the_one_by_one_choice_with_ties_to_the_first() {
        // Scores with many ties (a coarse hash), some candidates repeated or the centre.
        let score = |c: &i32| f64::from((c.wrapping_mul(2_654_435_761_u32 as i32) >> 28) & 3);
        for centre in 0..40 {
            let candidates: Vec<i32> = (0..25).map(|i| (centre * 7 + i * 13) % 31).collect();
            assert_eq!(
                best_of(centre, candidates.iter().copied(), score),
                one_by_one(centre, &candidates, score),
                "centre {centre}"
            );
        }
        // Nothing beats the centre: it stays, even against an equal score.
        assert_eq!(best_of(5, [1, 2, 3], |_| 1.0), 5);
        // The first of two equal best ones wins.
        assert_eq!(best_of(0, [4, 9, 7], |&c| f64::from(c.min(7))), 9);
    }

    #[test]
    fn repeats_and_the_centre_are_scored_once() {
        let calls = AtomicUsize::new(0);
        let score = |&c: &i32| {
            calls.fetch_add(1, Ordering::Relaxed);
            f64::from(c)
        };
        assert_eq!(best_of(2, [2, 3, 3, 1, 2, 3], score), 3);
        // The centre once, then 3 and 1.
        assert_eq!(calls.load(Ordering::Relaxed), 3);
    }
}
