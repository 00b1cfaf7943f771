//! Seaquest (MinAtar 1.0.15, with the oxygen rules as fixed in 1.0.11): a submarine shoots fish
//! and enemy subs, rescues divers and surfaces for oxygen.
//!
//! The package keeps its objects in Python lists that it changes while it walks them in reverse
//! and removes by value (`list.remove`: the first *equal* element). The loops below walk by index
//! with the same rules (see [`RevWalk`]), so that even coinciding objects behave as there.

use super::game::{Game, SpeedRamp};
use super::rng::GameRng;
use super::{Grid, ACT_DOWN, ACT_FIRE, ACT_LEFT, ACT_RIGHT, ACT_UP};

const RAMP_INTERVAL_UNUSED: i32 = 100; // declared by the package, never read by Seaquest
const MAX_OXYGEN: i32 = 200;
const INIT_SPAWN_SPEED: i32 = 20;
const DIVER_SPAWN_SPEED: i32 = 30;
const INIT_MOVE_INTERVAL: i32 = 5;
const SHOT_COOL_DOWN: i32 = 5;
const ENEMY_SHOT_INTERVAL: i32 = 10;
const DIVER_MOVE_INTERVAL: i32 = 5;

/// A bullet: column, row, direction (true: right).
type Bullet = [i32; 3];
/// A fish or a diver: column, row, direction, move timer.
type Mover = [i32; 4];
/// An enemy sub: column, row, direction, move timer, shot timer.
type Sub = [i32; 5];

/// Removes the first element equal to `val` (Python's `list.remove`) and keeps `tracked`, the
/// index of the object being walked, pointing at it (None once that very object is gone).
fn remove_eq<T: PartialEq + Copy>(v: &mut Vec<T>, val: T, tracked: &mut Option<usize>) {
    let j = v.iter().position(|e| *e == val).expect("list.remove of an element that is in the list");
    v.remove(j);
    if let Some(k) = *tracked {
        *tracked = if j == k { None } else if j < k { Some(k - 1) } else { Some(k) };
    }
}

/// Removes the first element equal to `val`, walking nothing.
fn remove_value<T: PartialEq + Copy>(v: &mut Vec<T>, val: T) {
    remove_eq(v, val, &mut None);
}

/// Python's `reversed(list)` over a list that changes: the next index is one below the last,
/// and the walk ends as soon as the index falls outside the list.
struct RevWalk {
    next: isize,
}

impl RevWalk {
    fn new(len: usize) -> Self {
        RevWalk { next: len as isize - 1 }
    }
    fn next(&mut self, len: usize) -> Option<usize> {
        if self.next >= 0 && (self.next as usize) < len {
            let i = self.next as usize;
            self.next -= 1;
            Some(i)
        } else {
            self.next = -1;
            None
        }
    }
}

/// Writes `obj` back into `v` where the walked object still is.
fn write_back<T: Copy>(v: &mut [T], tracked: Option<usize>, obj: T) {
    if let Some(k) = tracked {
        v[k] = obj;
    }
}

fn step_x(x: i32, right: i32) -> i32 {
    if right != 0 {
        x + 1
    } else {
        x - 1
    }
}

#[derive(Clone, Debug)]
pub struct Seaquest {
    ramping: bool,
    oxygen: i32,
    diver_count: i32,
    sub_x: i32,
    sub_y: i32,
    sub_or: bool,
    f_bullets: Vec<Bullet>,
    e_bullets: Vec<Bullet>,
    e_fish: Vec<Mover>,
    e_subs: Vec<Sub>,
    divers: Vec<Mover>,
    e_spawn_speed: i32,
    e_spawn_timer: i32,
    d_spawn_timer: i32,
    move_speed: i32,
    ramp_index: i32,
    shot_timer: i32,
    surface: bool,
    terminal: bool,
}

impl Game for Seaquest {
    /// Channels: sub_front, sub_back, friendly_bullet, trail, enemy_bullet, enemy_fish, enemy_sub,
    /// oxygen_guage, diver_guage, diver.
    const CHANNELS: usize = 10;
    /// Minimal action set: all six.
    const MINIMAL_ACTIONS: &'static [usize] = &[0, 1, 2, 3, 4, 5];

