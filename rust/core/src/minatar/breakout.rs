//! Breakout (MinAtar 1.0.15): a paddle, a ball on diagonals, three rows of bricks that refill.

use super::game::Game;
use super::rng::GameRng;
use super::{Grid, Plane, ACT_LEFT, ACT_RIGHT};

#[derive(Clone, Debug)]
pub struct Breakout {
    ball_x: i32,
    ball_y: i32,
    ball_dir: usize,
    pos: i32,
    brick_map: Plane,
    strike: bool,
    last_x: i32,
    last_y: i32,
    terminal: bool,
}

impl Game for Breakout {
    /// Channels: paddle, ball, trail, brick.
    const CHANNELS: usize = 4;
    /// Minimal action set: n, l, r.
    const MINIMAL_ACTIONS: &'static [usize] = &[0, 1, 3];

    /// Breakout has no difficulty ramp: `ramping` is ignored.
    fn unreset(_ramping: bool) -> Self {
        Breakout { ball_x: 0, ball_y: 0, ball_dir: 0, pos: 0, brick_map: [[false; 10]; 10], strike: false, last_x: 0, last_y: 0, terminal: false }
    }

    fn reset<R: GameRng>(&mut self, rng: &mut R) {
        self.ball_y = 3;
        let start = rng.randint(0, 2);
        (self.ball_x, self.ball_dir) = if start == 0 { (0, 2) } else { (9, 3) };
        self.pos = 4;
        self.brick_map = [[false; 10]; 10];
        fill_bricks(&mut self.brick_map);
        self.strike = false;
        self.last_x = self.ball_x;
        self.last_y = self.ball_y;
        self.terminal = false;
    }

    fn act<R: GameRng>(&mut self, a: usize, _rng: &mut R) -> (i32, bool) {
        let mut r = 0;
        if self.terminal {
            return (r, true);
        }
        if a == ACT_LEFT {
            self.pos = (self.pos - 1).max(0);
        } else if a == ACT_RIGHT {
            self.pos = (self.pos + 1).min(9);
        }
        self.last_x = self.ball_x;
        self.last_y = self.ball_y;
        let (mut new_x, mut new_y) = match self.ball_dir {
            0 => (self.ball_x - 1, self.ball_y - 1),
            1 => (self.ball_x + 1, self.ball_y - 1),
            2 => (self.ball_x + 1, self.ball_y + 1),
            _ => (self.ball_x - 1, self.ball_y + 1),
        };
        let mut strike_toggle = false;
        if !(0..=9).contains(&new_x) {
            new_x = new_x.clamp(0, 9);
            self.ball_dir = [1, 0, 3, 2][self.ball_dir];
        }
        if new_y < 0 {
            new_y = 0;
            self.ball_dir = [3, 2, 1, 0][self.ball_dir];
        } else if self.brick_map[new_y as usize][new_x as usize] {
            strike_toggle = true;
            if !self.strike {
                r += 1;
                self.strike = true;
                self.brick_map[new_y as usize][new_x as usize] = false;
                new_y = self.last_y;
                self.ball_dir = [3, 2, 1, 0][self.ball_dir];
            }
        } else if new_y == 9 {
            if self.brick_map.iter().all(|row| row.iter().all(|&b| !b)) {
                fill_bricks(&mut self.brick_map);
            }
            if self.ball_x == self.pos {
                self.ball_dir = [3, 2, 1, 0][self.ball_dir];
                new_y = self.last_y;
            } else if new_x == self.pos {
                self.ball_dir = [2, 3, 0, 1][self.ball_dir];
                new_y = self.last_y;
            } else {
                self.terminal = true;
            }
        }
        if !strike_toggle {
            self.strike = false;
        }
        self.ball_x = new_x;
        self.ball_y = new_y;
        (r, self.terminal)
    }

    fn state(&self, g: &mut Grid) {
        g.set(1, self.ball_y, self.ball_x);
        g.set(0, 9, self.pos);
        g.set(2, self.last_y, self.last_x);
        g.plane(3, &self.brick_map);
    }
}

fn fill_bricks(map: &mut Plane) {
    for row in &mut map[1..4] {
        *row = [true; 10];
    }
}
