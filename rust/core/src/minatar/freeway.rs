//! Freeway (MinAtar 1.0.15): a chicken crosses eight lanes of cars; the episode lasts 2500 steps.

use super::game::Game;
use super::rng::GameRng;
use super::{Grid, ACT_DOWN, ACT_UP};

const PLAYER_SPEED: i32 = 3;
const TIME_LIMIT: i32 = 2500;

/// One car: column, lane row, move timer, signed speed (its sign the direction).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Car {
    x: i32,
    y: i32,
    timer: i32,
    speed: i32,
}

#[derive(Clone, Debug)]
pub struct Freeway {
    cars: [Car; 8],
    pos: i32,
    move_timer: i32,
    terminate_timer: i32,
    terminal: bool,
}

impl Freeway {
    /// New speeds and directions: `randint(1, 6, 8)`, then the signs of `rand(8) - 0.5`.
    fn randomize_cars<R: GameRng>(&mut self, initialize: bool, rng: &mut R) {
        let mut speeds = [0i32; 8];
        for s in &mut speeds {
            *s = rng.randint(1, 6) as i32;
        }
        for s in &mut speeds {
            let d = rng.rand() - 0.5;
            *s *= if d > 0.0 { 1 } else if d < 0.0 { -1 } else { 0 };
        }
        for (i, (car, s)) in self.cars.iter_mut().zip(speeds).enumerate() {
            if initialize {
                *car = Car { x: 0, y: i as i32 + 1, timer: s.abs(), speed: s };
            } else {
                car.timer = s.abs();
                car.speed = s;
            }
        }
    }
}

impl Game for Freeway {
    /// Channels: chicken, car, then the trail of a car of speed 1..5.
    const CHANNELS: usize = 7;
    /// Minimal action set: n, u, d.
    const MINIMAL_ACTIONS: &'static [usize] = &[0, 2, 4];

    /// Freeway has no difficulty ramp: `ramping` is ignored.
    fn unreset(_ramping: bool) -> Self {
        Freeway { cars: [Car { x: 0, y: 0, timer: 0, speed: 0 }; 8], pos: 0, move_timer: 0, terminate_timer: 0, terminal: false }
    }

    fn reset<R: GameRng>(&mut self, rng: &mut R) {
        self.randomize_cars(true, rng);
        self.pos = 9;
        self.move_timer = PLAYER_SPEED;
        self.terminate_timer = TIME_LIMIT;
        self.terminal = false;
    }

    fn act<R: GameRng>(&mut self, a: usize, rng: &mut R) -> (i32, bool) {
        let mut r = 0;
        if self.terminal {
            return (r, true);
        }
        if a == ACT_UP && self.move_timer == 0 {
            self.move_timer = PLAYER_SPEED;
            self.pos = (self.pos - 1).max(0);
        } else if a == ACT_DOWN && self.move_timer == 0 {
            self.move_timer = PLAYER_SPEED;
            self.pos = (self.pos + 1).min(9);
        }
        if self.pos == 0 {
            r += 1;
            self.randomize_cars(false, rng);
            self.pos = 9;
        }
        for i in 0..8 {
            let car = &mut self.cars[i];
            if car.x == 4 && car.y == self.pos {
                self.pos = 9;
            }
            if car.timer == 0 {
                car.timer = car.speed.abs();
                car.x += if car.speed > 0 { 1 } else { -1 };
                if car.x < 0 {
                    car.x = 9;
                } else if car.x > 9 {
                    car.x = 0;
                }
                if car.x == 4 && car.y == self.pos {
                    self.pos = 9;
                }
            } else {
                car.timer -= 1;
            }
        }
        if self.move_timer > 0 {
            self.move_timer -= 1;
        }
        self.terminate_timer -= 1;
        if self.terminate_timer < 0 {
            self.terminal = true;
        }
        (r, self.terminal)
    }

    fn state(&self, g: &mut Grid) {
        g.set(0, self.pos, 4);
        let mut trail = 2;
        for car in &self.cars {
            g.set(1, car.y, car.x);
            let mut back_x = if car.speed > 0 { car.x - 1 } else { car.x + 1 };
            if back_x < 0 {
                back_x = 9;
            } else if back_x > 9 {
                back_x = 0;
            }
            // speed 0 (a sign of exactly 0, probability 2^-53) keeps the previous car's trail, as the package's loop does
            if (1..=5).contains(&car.speed.abs()) {
                trail = 1 + car.speed.abs() as usize;
            }
            g.set(trail, car.y, back_x);
        }
    }
}
