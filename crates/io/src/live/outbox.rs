//! A viewer's outbox: a bounded queue of frames that never makes its producer wait. When it
//! is full the oldest frame is dropped (a live view wants the newest samples) and counted.

use std::collections::VecDeque;

/// Frames waiting for one viewer, at most `capacity` of them.
#[derive(Debug)]
pub struct Outbox {
    frames: VecDeque<Vec<u8>>,
    capacity: usize,
    /// Frames ever pushed.
    pushed: u64,
    /// Frames dropped because the outbox was full.
    overflowed: u64,
}

impl Outbox {
    /// An empty outbox of `capacity` frames (at least one).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            frames: VecDeque::with_capacity(capacity),
            capacity,
            pushed: 0,
            overflowed: 0,
        }
    }

    /// Queues `frame`; when full, drops the oldest frame first. Never blocks.
    pub fn push(&mut self, frame: Vec<u8>) {
        if self.frames.len() == self.capacity {
            self.frames.pop_front();
            self.overflowed += 1;
        }
        self.frames.push_back(frame);
        self.pushed += 1;
    }

    /// Takes up to `n` frames, oldest first, into `out`.
    pub fn take(&mut self, n: usize, out: &mut Vec<Vec<u8>>) {
        let k = n.min(self.frames.len());
        out.extend(self.frames.drain(..k));
    }

    /// Removes every frame; returns how many.
    pub fn clear(&mut self) -> u64 {
        let n = self.frames.len() as u64;
        self.frames.clear();
        n
    }

    /// Frames waiting.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when no frame waits.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Frames ever pushed.
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Frames dropped because the outbox was full.
    pub fn overflowed(&self) -> u64 {
        self.overflowed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_outbox_drops_the_oldest_and_counts_it() {
        let mut o = Outbox::new(3);
        for i in 0..10u8 {
            o.push(vec![i]);
        }
        assert_eq!(o.len(), 3);
        assert_eq!(o.pushed(), 10);
        assert_eq!(o.overflowed(), 7);
        let mut got = Vec::new();
        o.take(2, &mut got);
        // The newest survive, in order (a drop-newest queue would keep 0, 1, 2).
        assert_eq!(got, vec![vec![7], vec![8]]);
        assert_eq!(o.clear(), 1);
        assert!(o.is_empty());
        // Every frame pushed is either still queued, taken, or counted as dropped.
        assert_eq!(o.pushed(), o.overflowed() + got.len() as u64 + 1);
    }
}