    fn unreset(ramping: bool) -> Self {
        let _ = RAMP_INTERVAL_UNUSED;
        Seaquest {
            ramping,
            oxygen: 0,
            diver_count: 0,
            sub_x: 0,
            sub_y: 0,
            sub_or: false,
            f_bullets: Vec::new(),
            e_bullets: Vec::new(),
            e_fish: Vec::new(),
            e_subs: Vec::new(),
            divers: Vec::new(),
            e_spawn_speed: 0,
            e_spawn_timer: 0,
            d_spawn_timer: 0,
            move_speed: 0,
            ramp_index: 0,
            shot_timer: 0,
            surface: true,
            terminal: false,
        }
    }

    fn reset<R: GameRng>(&mut self, _rng: &mut R) {
        self.oxygen = MAX_OXYGEN;
        self.diver_count = 0;
        self.sub_x = 5;
        self.sub_y = 0;
        self.sub_or = false;
        self.f_bullets.clear();
        self.e_bullets.clear();
        self.e_fish.clear();
        self.e_subs.clear();
        self.divers.clear();
        self.e_spawn_speed = INIT_SPAWN_SPEED;
        self.e_spawn_timer = self.e_spawn_speed;
        self.d_spawn_timer = DIVER_SPAWN_SPEED;
        self.move_speed = INIT_MOVE_INTERVAL;
        self.ramp_index = 0;
        self.shot_timer = 0;
        self.surface = true;
        self.terminal = false;
    }

    /// One step, in the package's order: the spawns, the player's sub, its bullets, the divers,
    /// the enemy subs, their bullets, the fish, the timers, then oxygen and surfacing.
    fn act<R: GameRng>(&mut self, a: usize, rng: &mut R) -> (i32, bool) {
        if self.terminal {
            return (0, true);
        }
        self.spawn(rng);
        self.move_sub(a);
        let mut r = self.move_friendly_bullets();
        self.move_divers();
        r += self.move_enemy_subs();
        self.move_enemy_bullets();
        r += self.move_enemy_fish();
        self.count_down_timers();
        r += self.breathe();
        (r, self.terminal)
    }

    fn state(&self, g: &mut Grid) {
        g.set(0, self.sub_y, self.sub_x);
        let back_x = if self.sub_or { self.sub_x - 1 } else { self.sub_x + 1 };
        g.set(1, self.sub_y, back_x.rem_euclid(10)); // numpy's index -1 is the last column
        let oxygen_cells = self.oxygen.max(0) * 10 / MAX_OXYGEN;
        for x in 0..oxygen_cells {
            g.set(7, 9, x);
        }
        // state[9, 9 - diver_count : 9]: empty once the count is below 1
        for x in (9 - self.diver_count).clamp(0, 9)..9 {
            g.set(8, 9, x);
        }
        for b in &self.f_bullets {
            g.set(2, b[1], b[0]);
        }
        for b in &self.e_bullets {
            g.set(4, b[1], b[0]);
        }
        for (objects, channel) in [(&self.e_fish, 5), (&self.divers, 9)] {
            for f in objects.iter() {
                g.set(channel, f[1], f[0]);
                let back = if f[2] != 0 { f[0] - 1 } else { f[0] + 1 };
                if (0..=9).contains(&back) {
                    g.set(3, f[1], back);
                }
            }
        }
        for s in &self.e_subs {
            g.set(6, s[1], s[0]);
            let back = if s[2] != 0 { s[0] - 1 } else { s[0] + 1 };
            if (0..=9).contains(&back) {
                g.set(3, s[1], back);
            }
        }
    }

    fn difficulty_ramp(&self) -> Option<i32> {
        Some(self.ramp_index)
    }
}

impl Seaquest {
    fn at_sub(&self, x: i32, y: i32) -> bool {
        x == self.sub_x && y == self.sub_y
    }

    /// An enemy, then a diver, for each whose spawn timer has run out.
    fn spawn<R: GameRng>(&mut self, rng: &mut R) {
        if self.e_spawn_timer == 0 {
            self.spawn_enemy(rng);
            self.e_spawn_timer = self.e_spawn_speed;
        }
        if self.d_spawn_timer == 0 {
            self.spawn_diver(rng);
            self.d_spawn_timer = DIVER_SPAWN_SPEED;
        }
    }

    /// The player's action: a shot when the cooldown allows one (refused, fire does nothing), or
    /// one cell of a move (left and right also turn the sub).
    fn move_sub(&mut self, a: usize) {
        if a == ACT_FIRE && self.shot_timer == 0 {
            self.f_bullets.push([self.sub_x, self.sub_y, self.sub_or as i32]);
            self.shot_timer = SHOT_COOL_DOWN;
        } else if a == ACT_LEFT {
            self.sub_x = (self.sub_x - 1).max(0);
            self.sub_or = false;
        } else if a == ACT_RIGHT {
            self.sub_x = (self.sub_x + 1).min(9);
            self.sub_or = true;
        } else if a == ACT_UP {
            self.sub_y = (self.sub_y - 1).max(0);
        } else if a == ACT_DOWN {
            self.sub_y = (self.sub_y + 1).min(8);
        }
    }

