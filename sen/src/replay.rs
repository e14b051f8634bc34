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

/// `size` transitions drawn uniformly with replacement from all of `replays` together (the
/// rings of the environments a run collects from), as if their slots were one list in the
/// order given: a slot drawn uniformly, drawn again when no transition leaves it. One ring
/// draws exactly what [`Replay::sample`] draws. Returns false when no ring has a transition,
/// or when the rings' observations are not all of one width (a batch's rows must be).
pub fn sample_from(replays: &[Replay], size: usize, rng: &mut Rng, batch: &mut Batch) -> bool {
    let slots: usize = replays.iter().map(|r| r.valid.len()).sum();
    let one_width = replays.windows(2).all(|w| w[0].width == w[1].width);
    if !one_width || !replays.iter().any(|r| r.valid.contains(&true)) {
        return false;
    }
    batch.observations.clear();
    batch.next_observations.clear();
    batch.actions.clear();
    batch.rewards.clear();
    batch.ends.clear();
    while batch.actions.len() < size {
        let mut k = rng.gen_range(0..slots);
        let Some(ring) = replays.iter().find(|r| {
            let inside = k < r.valid.len();
            if !inside {
                k -= r.valid.len();
            }
            inside
        }) else {
            continue;
        };
        if !ring.valid[k] {
            continue;
        }
        let (w, n) = (ring.width, ring.valid.len());
        let next = if n < ring.slots() { k + 1 } else { (k + 1) % n };
        batch
            .observations
            .extend_from_slice(&ring.observations[k * w..(k + 1) * w]);
        batch
            .next_observations
            .extend_from_slice(&ring.observations[next * w..(next + 1) * w]);
        batch.actions.push(ring.actions[k]);
        batch.rewards.push(ring.rewards[k]);
        batch.ends.push(ring.ends[k]);
    }
    true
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
        sample_from(std::slice::from_ref(self), size, rng, batch)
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

    #[test]
    fn rings_of_different_widths_give_no_batch() {
        let (mut a, mut b) = (Replay::new(10, 4), Replay::new(10, 3));
        a.start_episode(&obs(0.0));
        a.push_step(0, 1.0, &obs(1.0), false, false);
        b.start_episode(&[0.0; 3]);
        b.push_step(0, 1.0, &[1.0; 3], false, false);
        let mut batch = Batch::default();
        let mut rng = SeedTree::new(3).rng();
        assert!(sample_from(std::slice::from_ref(&a), 8, &mut rng, &mut batch));
        assert!(!sample_from(&[a, b], 8, &mut rng, &mut batch));
    }

    proptest::proptest! {
        /// Rings filled as a run of several environments fills them (each ring its own
        /// environment's episodes, of any length, wrapping at any capacity): every transition
        /// drawn from all of them together links two consecutive observations of one episode
        /// of one environment, and every ring with a transition is drawn from.
        #[test]
        fn transitions_drawn_from_several_rings_never_cross_rings_or_episodes(
            capacity in 1usize..40,
            episodes in proptest::collection::vec(proptest::collection::vec(1usize..12, 1..6), 1..5),
            seed in 0u64..1000,
        ) {
            // Enough that a ring holding one of the at most 4 × 39 transitions is missed
            // with a chance below 1e-11.
            const DRAWS: usize = 4000;
            // An observation names its ring, episode and step: [ring, episode, step, 0].
            let rings: Vec<Replay> = episodes
                .iter()
                .enumerate()
                .map(|(ring, lengths)| {
                    let mut r = Replay::new(capacity, 4);
                    for (episode, &steps) in lengths.iter().enumerate() {
                        let o = |step: usize| [ring as f32, episode as f32, step as f32, 0.0];
                        r.start_episode(&o(0));
                        for step in 1..=steps {
                            r.push_step(0, step as f32, &o(step), step == steps, step == steps);
                        }
                    }
                    r
                })
                .collect();
            let mut b = Batch::default();
            proptest::prop_assert!(sample_from(&rings, DRAWS, &mut SeedTree::new(seed).rng(), &mut b));
            let mut seen = vec![false; rings.len()];
            for i in 0..DRAWS {
                let (from, to) = (&b.observations[4 * i..4 * i + 4], &b.next_observations[4 * i..4 * i + 4]);
                proptest::prop_assert_eq!((from[0], from[1]), (to[0], to[1]));
                proptest::prop_assert_eq!(to[2], from[2] + 1.0);
                proptest::prop_assert_eq!(b.rewards[i], to[2]);
                seen[from[0] as usize] = true;
            }
            for (ring, r) in rings.iter().enumerate() {
                proptest::prop_assert_eq!(seen[ring], r.transitions() > 0, "ring {}", ring);
            }
        }
    }
}
