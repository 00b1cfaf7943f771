//! Stochastic frame skipping (paper section 5.1): each agent step repeats the action for k
//! emulator frames, k drawn uniformly from [low, high] (the paper: 2..4), rewards summed.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::error::{CoreError, Result};

/// Draws the number of frames each step repeats its action.
#[derive(Debug)]
pub struct SkipSampler {
    low: u32,
    high: u32,
    rng: StdRng,
}

impl SkipSampler {
    /// `low..=high` inclusive; `low == high` is a fixed skip.
    pub fn new(low: u32, high: u32, seed: u64) -> Result<Self> {
        if low < 1 {
            return Err(CoreError::invalid("frame_skip", format!("low = {low}"), "low >= 1"));
        }
        if low > high {
            return Err(CoreError::invalid(
                "frame_skip",
                format!("({low}, {high})"),
                "(low, high) with 1 <= low <= high",
            ));
        }
        Ok(SkipSampler { low, high, rng: StdRng::seed_from_u64(seed) })
    }

    pub fn bounds(&self) -> (u32, u32) {
        (self.low, self.high)
    }

    pub fn reseed(&mut self, seed: u64) {
        self.rng = StdRng::seed_from_u64(seed);
    }

    pub fn sample(&mut self) -> u32 {
        if self.low == self.high {
            self.low
        } else {
            self.rng.random_range(self.low..=self.high)
        }
    }
}

/// What the frame-skip loop needs of an emulator. Screens go to numbered slots:
/// slot 0 is the last frame of a step, slot 1 the one before it (for max-pooling).
pub trait Emulator {
    type Error;
    fn act(&mut self, action: usize) -> std::result::Result<f64, Self::Error>;
    fn game_over(&mut self) -> std::result::Result<bool, Self::Error>;
    fn grab(&mut self, slot: usize) -> std::result::Result<(), Self::Error>;
}

/// The result of one agent step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// Sum of the per-frame rewards.
    pub reward: f64,
    /// The skip drawn for this step.
    pub skip: u32,
    /// Frames actually emulated (fewer than `skip` when the game ended early).
    pub frames: u32,
    pub game_over: bool,
    /// Slot 1 holds the frame before the last one and should be max-pooled with slot 0.
    pub pooled: bool,
}

/// One agent step: repeat `action` for a drawn number of frames, stop early at game over,
/// grab the last screen (and the one before it when `max_pool`).
pub fn skip_step<E: Emulator>(
    emu: &mut E,
    sampler: &mut SkipSampler,
    action: usize,
    max_pool: bool,
) -> std::result::Result<StepOutcome, E::Error> {
    let skip = sampler.sample();
    let mut reward = 0.0;
    let mut frames = 0;
    let mut game_over = false;
    let mut pooled = false;
    for i in 0..skip {
        reward += emu.act(action)?;
        frames += 1;
        game_over = emu.game_over()?;
        if game_over {
            break;
        }
        if max_pool && i + 2 == skip {
            emu.grab(1)?;
            pooled = true;
        }
    }
    emu.grab(0)?;
    Ok(StepOutcome { reward, skip, frames, game_over, pooled })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tiny deterministic game: reward = action each frame, over after `length` frames;
    /// the "screen" is the frame counter.
    struct Counter {
        frame: u32,
        length: u32,
        screens: [u32; 2],
    }

    impl Emulator for Counter {
        type Error = ();
        fn act(&mut self, action: usize) -> std::result::Result<f64, ()> {
            self.frame += 1;
            Ok(action as f64)
        }
        fn game_over(&mut self) -> std::result::Result<bool, ()> {
            Ok(self.frame >= self.length)
        }
        fn grab(&mut self, slot: usize) -> std::result::Result<(), ()> {
            self.screens[slot] = self.frame;
            Ok(())
        }
    }

    #[test]
    fn skips_are_uniform_and_reproducible() {
        let mut a = SkipSampler::new(2, 4, 7).unwrap();
        let mut b = SkipSampler::new(2, 4, 7).unwrap();
        let mut counts = [0usize; 3];
        for _ in 0..30_000 {
            let k = a.sample();
            assert_eq!(k, b.sample());
            counts[(k - 2) as usize] += 1;
        }
        for c in counts {
            assert!((9_500..10_500).contains(&c), "{counts:?}");
        }
        let mut c = SkipSampler::new(2, 4, 8).unwrap();
        let mut a = SkipSampler::new(2, 4, 7).unwrap();
        let same = (0..100).filter(|_| a.sample() == c.sample()).count();
        assert!(same < 100);
    }

    #[test]
    fn rejects_bad_bounds() {
        assert!(SkipSampler::new(0, 3, 0).is_err());
        assert!(SkipSampler::new(4, 2, 0).is_err());
        assert_eq!(SkipSampler::new(3, 3, 0).unwrap().sample(), 3);
    }

    #[test]
    fn step_sums_rewards_pools_and_stops_at_game_over() {
        let mut emu = Counter { frame: 0, length: 1000, screens: [0; 2] };
        let mut s = SkipSampler::new(4, 4, 0).unwrap();
        let out = skip_step(&mut emu, &mut s, 2, true).unwrap();
        assert_eq!(out, StepOutcome { reward: 8.0, skip: 4, frames: 4, game_over: false, pooled: true });
        assert_eq!(emu.screens, [4, 3]);

        let mut emu = Counter { frame: 0, length: 2, screens: [0; 2] };
        let out = skip_step(&mut emu, &mut s, 1, true).unwrap();
        assert_eq!(out.frames, 2);
        assert!(out.game_over);
        assert!(!out.pooled);
        assert_eq!(emu.screens[0], 2);
    }
}
