//! The uniform replay buffer (docs/reference-model.md §6: 500,000 transitions, uniform sampling).
//!
//! Observations are stored once, in a ring of slots: slot k holds o_k and, when a step left
//! it, the action, reward and end flag of that step; its successor slot holds o_{k+1}. A
//! transition exists only where the successor belongs to the same episode, so the pair
//! (last observation → next episode's first) that TF-Agents masks out of the loss is never
//! sampled. The ring keeps `capacity` transitions with `capacity + 1` slots.

use brooks::Rng;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    capacity: usize,
    width: usize,
    observations: Vec<f32>,
    actions: Vec<u8>,
    rewards: Vec<f32>,
    ends: Vec<bool>,
    /// A transition leaves this slot.
    valid: Vec<bool>,
    /// Slots written so far (the ring wraps at capacity + 1).
    written: u64,
    /// The slot of the newest observation, when its episode is still open.
    open: Option<usize>,
}

/// A sampled batch, row-major.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub observations: Vec<f32>,
    pub actions: Vec<u8>,
    pub rewards: Vec<f32>,
    pub next_observations: Vec<f32>,
    /// The step ended the episode (terminal, or a time-out treated as terminal).
    pub ends: Vec<bool>,
}

impl Replay {
    pub fn new(capacity: usize, width: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            width,
            observations: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            ends: Vec::new(),
            valid: Vec::new(),
            written: 0,
            open: None,
        }
    }

    fn slots(&self) -> usize {
        self.capacity + 1
    }

    /// Transitions kept at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Values per observation.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Slots in use.
    pub fn len(&self) -> usize {
        self.valid.len()
    }

    pub fn is_empty(&self) -> bool {
        self.valid.is_empty()
    }

    /// Transitions that can be sampled.
    pub fn transitions(&self) -> usize {
        self.valid.iter().filter(|v| **v).count()
    }

    fn push_slot(&mut self, observation: &[f32]) -> usize {
        let slot = (self.written % self.slots() as u64) as usize;
        self.written += 1;
        if slot == self.valid.len() {
            self.observations.extend_from_slice(&observation[..self.width]);
            self.actions.push(0);
            self.rewards.push(0.0);
            self.ends.push(false);
            self.valid.push(false);
        } else {
            self.observations[slot * self.width..(slot + 1) * self.width].copy_from_slice(&observation[..self.width]);
            self.valid[slot] = false;
        }
        slot
    }

    /// The first observation of an episode.
    pub fn start_episode(&mut self, observation: &[f32]) {
        self.open = Some(self.push_slot(observation));
    }

    /// A step from the newest observation. `terminal` ends the bootstrap (the TD target is
    /// the reward alone); `episode_over` closes the episode, so that the next observation
    /// stored (a reset) does not link to this one. Ignored when no episode is open.
    pub fn push_step(&mut self, action: u8, reward: f32, next_observation: &[f32], terminal: bool, episode_over: bool) {
        let Some(from) = self.open else { return };
        let to = self.push_slot(next_observation);
        self.actions[from] = action;
        self.rewards[from] = reward;
        self.ends[from] = terminal;
        self.valid[from] = true;
        self.open = if episode_over { None } else { Some(to) };
    }

    /// `size` transitions drawn uniformly with replacement. Returns false when there is none.
    pub fn sample(&self, size: usize, rng: &mut Rng, batch: &mut Batch) -> bool {
        if self.transitions() == 0 {
            return false;
        }
        let w = self.width;
        batch.observations.clear();
        batch.next_observations.clear();
        batch.actions.clear();
        batch.rewards.clear();
        batch.ends.clear();
        let n = self.valid.len();
        while batch.actions.len() < size {
            let k = rng.gen_range(0..n);
            if !self.valid[k] {
                continue;
            }
            let next = (k + 1) % n.max(1);
            let next = if n < self.slots() { k + 1 } else { next };
            batch
                .observations
                .extend_from_slice(&self.observations[k * w..(k + 1) * w]);
            batch
                .next_observations
                .extend_from_slice(&self.observations[next * w..(next + 1) * w]);
            batch.actions.push(self.actions[k]);
            batch.rewards.push(self.rewards[k]);
            batch.ends.push(self.ends[k]);
        }
        true
    }

    /// A compact encoding for checkpoints: observations are sparse (most envelope bins are
    /// silent), so each is a 128-bit mask of its non-zero entries and their values.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let header = [
            self.capacity as u64,
            self.width as u64,
            self.written,
            self.valid.len() as u64,
            self.open.map_or(u64::MAX, |s| s as u64),
        ];
        for h in header {
            out.extend_from_slice(&h.to_le_bytes());
        }
        for k in 0..self.valid.len() {
            out.push(self.actions[k]);
            out.extend_from_slice(&self.rewards[k].to_le_bytes());
            out.push(u8::from(self.ends[k]) | (u8::from(self.valid[k]) << 1));
            let obs = &self.observations[k * self.width..(k + 1) * self.width];
            let mut mask = [0u8; 16];
            for (i, v) in obs.iter().enumerate().take(128) {
                if v.to_bits() != 0 {
                    mask[i / 8] |= 1 << (i % 8);
                }
            }
            out.extend_from_slice(&mask);
            for v in obs.iter().take(128).filter(|v| v.to_bits() != 0) {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    /// The inverse of [`Replay::encode`]; `None` for bytes it did not write (including any
    /// non-finite reward or observation value).
    pub fn decode(bytes: &[u8]) -> Option<Self> {
        let mut at = 0usize;
        let mut take = |n: usize| -> Option<&[u8]> {
            let s = bytes.get(at..at.checked_add(n)?)?;
            at += n;
            Some(s)
        };
        let mut header = [0u64; 5];
        for h in header.iter_mut() {
            *h = u64::from_le_bytes(take(8)?.try_into().ok()?);
        }
        let [capacity, width, written, slots, open] = header;
        let (capacity, width, slots) = (
            usize::try_from(capacity).ok()?,
            usize::try_from(width).ok()?,
            usize::try_from(slots).ok()?,
        );
        if width > 128 || slots > capacity.checked_add(1)? {
            return None;
        }
        let mut replay = Self::new(capacity, width);
        replay.written = written;
        replay.open = if open == u64::MAX {
            None
        } else {
            Some(usize::try_from(open).ok()?).filter(|s| *s < slots)
        };
        if open != u64::MAX && replay.open.is_none() {
            return None;
        }
        for _ in 0..slots {
            let action = take(1)?[0];
            let reward = finite_f32(take(4)?)?;
            let flags = take(1)?[0];
            let mask: [u8; 16] = take(16)?.try_into().ok()?;
            let mut obs = vec![0.0f32; width];
            for (i, v) in obs.iter_mut().enumerate() {
                if mask[i / 8] & (1 << (i % 8)) != 0 {
                    *v = finite_f32(take(4)?)?;
                }
            }
            replay.observations.extend_from_slice(&obs);
            replay.actions.push(action);
            replay.rewards.push(reward);
            replay.ends.push(flags & 1 != 0);
            replay.valid.push(flags & 2 != 0);
        }
        (at == bytes.len()).then_some(replay)
    }
}

/// A little-endian f32, `None` unless finite: Brooks never stores a non-finite value, and
/// one read from a checkpoint would poison every TD target.
fn finite_f32(bytes: &[u8]) -> Option<f32> {
    Some(f32::from_le_bytes(bytes.try_into().ok()?)).filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::SeedTree;

    fn obs(v: f32) -> Vec<f32> {
        let mut o = vec![0.0; 4];
        o[0] = v;
        o
    }

    #[test]
    fn episode_boundaries_are_never_sampled() {
        let mut r = Replay::new(100, 4);
        r.start_episode(&obs(1.0));
        r.push_step(0, 0.0, &obs(2.0), false, false);
        r.push_step(1, 2.0, &obs(3.0), true, true);
        r.start_episode(&obs(10.0));
        r.push_step(1, 0.0, &obs(11.0), false, false);
        assert_eq!(r.transitions(), 3);
        let mut b = Batch::default();
        assert!(r.sample(500, &mut SeedTree::new(1).rng(), &mut b));
        for i in 0..500 {
            let (s, s2) = (b.observations[4 * i], b.next_observations[4 * i]);
            assert_eq!(
                s2,
                s + 1.0,
                "a transition links consecutive observations of one episode"
            );
            assert_eq!(b.ends[i], s == 2.0);
        }
    }

    #[test]
    fn the_ring_keeps_the_newest_transitions() {
        let mut r = Replay::new(5, 4);
        r.start_episode(&obs(0.0));
        for i in 1..=20 {
            r.push_step(0, i as f32, &obs(i as f32), false, false);
        }
        assert_eq!(r.len(), 6);
        assert_eq!(r.transitions(), 5);
        let mut b = Batch::default();
        r.sample(200, &mut SeedTree::new(2).rng(), &mut b);
        assert!(b.rewards.iter().all(|x| *x >= 16.0), "only the five newest remain");
        for i in 0..200 {
            assert_eq!(b.next_observations[4 * i], b.observations[4 * i] + 1.0);
        }
    }

    #[test]
    fn the_checkpoint_encoding_round_trips() {
        let mut r = Replay::new(7, 4);
        r.start_episode(&[0.0, 0.5, 0.0, 1.25]);
        for i in 0..10 {
            r.push_step((i % 2) as u8, 0.5 * i as f32, &obs(i as f32), i == 4, i == 4);
            if i == 4 {
                r.start_episode(&obs(-1.0));
            }
        }
        let back = Replay::decode(&r.encode()).unwrap();
        assert_eq!(back, r);
        assert!(Replay::decode(&r.encode()[..20]).is_none());
        // Non-finite values (never stored by a run) are refused, in rewards and observations.
        for (reward, value) in [(f32::NAN, 1.0), (0.0, f32::INFINITY)] {
            let mut bad = Replay::new(7, 4);
            bad.start_episode(&obs(0.0));
            bad.push_step(0, reward, &obs(value), false, false);
            assert!(
                Replay::decode(&bad.encode()).is_none(),
                "reward {reward}, value {value}"
            );
        }
    }
}
