//! The five MinAtar games (Young & Tian 2019; the rules of the `minatar` package, 1.0.15) in
//! pure Rust, each a [`Game`], their `Environment` wrapper (sticky actions) and a vector of them
//! stepped in one call ([`VecEnvironment`]).
//!
//! Each game draws its randomness through [`rng::GameRng`]; with [`rng::RandomState`] seeded as
//! the package's `Environment.seed(s)`, a game follows the package's trajectory step for step.
//! States are written channel-first, `(C, 10, 10)` float32 in {0, 1}, in the package's channel
//! order.

pub mod asterix;
pub mod breakout;
pub mod freeway;
mod game;
pub mod rng;
pub mod seaquest;
pub mod space_invaders;
mod vec;

pub use game::Game;
pub use vec::{StepBuffers, VecEnvironment};

use crate::error::{CoreError, Result};
use rng::{GameRng, RandomState};

/// MinAtar's full action set, in its order: n, l, u, r, d, f.
pub const N_ACTIONS: usize = 6;
pub(crate) const ACT_LEFT: usize = 1;
pub(crate) const ACT_UP: usize = 2;
pub(crate) const ACT_RIGHT: usize = 3;
pub(crate) const ACT_DOWN: usize = 4;
pub(crate) const ACT_FIRE: usize = 5;

/// Cells of the board (10 x 10).
pub const CELLS: usize = 100;

/// One boolean channel of the board, `[row][column]`.
pub type Plane = [[bool; 10]; 10];

/// A game's state being written into a zeroed `(C, 10, 10)` float32 buffer.
pub struct Grid<'a> {
    out: &'a mut [f32],
}

impl Grid<'_> {
    #[inline]
    pub(crate) fn set(&mut self, channel: usize, row: i32, col: i32) {
        self.out[channel * CELLS + row as usize * 10 + col as usize] = 1.0;
    }

    /// A channel given as ten rows of bits (bit `c` is column `c`): only the set cells are written.
    pub(crate) fn bits(&mut self, channel: usize, rows: &[u16; 10]) {
        let out = &mut self.out[channel * CELLS..(channel + 1) * CELLS];
        for (r, &row) in rows.iter().enumerate() {
            let mut b = row;
            while b != 0 {
                let c = b.trailing_zeros() as usize;
                out[r * 10 + c] = 1.0;
                b &= b - 1;
            }
        }
    }

    pub(crate) fn plane(&mut self, channel: usize, p: &Plane) {
        let out = &mut self.out[channel * CELLS..(channel + 1) * CELLS];
        for (r, row) in p.iter().enumerate() {
            for (c, &b) in row.iter().enumerate() {
                if b {
                    out[r * 10 + c] = 1.0;
                }
            }
        }
    }
}

/// The five games, each named once: its [`GameKind`], its name, its type (a [`Game`]) and its
/// variant of [`AnyGame`], through which an environment dispatches statically.
macro_rules! games {
    ($($kind:ident => $game:ty),+ $(,)?) => {
        /// Which of the five games.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum GameKind {
            $($kind),+
        }

        impl GameKind {
            /// The five, in saac's order.
            pub const ALL: [GameKind; [$(stringify!($kind)),+].len()] = [$(GameKind::$kind),+];

            /// The game's name as saac's ids spell it (`"SpaceInvaders"`).
            pub fn name(self) -> &'static str {
                match self {
                    $(GameKind::$kind => stringify!($kind)),+
                }
            }

            /// Observation channels C.
            pub fn channels(self) -> usize {
                match self {
                    $(GameKind::$kind => <$game as Game>::CHANNELS),+
                }
            }

            /// The minimal action set (MinAtar's `-v1` ids), as indices into the full set.
            pub fn minimal_actions(self) -> &'static [usize] {
                match self {
                    $(GameKind::$kind => <$game as Game>::MINIMAL_ACTIONS),+
                }
            }
        }

        /// One game's state: the game of each kind behind one enum, every call a `match` onto
        /// that game's [`Game`] method.
        #[derive(Clone, Debug)]
        enum AnyGame {
            $($kind($game)),+
        }

        impl AnyGame {
            fn new<R: GameRng>(kind: GameKind, ramping: bool, rng: &mut R) -> Self {
                match kind {
                    $(GameKind::$kind => AnyGame::$kind(<$game as Game>::new(ramping, rng))),+
                }
            }

            #[inline]
            fn reset<R: GameRng>(&mut self, rng: &mut R) {
                match self {
                    $(AnyGame::$kind(g) => g.reset(rng)),+
                }
            }

            #[inline]
            fn act<R: GameRng>(&mut self, action: usize, rng: &mut R) -> (i32, bool) {
                match self {
                    $(AnyGame::$kind(g) => g.act(action, rng)),+
                }
            }

            #[inline]
            fn state(&self, grid: &mut Grid) {
                match self {
                    $(AnyGame::$kind(g) => g.state(grid)),+
                }
            }

            fn difficulty_ramp(&self) -> Option<i32> {
                match self {
                    $(AnyGame::$kind(g) => g.difficulty_ramp()),+
                }
            }
        }
    };
}

games! {
    Asterix => asterix::Asterix,
    Breakout => breakout::Breakout,
    Freeway => freeway::Freeway,
    Seaquest => seaquest::Seaquest,
    SpaceInvaders => space_invaders::SpaceInvaders,
}

