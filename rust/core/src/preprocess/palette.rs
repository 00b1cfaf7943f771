//! Colour lookup for indexed (palette) frames, learned from the emulator's own RGB screens.

use super::lanes::{pack_rgb, rgb_px, Px, UNKNOWN_LANE};
use super::luma;
use crate::error::{CoreError, Result};

/// Colour lookup for indexed (palette) frames, learned from the emulator's own RGB screens,
/// so it is right for NTSC, PAL and SECAM ROMs alike.
#[derive(Clone, Debug)]
pub struct Palette {
    rgb: [[u8; 3]; 256],
    known: [bool; 256],
    /// Per index, 16-bit lanes packed in a u64: [R, G, B, unknown] and [Y, 0, 0, unknown].
    /// Sums of up to 257 pixels stay within their lanes (the integer box path).
    packed_rgb: [u64; 256],
    packed_gray: [u64; 256],
    /// Per index, float [R, G, B, unknown] and [Y, Y, Y, unknown] (the fractional path).
    float_rgb: Box<[Px; 256]>,
    float_gray: Box<[Px; 256]>,
}

impl Default for Palette {
    fn default() -> Self {
        Palette {
            rgb: [[0; 3]; 256],
            known: [false; 256],
            packed_rgb: [UNKNOWN_LANE; 256],
            packed_gray: [UNKNOWN_LANE; 256],
            float_rgb: Box::new([[0.0, 0.0, 0.0, 1.0]; 256]),
            float_gray: Box::new([[0.0, 0.0, 0.0, 1.0]; 256]),
        }
    }
}

impl Palette {
    /// Learn index -> RGB from an indexed frame and the RGB frame of the same screen.
    /// Fails if the two disagree (one index seen with two colours).
    pub fn learn(&mut self, indexed: &[u8], rgb: &[u8]) -> Result<()> {
        if rgb.len() != indexed.len() * 3 {
            return Err(CoreError::Shape { what: "rgb screen", got: rgb.len(), expected: indexed.len() * 3 });
        }
        for (&i, px) in indexed.iter().zip(rgb.chunks_exact(3)) {
            let c = [px[0], px[1], px[2]];
            let k = i as usize;
            if self.known[k] {
                if self.rgb[k] != c {
                    return Err(CoreError::invalid(
                        "palette",
                        format!("index {i} seen as {:?} and {:?}", self.rgb[k], c),
                        "one colour per index",
                    ));
                }
            } else {
                self.rgb[k] = c;
                self.known[k] = true;
                self.packed_rgb[k] = pack_rgb(c[0], c[1], c[2]);
                self.packed_gray[k] = luma(c[0], c[1], c[2]) as u64;
                self.float_rgb[k] = rgb_px(px, false);
                self.float_gray[k] = rgb_px(px, true);
            }
        }
        Ok(())
    }

    pub fn is_known(&self, i: u8) -> bool {
        self.known[i as usize]
    }

    /// Whether every index in `indexed` has a known colour.
    pub fn covers(&self, indexed: &[u8]) -> bool {
        let mut ok = true;
        for &i in indexed {
            ok &= self.known[i as usize];
        }
        ok
    }

    pub fn clear(&mut self) {
        *self = Palette::default();
    }

    /// The packed-lane table of the kernel's integer paths (gray or RGB lanes).
    pub(super) fn packed(&self, gray: bool) -> &[u64; 256] {
        if gray {
            &self.packed_gray
        } else {
            &self.packed_rgb
        }
    }

    /// The float-lane table of the kernel's fractional path (gray or RGB lanes).
    pub(super) fn floats(&self, gray: bool) -> &[Px; 256] {
        if gray {
            &self.float_gray
        } else {
            &self.float_rgb
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{test_config as cfg, Color, Crop, Frame, Normalizer, Preprocessor};
    use super::*;

    #[test]
    fn indexed_frames_need_known_colours_and_match_rgb() {
        let idx: Vec<u8> = (0..16).map(|i| (i % 4) as u8 * 2).collect();
        let rgb: Vec<u8> = idx.iter().flat_map(|&i| [i * 30, 255 - i * 30, i]).collect();
        let mut pal = Palette::default();
        let crop = Crop { top: 0, bottom: 4, left: 0, right: 4 };
        let mut p = Preprocessor::new(cfg(4, 4, crop, 2, 2, Color::Rgb), Normalizer::None).unwrap();
        let mut out = vec![0.0; 12];
        assert!(matches!(p.process(Frame::Indexed(&idx, &pal), None, &mut out), Err(CoreError::UnknownColour)));
        pal.learn(&idx, &rgb).unwrap();
        assert!(pal.covers(&idx));
        p.process(Frame::Indexed(&idx, &pal), None, &mut out).unwrap();
        let mut want = vec![0.0; 12];
        p.process(Frame::Rgb(&rgb), None, &mut want).unwrap();
        assert_eq!(out, want);
        let mut wrong = rgb.clone();
        wrong[0] = 1;
        assert!(pal.learn(&idx, &wrong).is_err());
    }
}
