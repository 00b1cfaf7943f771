//! Asterix (MinAtar 1.0.15): enemies and treasure cross the rows; touching treasure scores.

use super::game::{Game, SpeedRamp};
use super::rng::GameRng;
use super::{Grid, ACT_DOWN, ACT_LEFT, ACT_RIGHT, ACT_UP};

const RAMP_INTERVAL: i32 = 100;
const INIT_SPAWN_SPEED: i32 = 10;
const INIT_MOVE_INTERVAL: i32 = 5;

/// One entity: its column, row, direction (true: moving right) and whether it is gold.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entity {
    x: i32,
    y: i32,
    right: bool,
    gold: bool,
}

#[derive(Clone, Debug)]
pub struct Asterix {
    ramping: bool,
    player_x: i32,
    player_y: i32,
    entities: [Option<Entity>; 8],
    spawn_speed: i32,
    spawn_timer: i32,
    move_speed: i32,
    move_timer: i32,
    ramp_timer: i32,
    ramp_index: i32,
    terminal: bool,
}

impl Game for Asterix {
    /// Channels: player, enemy, trail, gold.
    const CHANNELS: usize = 4;
    /// Minimal action set: n, l, u, r, d.
    const MINIMAL_ACTIONS: &'static [usize] = &[0, 1, 2, 3, 4];

    fn unreset(ramping: bool) -> Self {
        Asterix {
            ramping,
            player_x: 0,
            player_y: 0,
            entities: [None; 8],
            spawn_speed: 0,
            spawn_timer: 0,
            move_speed: 0,
            move_timer: 0,
            ramp_timer: 0,
            ramp_index: 0,
            terminal: false,
        }
    }

    fn reset<R: GameRng>(&mut self, _rng: &mut R) {
        self.player_x = 5;
        self.player_y = 5;
        self.entities = [None; 8];
        self.spawn_speed = INIT_SPAWN_SPEED;
        self.spawn_timer = self.spawn_speed;
        self.move_speed = INIT_MOVE_INTERVAL;
        self.move_timer = self.move_speed;
        self.ramp_timer = RAMP_INTERVAL;
        self.ramp_index = 0;
        self.terminal = false;
    }

    fn act<R: GameRng>(&mut self, a: usize, rng: &mut R) -> (i32, bool) {
        let mut r = 0;
        if self.terminal {
            return (r, true);
        }
        if self.spawn_timer == 0 {
            self.spawn_entity(rng);
            self.spawn_timer = self.spawn_speed;
        }
        match a {
            ACT_LEFT => self.player_x = (self.player_x - 1).max(0),
            ACT_RIGHT => self.player_x = (self.player_x + 1).min(9),
            ACT_UP => self.player_y = (self.player_y - 1).max(1),
            ACT_DOWN => self.player_y = (self.player_y + 1).min(8),
            _ => {}
        }
        for i in 0..8 {
            self.touch(i, &mut r);
        }
        if self.move_timer == 0 {
            self.move_timer = self.move_speed;
            for i in 0..8 {
                if let Some(e) = &mut self.entities[i] {
                    e.x += if e.right { 1 } else { -1 };
                    if e.x < 0 || e.x > 9 {
                        self.entities[i] = None;
                    }
                }
                self.touch(i, &mut r);
            }
        }
        self.spawn_timer -= 1;
        self.move_timer -= 1;
        self.ramp();
        (r, self.terminal)
    }

    fn state(&self, g: &mut Grid) {
        g.set(0, self.player_y, self.player_x);
        for e in self.entities.iter().flatten() {
            g.set(if e.gold { 3 } else { 1 }, e.y, e.x);
            let back_x = if e.right { e.x - 1 } else { e.x + 1 };
            if (0..=9).contains(&back_x) {
                g.set(2, e.y, back_x);
            }
        }
    }

    fn difficulty_ramp(&self) -> Option<i32> {
        Some(self.ramp_index)
    }
}

impl Asterix {
    /// Touching the player: gold is picked up (+1), an enemy ends the game.
    fn touch(&mut self, i: usize, r: &mut i32) {
        if let Some(e) = self.entities[i] {
            if e.x == self.player_x && e.y == self.player_y {
                if e.gold {
                    self.entities[i] = None;
                    *r += 1;
                } else {
                    self.terminal = true;
                }
            }
        }
    }

    /// The difficulty ramp: while an interval is left to shorten, the ramp timer counts down,
    /// and once it is below 0 the game climbs a level and the timer starts again.
    fn ramp(&mut self) {
        let mut ramp = SpeedRamp { spawn_speed: &mut self.spawn_speed, move_speed: &mut self.move_speed, move_floor: 1, level: &mut self.ramp_index };
        if self.ramping && ramp.can_rise() {
            if self.ramp_timer >= 0 {
                self.ramp_timer -= 1;
            } else {
                ramp.rise();
                self.ramp_timer = RAMP_INTERVAL;
            }
        }
    }

    fn spawn_entity<R: GameRng>(&mut self, rng: &mut R) {
        let right = rng.rand() < 0.5;
        let gold = rng.rand() < 1.0 / 3.0;
        let x = if right { 0 } else { 9 };
        let mut free = [0usize; 8];
        let mut n = 0;
        for (i, e) in self.entities.iter().enumerate() {
            if e.is_none() {
                free[n] = i;
                n += 1;
            }
        }
        if n == 0 {
            return;
        }
        let slot = free[rng.randint(0, n as i64) as usize];
        self.entities[slot] = Some(Entity { x, y: slot as i32 + 1, right, gold });
    }
}
