//! What each of the five games is to its [`Environment`](super::Environment): the [`Game`]
//! trait (the package's game classes: constructor, `reset`, `act`, `state`,
//! `difficulty_ramp`), and the spawn-and-move speed-up that Asterix and Seaquest share.

use super::rng::GameRng;
use super::Grid;

/// One MinAtar game's rules and state. Every draw goes through the `rng` it is handed, so that
/// one generator serves the sticky actions and the game, as in the package.
pub trait Game: Clone + Sized {
    /// Observation channels C.
    const CHANNELS: usize;
    /// The minimal action set (MinAtar's `-v1` ids), as indices into the full set.
    const MINIMAL_ACTIONS: &'static [usize];

    /// The game's fields before its first reset; `ramping` turns the difficulty ramp on (a game
    /// without one ignores it).
    fn unreset(ramping: bool) -> Self;

    /// The package's constructor: the fields, then a reset.
    fn new<R: GameRng>(ramping: bool, rng: &mut R) -> Self {
        let mut g = Self::unreset(ramping);
        g.reset(rng);
        g
    }

    /// A new episode.
    fn reset<R: GameRng>(&mut self, rng: &mut R);

    /// One step with `action` from the full set (0..6): (reward, terminal). A game that has
    /// ended returns (0, true) and draws nothing.
    fn act<R: GameRng>(&mut self, action: usize, rng: &mut R) -> (i32, bool);

    /// Writes the state's set cells into a zeroed grid, in the package's channel order.
    fn state(&self, grid: &mut Grid);

    /// The level of the difficulty ramp; None for a game without one (the default: Breakout,
    /// Freeway).
    fn difficulty_ramp(&self) -> Option<i32> {
        None
    }
}

/// The intervals that Asterix's and Seaquest's difficulty ramp shortens, and its level.
pub(crate) struct SpeedRamp<'a> {
    /// Steps between two spawns; shortened down to 1.
    pub spawn_speed: &'a mut i32,
    /// Steps between two moves of an enemy; shortened down to `move_floor`.
    pub move_speed: &'a mut i32,
    pub move_floor: i32,
    /// The level: levels climbed so far.
    pub level: &'a mut i32,
}

impl SpeedRamp<'_> {
    /// Whether an interval is left to shorten.
    pub fn can_rise(&self) -> bool {
        *self.spawn_speed > 1 || *self.move_speed > self.move_floor
    }

    /// One level up: the move interval shortens on every second level (from an odd level), the
    /// spawn interval on every level, each until its floor.
    pub fn rise(&mut self) {
        if *self.move_speed > self.move_floor && *self.level % 2 == 1 {
            *self.move_speed -= 1;
        }
        if *self.spawn_speed > 1 {
            *self.spawn_speed -= 1;
        }
        *self.level += 1;
    }
}
