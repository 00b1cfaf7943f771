//! SpaceInvaders (MinAtar 1.0.15): a cannon under a block of aliens that shuffles down and shoots.

use super::game::Game;
use super::rng::GameRng;
use super::{Grid, ACT_FIRE, ACT_LEFT, ACT_RIGHT};

const SHOT_COOL_DOWN: i32 = 5;
const ENEMY_MOVE_INTERVAL: i32 = 12;
const ENEMY_SHOT_INTERVAL: i32 = 10;

/// A 10 x 10 boolean map as ten rows of bits (bit `c` is column `c`), so that the package's
/// `np.roll`s, counts and masks are a few word operations.
type Bits = [u16; 10];
const ROW: u16 = 0x3ff;

/// `np.roll(map, shift, axis=0)`: row r takes row (r - shift) mod 10.
fn roll_rows(m: &Bits, shift: i32) -> Bits {
    std::array::from_fn(|r| m[(r as i32 - shift).rem_euclid(10) as usize])
}

/// `np.roll(map, shift, axis=1)` for a shift of +1 or -1 (the aliens' step).
fn roll_cols(m: &Bits, shift: i32) -> Bits {
    std::array::from_fn(|r| {
        let row = m[r];
        if shift > 0 {
            ((row << 1) | (row >> 9)) & ROW
        } else {
            (row >> 1) | ((row & 1) << 9)
        }
    })
}

fn count(m: &Bits) -> i32 {
    m.iter().map(|row| row.count_ones() as i32).sum()
}

fn new_aliens(m: &mut Bits) {
    for row in &mut m[0..4] {
        *row |= 0b00_1111_1100; // columns 2..8
    }
}

fn bit(m: &Bits, row: usize, col: usize) -> bool {
    m[row] >> col & 1 == 1
}

#[derive(Clone, Debug)]
pub struct SpaceInvaders {
    ramping: bool,
    pos: i32,
    f_bullet_map: Bits,
    e_bullet_map: Bits,
    alien_map: Bits,
    alien_dir: i32,
    enemy_move_interval: i32,
    alien_move_timer: i32,
    alien_shot_timer: i32,
    ramp_index: i32,
    shot_timer: i32,
    terminal: bool,
}

impl Game for SpaceInvaders {
    /// Channels: cannon, alien, alien_left, alien_right, friendly_bullet, enemy_bullet.
    const CHANNELS: usize = 6;
    /// Minimal action set: n, l, r, f.
    const MINIMAL_ACTIONS: &'static [usize] = &[0, 1, 3, 5];

    fn unreset(ramping: bool) -> Self {
        let z = [0u16; 10];
        SpaceInvaders {
            ramping,
            pos: 0,
            f_bullet_map: z,
            e_bullet_map: z,
            alien_map: z,
            alien_dir: 0,
            enemy_move_interval: 0,
            alien_move_timer: 0,
            alien_shot_timer: 0,
            ramp_index: 0,
            shot_timer: 0,
            terminal: false,
        }
    }

    fn reset<R: GameRng>(&mut self, _rng: &mut R) {
        self.pos = 5;
        self.f_bullet_map = [0; 10];
        self.e_bullet_map = [0; 10];
        self.alien_map = [0; 10];
        new_aliens(&mut self.alien_map);
        self.alien_dir = -1;
        self.enemy_move_interval = ENEMY_MOVE_INTERVAL;
        self.alien_move_timer = self.enemy_move_interval;
        self.alien_shot_timer = ENEMY_SHOT_INTERVAL;
        self.ramp_index = 0;
        self.shot_timer = 0;
        self.terminal = false;
    }

    fn act<R: GameRng>(&mut self, a: usize, _rng: &mut R) -> (i32, bool) {
        let mut r = 0;
        if self.terminal {
            return (r, true);
        }
        let p = self.pos as usize;
        if a == ACT_FIRE && self.shot_timer == 0 {
            self.f_bullet_map[9] |= 1 << p;
            self.shot_timer = SHOT_COOL_DOWN;
        } else if a == ACT_LEFT {
            self.pos = (self.pos - 1).max(0);
        } else if a == ACT_RIGHT {
            self.pos = (self.pos + 1).min(9);
        }
        let p = self.pos as usize;
        self.f_bullet_map = roll_rows(&self.f_bullet_map, -1);
        self.f_bullet_map[9] = 0;
        self.e_bullet_map = roll_rows(&self.e_bullet_map, 1);
        self.e_bullet_map[0] = 0;
        if bit(&self.e_bullet_map, 9, p) {
            self.terminal = true;
        }
        if bit(&self.alien_map, 9, p) {
            self.terminal = true;
        }
        if self.alien_move_timer == 0 {
            self.alien_move_timer = count(&self.alien_map).min(self.enemy_move_interval);
            let left_edge = self.alien_map.iter().any(|row| row & 1 != 0);
            let right_edge = self.alien_map.iter().any(|row| row >> 9 & 1 != 0);
            if (left_edge && self.alien_dir < 0) || (right_edge && self.alien_dir > 0) {
                self.alien_dir = -self.alien_dir;
                if self.alien_map[9] != 0 {
                    self.terminal = true;
                }
                self.alien_map = roll_rows(&self.alien_map, 1);
            } else {
                self.alien_map = roll_cols(&self.alien_map, self.alien_dir);
            }
            if bit(&self.alien_map, 9, p) {
                self.terminal = true;
            }
        }
        if self.alien_shot_timer == 0 {
            self.alien_shot_timer = ENEMY_SHOT_INTERVAL;
            if let Some((row, col)) = self.nearest_alien(p) {
                self.e_bullet_map[row] |= 1 << col;
            }
        }
        for (a, f) in self.alien_map.iter_mut().zip(self.f_bullet_map.iter_mut()) {
            let killed = *a & *f;
            r += killed.count_ones() as i32;
            *a &= !killed;
            *f &= !killed;
        }
        if self.shot_timer > 0 {
            self.shot_timer -= 1;
        }
        self.alien_move_timer -= 1;
        self.alien_shot_timer -= 1;
        if count(&self.alien_map) == 0 {
            if self.enemy_move_interval > 6 && self.ramping {
                self.enemy_move_interval -= 1;
                self.ramp_index += 1;
            }
            new_aliens(&mut self.alien_map);
        }
        (r, self.terminal)
    }

    fn state(&self, g: &mut Grid) {
        g.set(0, 9, self.pos);
        g.bits(1, &self.alien_map);
        g.bits(if self.alien_dir < 0 { 2 } else { 3 }, &self.alien_map);
        g.bits(4, &self.f_bullet_map);
        g.bits(5, &self.e_bullet_map);
    }

    fn difficulty_ramp(&self) -> Option<i32> {
        Some(self.ramp_index)
    }
}

impl SpaceInvaders {
    /// The lowest alien of the nearest occupied column (ties: the left column first, as the
    /// package's stable sort by |column - pos|).
    fn nearest_alien(&self, pos: usize) -> Option<(usize, usize)> {
        let mut order: [usize; 10] = std::array::from_fn(|i| i);
        order.sort_by_key(|&c| (c as i32 - pos as i32).abs());
        for c in order {
            if let Some(row) = (0..10).rev().find(|&row| bit(&self.alien_map, row, c)) {
                return Some((row, c));
            }
        }
        None
    }
}
