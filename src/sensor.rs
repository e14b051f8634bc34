//! `Sensor`: what the world hands over (a stimulus) → what the agent perceives.

/// A sensor turns a stimulus into a percept, writing into a percept the agent allocated once
/// (so the per-step path allocates nothing). A bat's cochlea is a sensor; so is a camera
/// model or a whisker array. Sensors may keep state between calls (filters, adaptation),
/// but must be deterministic: equal stimuli after equal resets give equal percepts.
///
/// An ear that turns each microphone's samples into an envelope, the loudest |sample| of every 4:
///
/// ```
/// use brooks::{BinauralEnvelope, Sensor};
///
/// /// One call's recording: both microphones' samples, in the recording's units.
/// struct Waveform {
///     left: Vec<f64>,
///     right: Vec<f64>,
/// }
///
/// struct PeakEar {
///     samples_per_bin: usize,
///     bins: usize,
/// }
///
/// impl Sensor for PeakEar {
///     type Stimulus = Waveform;
///     type Percept = BinauralEnvelope;
///
///     fn blank_percept(&self) -> BinauralEnvelope {
///         BinauralEnvelope::zeros(self.bins)
///     }
///     fn sense(&mut self, stimulus: &Waveform, percept: &mut BinauralEnvelope) {
///         let n = self.samples_per_bin;
///         for (ear, out) in [(&stimulus.left, &mut percept.left), (&stimulus.right, &mut percept.right)] {
///             for (i, bin) in out.iter_mut().enumerate() {
///                 // Every bin is written, silent (0) past the end of a short recording.
///                 *bin = ear.iter().skip(i * n).take(n).fold(0.0f64, |m, v| m.max(v.abs()));
///             }
///         }
///     }
/// }
///
/// let mut ear = PeakEar { samples_per_bin: 4, bins: 3 };
/// let mut percept = ear.blank_percept();
/// let call = Waveform {
///     left: vec![0.0, 0.5, -1.0, 0.25, 0.0, 0.0, 0.125, 0.0],
///     right: vec![0.0, 0.25, 0.0, 0.0, 0.0, 0.0, -0.5, 0.0],
/// };
/// ear.sense(&call, &mut percept);
/// assert_eq!(percept.left, [1.0, 0.125, 0.0]);
/// assert_eq!(percept.right, [0.25, 0.5, 0.0]);
/// ```
pub trait Sensor {
    /// What the world delivers to this sensor each step (e.g. a binaural waveform).
    type Stimulus: ?Sized;
    /// What the sensor produces (e.g. a binaural envelope).
    type Percept;

    /// A percept of the right shape, filled with the sensor's "nothing heard" value.
    fn blank_percept(&self) -> Self::Percept;

    /// Process one stimulus. `percept` is the one the caller keeps from step to step (the
    /// previous percept, or a blank one): write all of it.
    fn sense(&mut self, stimulus: &Self::Stimulus, percept: &mut Self::Percept);

    /// Called at the start of every episode.
    fn reset(&mut self) {}
}

/// A sensor that senses several stimuli in one call, faster than one at a time (the stimuli
/// share SIMD lanes), with the same percepts bit for bit. [`crate::BatchSelectionEnv`] steps
/// many environments through one.
///
/// Only for sensors whose percept depends on the stimulus alone: one instance senses the
/// stimuli of many agents, so nothing may carry over from one call, or one episode, to the
/// next.
pub trait BatchSensor: Sensor {
    /// How many stimuli a call gains from at most: callers group by it (a batch larger than
    /// this is still sensed right, at no further gain).
    fn batch_width(&self) -> usize;

    /// Sense `stimuli[i]` into `percepts[i]` for every i, exactly as [`Sensor::sense`] would
    /// one at a time. The two slices have the same length.
    fn sense_batch(&mut self, stimuli: &[&Self::Stimulus], percepts: &mut [&mut Self::Percept]);
}
