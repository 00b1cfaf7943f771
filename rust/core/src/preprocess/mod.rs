//! The paper's input pipeline (section 5.1): crop to the play region, area-average down to
//! 80x80, scale to [0, 1], normalise, write float32 CHW. One fused, row-wise pass.
//!
//! By concern: [`area`] (OpenCV's INTER_AREA weights), [`palette`] (index -> RGB learned from
//! the emulator), [`normalizer`] (fixed or running statistics), [`kernel`] (the fused
//! [`Preprocessor`]); `lanes` holds the pixel encodings the palette tables and the kernel share.

mod lanes;

pub mod area;
pub mod kernel;
pub mod normalizer;
pub mod palette;

pub use area::AreaAxis;
pub use kernel::{Crop, Frame, PreprocessConfig, Preprocessor};
pub use normalizer::Normalizer;
pub use palette::Palette;

use crate::error::{CoreError, Result};

/// RGB (3 channels, the paper's code) or grayscale (1 channel, OpenCV's luma weights).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Color {
    Rgb,
    Gray,
}

impl Color {
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "rgb" => Ok(Color::Rgb),
            "gray" | "grey" | "grayscale" => Ok(Color::Gray),
            _ => Err(CoreError::invalid("color", format!("{s:?}"), "'rgb' or 'gray'")),
        }
    }
    pub fn channels(self) -> usize {
        match self {
            Color::Rgb => 3,
            Color::Gray => 1,
        }
    }
}

/// OpenCV's fixed-point RGB -> gray (`cv2.COLOR_RGB2GRAY` on uint8), so gray frames match it exactly.
#[inline]
pub fn luma(r: u8, g: u8, b: u8) -> u8 {
    ((r as u32 * 4899 + g as u32 * 9617 + b as u32 * 1868 + 8192) >> 14) as u8
}

/// A kernel configuration for the unit tests of this module's files.
#[cfg(test)]
fn test_config(h: usize, w: usize, crop: Crop, oh: usize, ow: usize, color: Color) -> PreprocessConfig {
    PreprocessConfig { in_height: h, in_width: w, crop, out_height: oh, out_width: ow, color }
}