    /// The player's bullets move; one that leaves the screen is gone, one that meets a fish or an
    /// enemy sub takes it (+1). Returns the reward.
    fn move_friendly_bullets(&mut self) -> i32 {
        let mut r = 0;
        let mut walk = RevWalk::new(self.f_bullets.len());
        while let Some(i) = walk.next(self.f_bullets.len()) {
            let mut b = self.f_bullets[i];
            b[0] = step_x(b[0], b[2]);
            self.f_bullets[i] = b;
            if b[0] < 0 || b[0] > 9 {
                remove_value(&mut self.f_bullets, b);
            } else if let Some(j) = self.e_fish.iter().position(|f| f[0] == b[0] && f[1] == b[1]) {
                self.e_fish.remove(j);
                remove_value(&mut self.f_bullets, b);
                r += 1;
            } else if let Some(j) = self.e_subs.iter().position(|s| s[0] == b[0] && s[1] == b[1]) {
                self.e_subs.remove(j);
                remove_value(&mut self.f_bullets, b);
                r += 1;
            }
        }
        r
    }

    /// The divers move on their timers; the player picks up one it meets (before or after its
    /// move) while it carries fewer than six.
    fn move_divers(&mut self) {
        let mut walk = RevWalk::new(self.divers.len());
        while let Some(i) = walk.next(self.divers.len()) {
            let mut d = self.divers[i];
            let mut tracked = Some(i);
            if self.at_sub(d[0], d[1]) && self.diver_count < 6 {
                remove_eq(&mut self.divers, d, &mut tracked);
                self.diver_count += 1;
            } else if d[3] == 0 {
                d[3] = DIVER_MOVE_INTERVAL;
                d[0] = step_x(d[0], d[2]);
                write_back(&mut self.divers, tracked, d);
                if d[0] < 0 || d[0] > 9 {
                    remove_eq(&mut self.divers, d, &mut tracked);
                } else if self.at_sub(d[0], d[1]) && self.diver_count < 6 {
                    remove_eq(&mut self.divers, d, &mut tracked);
                    self.diver_count += 1;
                }
            } else {
                d[3] -= 1;
                write_back(&mut self.divers, tracked, d);
            }
        }
    }

    /// The enemy subs move on their timers and shoot on theirs; one that meets the player ends
    /// the game, one that meets a player's bullet is taken (+1). A sub that left the screen still
    /// fires this step, as in the package. Returns the reward.
    fn move_enemy_subs(&mut self) -> i32 {
        let mut r = 0;
        let mut walk = RevWalk::new(self.e_subs.len());
        while let Some(i) = walk.next(self.e_subs.len()) {
            let mut s = self.e_subs[i];
            let mut tracked = Some(i);
            if self.at_sub(s[0], s[1]) {
                self.terminal = true;
            }
            if s[3] == 0 {
                s[3] = self.move_speed;
                s[0] = step_x(s[0], s[2]);
                write_back(&mut self.e_subs, tracked, s);
                if s[0] < 0 || s[0] > 9 {
                    remove_eq(&mut self.e_subs, s, &mut tracked);
                } else if self.at_sub(s[0], s[1]) {
                    self.terminal = true;
                } else if let Some(j) = self.f_bullets.iter().position(|b| b[0] == s[0] && b[1] == s[1]) {
                    remove_eq(&mut self.e_subs, s, &mut tracked);
                    self.f_bullets.remove(j);
                    r += 1;
                }
            } else {
                s[3] -= 1;
                write_back(&mut self.e_subs, tracked, s);
            }
            if s[4] == 0 {
                s[4] = ENEMY_SHOT_INTERVAL;
                write_back(&mut self.e_subs, tracked, s);
                self.e_bullets.push([s[0], s[1], s[2]]);
            } else {
                s[4] -= 1;
                write_back(&mut self.e_subs, tracked, s);
            }
        }
        r
    }

    /// The enemy bullets move; one that meets the player (before or after its move) ends the game.
    fn move_enemy_bullets(&mut self) {
        let mut walk = RevWalk::new(self.e_bullets.len());
        while let Some(i) = walk.next(self.e_bullets.len()) {
            let mut b = self.e_bullets[i];
            if self.at_sub(b[0], b[1]) {
                self.terminal = true;
            }
            b[0] = step_x(b[0], b[2]);
            self.e_bullets[i] = b;
            if b[0] < 0 || b[0] > 9 {
                remove_value(&mut self.e_bullets, b);
            } else if self.at_sub(b[0], b[1]) {
                self.terminal = true;
            }
        }
    }

