//! Stochastic frame skipping (paper section 5.1): each agent step repeats the action for k
//! emulator frames, k drawn uniformly from [low, high] (the paper: 2..4), rewards summed.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::error::{CoreError, Result};
use crate::screens::Screens;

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

/// What the frame-skip loop needs of an emulator with a palette-indexed screen (ALE): actions,
/// the game-over flag, and the current screen as palette indices or as RGB. Screens are written
/// into the caller's buffers, row-major: `height * width` indices, `height * width * 3` bytes.
/// A host failure inside a call comes back as [`CoreError::Host`].
pub trait Emulator {
    fn act(&mut self, action: usize) -> Result<f64>;
    fn game_over(&mut self) -> Result<bool>;
    /// The current screen as palette indices (ALE's `getScreen`).
    fn screen(&mut self, out: &mut [u8]) -> Result<()>;
    /// The current screen as interleaved RGB (ALE's `getScreenRGB`).
    fn screen_rgb(&mut self, out: &mut [u8]) -> Result<()>;
    /// Run pixel work that touches no emulator state; a host may release its locks meanwhile
    /// (the Python binding releases the GIL).
    fn detached<T: Send>(&mut self, work: impl FnOnce() -> T + Send) -> T {
        work()
    }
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
/// grab the last screen into slot 0 of `screens` (and the one before it into slot 1 when
/// `max_pool`).
pub fn skip_step<E: Emulator>(
    emu: &mut E,
    sampler: &mut SkipSampler,
    screens: &mut Screens,
    action: usize,
    max_pool: bool,
) -> Result<StepOutcome> {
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
            screens.grab(emu, 1)?;
            pooled = true;
        }
    }
    screens.grab(emu, 0)?;
    Ok(StepOutcome { reward, skip, frames, game_over, pooled })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fake_emulator::FakeAtari;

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
        let mut emu = FakeAtari::new(4, 4, 1000);
        let mut screens = Screens::new(4, 4, (0, 4)).unwrap();
        let mut s = SkipSampler::new(4, 4, 0).unwrap();
        let out = skip_step(&mut emu, &mut s, &mut screens, 2, true).unwrap();
        assert_eq!(out, StepOutcome { reward: 8.0, skip: 4, frames: 4, game_over: false, pooled: true });
        assert_eq!(screens.indexed(0), emu.indices_at(4));
        assert_eq!(screens.indexed(1), emu.indices_at(3));

        let mut emu = FakeAtari::new(4, 4, 2);
        let out = skip_step(&mut emu, &mut s, &mut screens, 1, true).unwrap();
        assert_eq!(out, StepOutcome { reward: 2.0, skip: 4, frames: 2, game_over: true, pooled: false });
        assert_eq!(screens.indexed(0), emu.indices_at(2));
    }

    #[test]
    fn drawn_skips_set_the_frames_and_only_pooled_steps_grab_twice() {
        let mut emu = FakeAtari::new(4, 4, u32::MAX);
        let mut screens = Screens::new(4, 4, (0, 4)).unwrap();
        let mut s = SkipSampler::new(2, 4, 3).unwrap();
        let mut want = SkipSampler::new(2, 4, 3).unwrap();
        let mut frames = 0;
        for _ in 0..50 {
            let out = skip_step(&mut emu, &mut s, &mut screens, 1, false).unwrap();
            let k = want.sample();
            assert_eq!((out.skip, out.frames, out.reward, out.pooled), (k, k, k as f64, false));
            frames += k;
            assert_eq!(emu.frame, frames);
            assert_eq!(screens.indexed(0), emu.indices_at(frames));
        }
        assert_eq!(emu.index_grabs, 50);
        // The first pooled step meets every colour in slot 1: learned there, once.
        skip_step(&mut emu, &mut s, &mut screens, 1, true).unwrap();
        assert_eq!((emu.index_grabs, emu.rgb_grabs), (52, 1));
        assert_eq!(screens.indexed(1), emu.indices_at(emu.frame - 1));
    }
}