impl GameKind {
    /// The game named `name`; an error listing the five otherwise.
    pub fn from_name(name: &str) -> Result<Self> {
        GameKind::ALL.into_iter().find(|g| g.name() == name).ok_or_else(|| {
            let names: Vec<&str> = GameKind::ALL.iter().map(|g| g.name()).collect();
            CoreError::invalid("game", format!("{name:?}"), names.join(", "))
        })
    }

    /// Floats in one observation, C x 10 x 10.
    pub fn obs_len(self) -> usize {
        self.channels() * CELLS
    }
}

/// A MinAtar game as the package's `Environment`: sticky actions (with probability
/// `sticky_action_prob` the previous action repeats; one `rand()` every step, terminal or not)
/// and one generator for the sticky draws and the game.
#[derive(Clone)]
pub struct Environment<R: GameRng = RandomState> {
    kind: GameKind,
    game: AnyGame,
    rng: R,
    sticky_action_prob: f64,
    last_action: usize,
}

impl Environment<RandomState> {
    /// `minatar.Environment(game, sticky_action_prob, difficulty_ramping)` after `.seed(seed)`.
    pub fn new(kind: GameKind, sticky_action_prob: f64, difficulty_ramping: bool, seed: u32) -> Result<Self> {
        Self::with_rng(kind, sticky_action_prob, difficulty_ramping, RandomState::new(seed))
    }
}

impl<R: GameRng> Environment<R> {
    /// The environment drawing from `rng`. The package's game constructor resets once from an
    /// unseeded generator before `seed` replaces it; that reset is undone by the next one, so it
    /// draws from a throwaway generator here.
    pub fn with_rng(kind: GameKind, sticky_action_prob: f64, difficulty_ramping: bool, rng: R) -> Result<Self> {
        if !(0.0..=1.0).contains(&sticky_action_prob) {
            return Err(CoreError::invalid("sticky_action_prob", sticky_action_prob, "a probability in [0, 1]"));
        }
        let game = AnyGame::new(kind, difficulty_ramping, &mut RandomState::new(0));
        Ok(Environment { kind, game, rng, sticky_action_prob, last_action: 0 })
    }

    pub fn kind(&self) -> GameKind {
        self.kind
    }

    /// A new episode (the sticky action carries over, as in the package).
    pub fn reset(&mut self) {
        self.game.reset(&mut self.rng)
    }

    /// One step with `action` from the full set (0..6): (reward, terminal).
    pub fn act(&mut self, action: usize) -> Result<(i32, bool)> {
        if action >= N_ACTIONS {
            return Err(CoreError::invalid("action", action, "an integer in [0, 5] (MinAtar's full set of 6 actions)"));
        }
        Ok(self.act_unchecked(action))
    }

    #[inline]
    pub(crate) fn act_unchecked(&mut self, mut action: usize) -> (i32, bool) {
        if self.rng.rand() < self.sticky_action_prob {
            action = self.last_action;
        }
        self.last_action = action;
        self.game.act(action, &mut self.rng)
    }

    /// Writes the state into `out` (`C x 10 x 10` floats, channel-first), zeroing it first.
    pub fn state_into(&self, out: &mut [f32]) -> Result<()> {
        let expected = self.kind.obs_len();
        if out.len() != expected {
            return Err(CoreError::Shape { what: "state buffer", got: out.len(), expected });
        }
        self.write_state(out);
        Ok(())
    }

    #[inline]
    pub(crate) fn write_state(&self, out: &mut [f32]) {
        out.fill(0.0);
        self.game.state(&mut Grid { out })
    }

    /// The level of the difficulty ramp (None for Breakout and Freeway, which have none).
    pub fn difficulty_ramp(&self) -> Option<i32> {
        self.game.difficulty_ramp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_game_lists_the_five() {
        let e = GameKind::from_name("Pong").unwrap_err().to_string();
        assert!(e.contains("game") && e.contains("Asterix, Breakout, Freeway, Seaquest, SpaceInvaders"), "{e}");
    }

    #[test]
    fn every_game_steps_and_writes_binary_states() {
        for kind in GameKind::ALL {
            let mut env = Environment::new(kind, 0.1, true, 3).unwrap();
            env.reset();
            let mut out = vec![0f32; kind.obs_len()];
            let mut rng = RandomState::new(9);
            let mut episodes = 0;
            for _ in 0..5000 {
                let a = kind.minimal_actions()[rng.randint(0, kind.minimal_actions().len() as i64) as usize];
                let (_, terminal) = env.act(a).unwrap();
                env.state_into(&mut out).unwrap();
                assert!(out.iter().all(|&v| v == 0.0 || v == 1.0));
                if terminal {
                    episodes += 1;
                    env.reset();
                }
            }
            assert!(episodes > 0, "{kind:?} never ended an episode under random actions");
        }
    }

    #[test]
    fn a_bad_action_or_buffer_is_an_error() {
        let mut env = Environment::new(GameKind::Breakout, 0.1, true, 0).unwrap();
        assert!(env.act(6).unwrap_err().to_string().contains("action"));
        assert!(env.state_into(&mut [0.0; 10]).is_err());
        assert!(Environment::new(GameKind::Breakout, 1.5, true, 0).is_err());
    }
}