    /// The fish move on their timers; one that meets the player ends the game, one that meets a
    /// player's bullet is taken (+1). Returns the reward.
    fn move_enemy_fish(&mut self) -> i32 {
        let mut r = 0;
        let mut walk = RevWalk::new(self.e_fish.len());
        while let Some(i) = walk.next(self.e_fish.len()) {
            let mut f = self.e_fish[i];
            let mut tracked = Some(i);
            if self.at_sub(f[0], f[1]) {
                self.terminal = true;
            }
            if f[3] == 0 {
                f[3] = self.move_speed;
                f[0] = step_x(f[0], f[2]);
                write_back(&mut self.e_fish, tracked, f);
                if f[0] < 0 || f[0] > 9 {
                    remove_eq(&mut self.e_fish, f, &mut tracked);
                } else if self.at_sub(f[0], f[1]) {
                    self.terminal = true;
                } else if let Some(j) = self.f_bullets.iter().position(|b| b[0] == f[0] && b[1] == f[1]) {
                    remove_eq(&mut self.e_fish, f, &mut tracked);
                    self.f_bullets.remove(j);
                    r += 1;
                }
            } else {
                f[3] -= 1;
                write_back(&mut self.e_fish, tracked, f);
            }
        }
        r
    }

    /// The spawn timers and the shot cooldown count down to 0.
    fn count_down_timers(&mut self) {
        if self.e_spawn_timer > 0 {
            self.e_spawn_timer -= 1;
        }
        if self.d_spawn_timer > 0 {
            self.d_spawn_timer -= 1;
        }
        if self.shot_timer > 0 {
            self.shot_timer -= 1;
        }
    }

    /// Oxygen and the surface: the game ends once the oxygen has run out; under water the
    /// oxygen runs down; coming up ends the game without divers and refills the oxygen with some
    /// ([`Self::surface_up`]). Returns the reward of coming up with six divers.
    fn breathe(&mut self) -> i32 {
        if self.oxygen <= 0 {
            self.terminal = true;
        }
        if self.sub_y > 0 {
            self.oxygen -= 1;
            self.surface = false;
        } else if !self.surface {
            if self.diver_count == 0 {
                self.terminal = true;
            } else {
                return self.surface_up();
            }
        }
        0
    }

    /// Surfacing with divers: full oxygen and one diver fewer; with six, a reward for the oxygen
    /// left (the package then also takes one diver from the emptied count, leaving -1). Every
    /// surfacing with divers climbs a level of the difficulty ramp while an interval is left to
    /// shorten.
    fn surface_up(&mut self) -> i32 {
        self.surface = true;
        let r = if self.diver_count == 6 {
            self.diver_count = 0;
            (self.oxygen * 10).div_euclid(MAX_OXYGEN) // Python's floor division
        } else {
            0
        };
        self.oxygen = MAX_OXYGEN;
        self.diver_count -= 1;
        let mut ramp = SpeedRamp { spawn_speed: &mut self.e_spawn_speed, move_speed: &mut self.move_speed, move_floor: 2, level: &mut self.ramp_index };
        if self.ramping && ramp.can_rise() {
            ramp.rise();
        }
        r
    }

    fn spawn_enemy<R: GameRng>(&mut self, rng: &mut R) {
        let right = rng.rand() < 0.5;
        let is_sub = rng.rand() < 1.0 / 3.0;
        let x = if right { 0 } else { 9 };
        let y = rng.randint(1, 9) as i32;
        let dir = right as i32;
        // no spawn in a row where an existing enemy goes the other way
        if self.e_subs.iter().any(|z| z[1] == y && z[2] != dir) || self.e_fish.iter().any(|z| z[1] == y && z[2] != dir) {
            return;
        }
        if is_sub {
            self.e_subs.push([x, y, dir, self.move_speed, ENEMY_SHOT_INTERVAL]);
        } else {
            self.e_fish.push([x, y, dir, self.move_speed]);
        }
    }

    fn spawn_diver<R: GameRng>(&mut self, rng: &mut R) {
        let right = rng.rand() < 0.5;
        let x = if right { 0 } else { 9 };
        let y = rng.randint(1, 9) as i32;
        self.divers.push([x, y, right as i32, DIVER_MOVE_INTERVAL]);
    }
}
