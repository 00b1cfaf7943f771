//! The randomness of a MinAtar game behind a small trait, and numpy's legacy `RandomState`
//! (MT19937) behind it, so that one seed gives the `minatar` package's exact trajectory.
//!
//! The package draws everything (sticky actions and the game) from one `RandomState` through
//! `rand()`, `rand(n)` and `randint(...)`; [`RandomState`] reproduces those three bit for bit:
//! MT19937 seeded by `init_genrand`, `rand`'s 53-bit doubles from two 32-bit words, and
//! `randint`'s masked rejection sampling on 32-bit words (numpy's `_rand_int64` path).

use crate::error::{CoreError, Result};

/// What a game draws: uniform doubles in [0, 1) and uniform integers in [low, high).
pub trait GameRng {
    /// One double in [0, 1), as `RandomState.rand()`.
    fn rand(&mut self) -> f64;
    /// One integer in `[low, high)` (`low < high`), as `RandomState.randint(low, high)`.
    fn randint(&mut self, low: i64, high: i64) -> i64;
}

/// Words of MT19937's state.
pub const N: usize = 624;
const M: usize = 397;

/// numpy's legacy `RandomState`: the MT19937 generator and the legacy sampling rules.
#[derive(Clone)]
pub struct RandomState {
    key: [u32; N],
    pos: usize,
}

impl RandomState {
    /// `numpy.random.RandomState(seed)` for a seed in [0, 2^32).
    pub fn new(seed: u32) -> Self {
        let mut key = [0u32; N];
        let mut s = seed;
        for (i, k) in key.iter_mut().enumerate() {
            *k = s;
            s = 1_812_433_253u32.wrapping_mul(s ^ (s >> 30)).wrapping_add(i as u32 + 1);
        }
        RandomState { key, pos: N }
    }

    fn generate(&mut self) {
        const UPPER: u32 = 0x8000_0000;
        const LOWER: u32 = 0x7fff_ffff;
        const MATRIX_A: u32 = 0x9908_b0df;
        for i in 0..N {
            let y = (self.key[i] & UPPER) | (self.key[(i + 1) % N] & LOWER);
            let mag = if y & 1 == 1 { MATRIX_A } else { 0 };
            self.key[i] = self.key[(i + M) % N] ^ (y >> 1) ^ mag;
        }
        self.pos = 0;
    }

    /// The generator's state: the 624 key words and the position of the next one (numpy's
    /// `get_state()[1:3]`).
    pub fn words(&self) -> (&[u32; N], usize) {
        (&self.key, self.pos)
    }

    /// The generator whose state is `key` and `pos`, as [`RandomState::words`] gave them.
    pub fn from_words(key: &[u32], pos: usize) -> Result<Self> {
        if key.len() != N {
            return Err(CoreError::Shape { what: "MT19937 key", got: key.len(), expected: N });
        }
        if pos > N {
            return Err(CoreError::invalid("MT19937 position", pos, format!("0..={N}")));
        }
        let mut k = [0u32; N];
        k.copy_from_slice(key);
        Ok(RandomState { key: k, pos })
    }

    /// The next tempered 32-bit word (`genrand_int32`).
    pub fn next_u32(&mut self) -> u32 {
        if self.pos == N {
            self.generate();
        }
        let mut y = self.key[self.pos];
        self.pos += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^ (y >> 18)
    }
}

impl GameRng for RandomState {
    fn rand(&mut self) -> f64 {
        let a = (self.next_u32() >> 5) as f64;
        let b = (self.next_u32() >> 6) as f64;
        (a * 67_108_864.0 + b) / 9_007_199_254_740_992.0
    }

    fn randint(&mut self, low: i64, high: i64) -> i64 {
        debug_assert!(low < high, "randint needs low < high");
        let range = (high - 1 - low) as u64;
        if range == 0 {
            return low;
        }
        debug_assert!(range <= u32::MAX as u64, "MinAtar draws only 32-bit ranges");
        let range = range as u32;
        if range == u32::MAX {
            return low + self.next_u32() as i64;
        }
        // the smallest all-ones mask covering the range, then reject values above it
        let mut mask = range;
        mask |= mask >> 1;
        mask |= mask >> 2;
        mask |= mask >> 4;
        mask |= mask >> 8;
        mask |= mask >> 16;
        loop {
            let v = self.next_u32() & mask;
            if v <= range {
                return low + v as i64;
            }
        }
    }
}

/// Replays a recorded sequence of draws (doubles and integers, in the order the game asks for
/// them): for tests against a recording of the package, and for games driven from outside.
#[derive(Clone, Default)]
pub struct Replay {
    pub doubles: std::collections::VecDeque<f64>,
    pub ints: std::collections::VecDeque<i64>,
}

impl GameRng for Replay {
    fn rand(&mut self) -> f64 {
        self.doubles.pop_front().expect("the recording has no double left")
    }
    fn randint(&mut self, low: i64, high: i64) -> i64 {
        let v = self.ints.pop_front().expect("the recording has no integer left");
        assert!(low <= v && v < high, "recorded integer {v} outside [{low}, {high})");
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_words_of_seed_5489_are_the_reference_mt19937() {
        // the MT19937 reference output (mt19937ar.c, init_genrand(5489))
        let mut r = RandomState::new(5489);
        assert_eq!(r.next_u32(), 3_499_211_612);
        assert_eq!(r.next_u32(), 581_869_302);
        assert_eq!(r.next_u32(), 3_890_346_734);
    }

    #[test]
    fn draws_equal_numpy_random_state_of_the_same_seed() {
        // numpy.random.RandomState(0): rand(), rand(), randint(1, 9), randint(2), randint(1, 6, 8), randint(7)
        let mut r = RandomState::new(0);
        assert_eq!(r.rand(), 0.548_813_503_927_324_8);
        assert_eq!(r.rand(), 0.715_189_366_372_419_5);
        assert_eq!(r.randint(1, 9), 4);
        assert_eq!(r.randint(0, 2), 1);
        let eight: Vec<i64> = (0..8).map(|_| r.randint(1, 6)).collect();
        assert_eq!(eight, [4, 2, 4, 3, 5, 1, 1, 5]);
        assert_eq!(r.randint(0, 7), 2);
    }

    #[test]
    fn randint_stays_in_range_and_covers_it() {
        let mut r = RandomState::new(1);
        let mut seen = [0usize; 8];
        for _ in 0..8000 {
            let v = r.randint(1, 9);
            assert!((1..9).contains(&v));
            seen[(v - 1) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c > 800), "{seen:?}");
        assert_eq!(r.randint(3, 4), 3);
    }

    #[test]
    fn rand_is_in_unit_interval() {
        let mut r = RandomState::new(7);
        for _ in 0..1000 {
            let x = r.rand();
            assert!((0.0..1.0).contains(&x));
        }
    }
}
