//! A bounded cache of decoded frames, so long sequences stream: frames are decoded on demand
//! and the least recently used are dropped once the cache holds more than its byte budget.
//!
//! The workbench keeps the frames around the one shown (stepping back and forth, replaying a
//! few frames) without ever holding a whole sequence: at the default 512 MiB that is 20
//! frames of 4 cameras at 1920x1080, 170 at 640x480.

use std::collections::VecDeque;
use std::sync::Arc;

use image::RgbImage;

/// Default budget: a fraction of a desktop's memory that still holds a few seconds of 4
/// full-HD cameras.
pub const DEFAULT_BUDGET_BYTES: usize = 512 << 20;

/// One frame's images of every camera.
pub type FrameImages = Arc<Vec<RgbImage>>;

pub struct FrameCache {
    budget_bytes: usize,
    bytes: usize,
    /// Most recently used last. Keys: (project generation key, frame index).
    entries: VecDeque<(u64, usize, FrameImages)>,
}

fn size_of(images: &[RgbImage]) -> usize {
    images.iter().map(|i| i.as_raw().len()).sum()
}

impl Default for FrameCache {
    fn default() -> Self {
        Self::new(DEFAULT_BUDGET_BYTES)
    }
}

impl FrameCache {
    pub fn new(budget_bytes: usize) -> Self {
        Self {
            budget_bytes,
            bytes: 0,
            entries: VecDeque::new(),
        }
    }

    /// Bytes of pixels held.
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The frame's images, decoding them with `load` when they are not held. `key` names what
    /// the images depend on (which files): entries of another key are never returned.
    pub fn get_or_load<E>(
        &mut self,
        key: u64,
        frame: usize,
        load: impl FnOnce() -> Result<Vec<RgbImage>, E>,
    ) -> Result<FrameImages, E> {
        if let Some(i) = self
            .entries
            .iter()
            .position(|(k, f, _)| *k == key && *f == frame)
        {
            let entry = self.entries.remove(i).expect("index from position");
            let images = entry.2.clone();
            self.entries.push_back(entry);
            return Ok(images);
        }
        let images = Arc::new(load()?);
        self.bytes += size_of(&images);
        self.entries.push_back((key, frame, images.clone()));
        // Always keep the newest frame, even if it alone is over the budget.
        while self.bytes > self.budget_bytes && self.entries.len() > 1 {
            if let Some((_, _, old)) = self.entries.pop_front() {
                self.bytes -= size_of(&old);
            }
        }
        Ok(images)
    }

    pub fn clear(&mut self) {
        self.entries.clear();
        self.bytes = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(value: u8) -> Vec<RgbImage> {
        vec![RgbImage::from_pixel(10, 10, image::Rgb([value; 3]))]
    }

    #[test]
    fn holds_at_most_its_budget_and_drops_the_least_recently_used() {
        // Each frame is 300 bytes: a budget of 1000 holds 3.
        let mut cache = FrameCache::new(1000);
        let mut loads = 0;
        for f in 0..5 {
            cache
                .get_or_load(1, f, || -> Result<_, ()> {
                    loads += 1;
                    Ok(frame(f as u8))
                })
                .unwrap();
        }
        assert_eq!((cache.len(), cache.bytes(), loads), (3, 900, 5));
        // Frame 2 is held: no load, and it becomes the most recent.
        let again = cache
            .get_or_load(1, 2, || -> Result<_, ()> { panic!("reloaded") })
            .unwrap();
        assert_eq!(again[0].get_pixel(0, 0).0, [2; 3]);
        cache
            .get_or_load(1, 7, || -> Result<_, ()> { Ok(frame(7)) })
            .unwrap();
        // Frame 3 was the least recently used, so it went.
        let mut reloaded = false;
        cache
            .get_or_load(1, 3, || -> Result<_, ()> {
                reloaded = true;
                Ok(frame(3))
            })
            .unwrap();
        assert!(reloaded);
        // Another key is another set of files.
        let other = cache
            .get_or_load(2, 2, || -> Result<_, ()> { Ok(frame(99)) })
            .unwrap();
        assert_eq!(other[0].get_pixel(0, 0).0, [99; 3]);
        assert!(cache.bytes() <= 1000);
    }

    #[test]
    fn a_failed_load_caches_nothing() {
        let mut cache = FrameCache::new(1000);
        assert!(cache.get_or_load(1, 0, || Err("unreadable")).is_err());
        assert!(cache.is_empty());
    }
}
