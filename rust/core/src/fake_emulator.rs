//! A deterministic stand-in for ALE in the unit tests: palette-indexed screens that change every
//! frame, optionally a colour that appears only later, and counters of the screen grabs.

use std::ops::Range;

use crate::error::{CoreError, Result};
use crate::frameskip::Emulator;

pub(crate) struct FakeAtari {
    /// Frames emulated so far; the screen shown is that of this frame.
    pub frame: u32,
    /// The game is over once `frame >= length`.
    pub length: u32,
    pub height: usize,
    pub width: usize,
    /// `(index, frames, row)`: `index` drawn at (`row`, 0) on the frames in the range.
    pub late: Option<(u8, Range<u32>, usize)>,
    /// Added to every red value of the RGB screen (0: the true colours).
    pub recolour: u8,
    /// `act` fails when it would emulate this frame.
    pub fail_at: Option<u32>,
    pub index_grabs: usize,
    pub rgb_grabs: usize,
}

impl FakeAtari {
    pub fn new(height: usize, width: usize, length: u32) -> Self {
        FakeAtari { frame: 0, length, height, width, late: None, recolour: 0, fail_at: None, index_grabs: 0, rgb_grabs: 0 }
    }

    pub fn with_late(mut self, index: u8, frames: Range<u32>, row: usize) -> Self {
        self.late = Some((index, frames, row));
        self
    }

    /// Index `i` is coloured (i, i / 2 + 10, 255 - i).
    pub fn colour(i: u8) -> [u8; 3] {
        [i, i / 2 + 10, 255 - i]
    }

    /// The palette indices of `frame`: 2 * ((frame + y + x) mod 4), plus the late colour.
    pub fn indices_at(&self, frame: u32) -> Vec<u8> {
        let mut v: Vec<u8> = (0..self.height * self.width)
            .map(|p| (((frame as usize + p / self.width + p % self.width) % 4) * 2) as u8)
            .collect();
        if let Some((index, frames, row)) = &self.late {
            if frames.contains(&frame) {
                v[row * self.width] = *index;
            }
        }
        v
    }

    pub fn rgb_at(&self, frame: u32) -> Vec<u8> {
        self.indices_at(frame).iter().flat_map(|&i| FakeAtari::colour(i)).collect()
    }
}

impl Emulator for FakeAtari {
    fn act(&mut self, action: usize) -> Result<f64> {
        if self.fail_at == Some(self.frame + 1) {
            return Err(CoreError::Host(format!("emulator failed at frame {}", self.frame + 1).into()));
        }
        self.frame += 1;
        Ok(action as f64)
    }

    fn game_over(&mut self) -> Result<bool> {
        Ok(self.frame >= self.length)
    }

    fn screen(&mut self, out: &mut [u8]) -> Result<()> {
        self.index_grabs += 1;
        out.copy_from_slice(&self.indices_at(self.frame));
        Ok(())
    }

    fn screen_rgb(&mut self, out: &mut [u8]) -> Result<()> {
        self.rgb_grabs += 1;
        let mut rgb = self.rgb_at(self.frame);
        rgb.iter_mut().step_by(3).for_each(|r| *r = r.wrapping_add(self.recolour));
        out.copy_from_slice(&rgb);
        Ok(())
    }
}
