//! The fused crop + area resize + normalise kernel ([`Preprocessor`]).

use super::area::Taps;
use super::lanes::{fma4, max4, max_lanes, pack_rgb, rgb_px, sum_cells, Px};
use super::{luma, Color, Normalizer, Palette};
use crate::error::{CoreError, Result};

/// A frame handed to the kernel: row-major, `height x width`.
#[derive(Clone, Copy, Debug)]
pub enum Frame<'a> {
    /// Interleaved RGB bytes, `height * width * 3`.
    Rgb(&'a [u8]),
    /// Palette indices, `height * width`, coloured through a [`Palette`].
    Indexed(&'a [u8], &'a Palette),
}

/// Crop window in source pixels: rows [top, bottom), columns [left, right).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    pub top: usize,
    pub bottom: usize,
    pub left: usize,
    pub right: usize,
}

/// Configuration of the fused kernel.
#[derive(Clone, Debug)]
pub struct PreprocessConfig {
    pub in_height: usize,
    pub in_width: usize,
    pub crop: Crop,
    pub out_height: usize,
    pub out_width: usize,
    pub color: Color,
}

/// Pixels `span` of a frame (max-pooled with `prev`) as packed lanes into `row` (`+=` if `add`).
#[inline(always)]
fn load_packed_row(row: &mut [u64], frame: &Frame, prev: Option<&Frame>, span: (usize, usize), add: bool, gray: bool, pack: impl Fn(&[u8]) -> u64) {
    let (a, b) = span;
    match (frame, prev) {
        (Frame::Indexed(f, pal), None) => {
            let t = pal.packed(gray);
            if add {
                for (d, &i) in row.iter_mut().zip(&f[a..b]) {
                    *d += t[i as usize];
                }
            } else {
                for (d, &i) in row.iter_mut().zip(&f[a..b]) {
                    *d = t[i as usize];
                }
            }
        }
        (Frame::Rgb(f), None) => {
            let src = f[a * 3..b * 3].chunks_exact(3);
            if add {
                for (d, p) in row.iter_mut().zip(src) {
                    *d += pack(p);
                }
            } else {
                for (d, p) in row.iter_mut().zip(src) {
                    *d = pack(p);
                }
            }
        }
        (f, Some(g)) => {
            let px = |fr: &Frame, x: usize| -> u64 {
                match fr {
                    Frame::Indexed(buf, pal) => pal.packed(gray)[buf[a + x] as usize],
                    Frame::Rgb(buf) => pack(&buf[(a + x) * 3..(a + x) * 3 + 3]),
                }
            };
            for (x, d) in row.iter_mut().enumerate() {
                let v = max_lanes(px(f, x), px(g, x));
                *d = if add { *d + v } else { v };
            }
        }
    }
}

/// Crop + INTER_AREA resize + normalisation into float32 CHW.
///
/// When the crop width is a multiple of the output width (every Atari crop of the paper),
/// columns are summed in integers: one packed u64 per source pixel (four 16-bit lanes), and the
/// rows too when they divide (160x160 -> 80x80); fractional rows are weighted in floats.
/// Otherwise each cropped source row is converted once (palette lookup or RGB bytes, max-pooled
/// on the fly) and resampled horizontally with OpenCV's area weights; output rows are weighted
/// sums of those rows. Either way the normaliser's affine map is fused into the final write,
/// and unknown palette colours are caught through a dedicated lane.
#[derive(Clone, Debug)]
pub struct Preprocessor {
    cfg: PreprocessConfig,
    xs: Taps,
    ys: Taps,
    normalizer: Normalizer,
    affine: Option<Vec<(f32, f32)>>,
    /// Integer column factor (crop width a multiple of the output's, cells of <= 257 pixels
    /// in all), and the row factor when the rows divide as well.
    packed_cols: Option<usize>,
    packed_rows: Option<usize>,
    /// Packed paths: one packed source row, its cell sums, float rows for fractional heights.
    packed: Vec<u64>,
    cells: Vec<u64>,
    hplanar: Vec<f32>,
    row_sums: Vec<u16>,
    /// Fractional path: one converted source row, and every source row resampled horizontally.
    row: Vec<Px>,
    hrows: Vec<Px>,
}

impl Preprocessor {
    pub fn new(cfg: PreprocessConfig, normalizer: Normalizer) -> Result<Self> {
        let Crop { top, bottom, left, right } = cfg.crop;
        if cfg.in_height == 0 || cfg.in_width == 0 {
            return Err(CoreError::invalid("frame shape", format!("{}x{}", cfg.in_height, cfg.in_width), "non-empty"));
        }
        if !(top < bottom && bottom <= cfg.in_height) {
            return Err(CoreError::invalid(
                "crop",
                format!("rows ({top}, {bottom})"),
                format!("(top, bottom) with 0 <= top < bottom <= {}", cfg.in_height),
            ));
        }
        if !(left < right && right <= cfg.in_width) {
            return Err(CoreError::invalid(
                "crop",
                format!("columns ({left}, {right})"),
                format!("(left, right) with 0 <= left < right <= {}", cfg.in_width),
            ));
        }
        let (ch, cw) = (bottom - top, right - left);
        let (oh, ow) = (cfg.out_height, cfg.out_width);
        if oh == 0 || ow == 0 || oh > ch || ow > cw {
            return Err(CoreError::invalid(
                "size",
                format!("{oh}x{ow}"),
                format!("1..={ch} rows and 1..={cw} columns (area resize only shrinks the {ch}x{cw} crop)"),
            ));
        }
        let c = cfg.color.channels();
        if let Normalizer::Fixed { mean, .. } = &normalizer {
            if mean.len() != c {
                return Err(CoreError::invalid("normalize stats", format!("{} channels", mean.len()), format!("{c}")));
            }
        }
        let packed_rows = (ch % oh == 0).then(|| ch / oh);
        let packed_cols = (cw % ow == 0 && (cw / ow) * packed_rows.unwrap_or(1) <= 257).then(|| cw / ow);
        let fractional = packed_cols.is_none();
        Ok(Preprocessor {
            xs: Taps::new(cw, ow),
            ys: Taps::new(ch, oh),
            affine: normalizer.affine(c),
            normalizer,
            packed_cols,
            packed_rows,
            packed: vec![0; if fractional { 0 } else { cw }],
            cells: vec![0; if fractional { 0 } else { ow }],
            hplanar: Vec::new(),
            row_sums: vec![0; if fractional { 0 } else { cw * 3 }],
            row: vec![[0.0; 4]; if fractional { cw } else { 0 }],
            hrows: vec![[0.0; 4]; if fractional { ch * ow } else { 0 }],
            cfg,
        })
    }

    pub fn config(&self) -> &PreprocessConfig {
        &self.cfg
    }

    pub fn normalizer(&self) -> &Normalizer {
        &self.normalizer
    }

    pub fn normalizer_mut(&mut self) -> &mut Normalizer {
        &mut self.normalizer
    }

    /// Length of the CHW output.
    pub fn out_len(&self) -> usize {
        self.cfg.color.channels() * self.cfg.out_height * self.cfg.out_width
    }

    fn check(&self, f: &Frame) -> Result<()> {
        let px = self.cfg.in_height * self.cfg.in_width;
        let (got, expected, what) = match f {
            Frame::Rgb(b) => (b.len(), px * 3, "rgb frame"),
            Frame::Indexed(b, _) => (b.len(), px, "indexed frame"),
        };
        if got != expected {
            return Err(CoreError::Shape { what, got, expected });
        }
        Ok(())
    }

    /// Absolute source row `y` (max-pooled with `prev`) as packed 16-bit lanes, stored into
    /// `self.packed`, or added to it when `add` (summing the rows of a box in integers).
    fn load_packed(&mut self, frame: &Frame, prev: Option<&Frame>, y: usize, add: bool) {
        let Crop { left, right, .. } = self.cfg.crop;
        let span = (y * self.cfg.in_width + left, y * self.cfg.in_width + right);
        // one instantiation per colour mode keeps the branch out of the pixel loops
        if self.cfg.color == Color::Gray {
            load_packed_row(&mut self.packed, frame, prev, span, add, true, |p| luma(p[0], p[1], p[2]) as u64);
        } else {
            load_packed_row(&mut self.packed, frame, prev, span, add, false, |p| pack_rgb(p[0], p[1], p[2]));
        }
    }

    /// `self.packed[x]` = the RGB sums over rows `y0 .. y0 + fy` of column `x`, packed.
    fn pack_row_sums(&mut self, f: &[u8], y0: usize, fy: usize) {
        let Crop { left, right, .. } = self.cfg.crop;
        let iw = self.cfg.in_width;
        let sums = &mut self.row_sums;
        sums.iter_mut().for_each(|v| *v = 0);
        for y in y0..y0 + fy {
            for (s, &b) in sums.iter_mut().zip(&f[(y * iw + left) * 3..(y * iw + right) * 3]) {
                *s += b as u16;
            }
        }
        for (d, p) in self.packed.iter_mut().zip(sums.chunks_exact(3)) {
            *d = p[0] as u64 | (p[1] as u64) << 16 | (p[2] as u64) << 32;
        }
    }

    /// Integer-column paths: cells of `fx` columns summed as packed lanes. With an integer row
    /// factor `fy` the rows are summed in integers too (the paper's 160x160 -> 80x80); otherwise
    /// each source row's cells become floats and output rows are OpenCV-weighted sums of them.
    /// Returns true when an unknown palette colour was met.
    fn process_packed(&mut self, frame: &Frame, prev: Option<&Frame>, out: &mut [f32], fy: Option<usize>, fx: usize, aff: [(f32, f32); 3]) -> bool {
        let c = self.cfg.color.channels();
        let Crop { top, bottom, .. } = self.cfg.crop;
        let (oh, ow) = (self.cfg.out_height, self.cfg.out_width);
        let plane = oh * ow;
        let mut unknown = 0u64;
        match fy {
            Some(fy) => {
                let inv = 1.0 / (fy * fx) as f32;
                let rgb_rows = match (frame, prev) {
                    (Frame::Rgb(f), None) if self.cfg.color == Color::Rgb => Some(*f),
                    _ => None,
                };
                for oy in 0..oh {
                    match rgb_rows {
                        // RGB bytes: sum the block's rows as bytes first (contiguous, vectorised),
                        // then pack once per column instead of once per pixel.
                        Some(f) => self.pack_row_sums(f, top + oy * fy, fy),
                        None => {
                            for dy in 0..fy {
                                self.load_packed(frame, prev, top + oy * fy + dy, dy > 0);
                            }
                        }
                    }
                    unknown |= sum_cells(&mut self.cells, &self.packed, fx);
                    let total = &self.cells;
                    for ch in 0..c {
                        let (sc, off) = (aff[ch].0 * inv, aff[ch].1);
                        let shift = 16 * ch;
                        let dst = &mut out[ch * plane + oy * ow..ch * plane + (oy + 1) * ow];
                        for (d, &v) in dst.iter_mut().zip(total) {
                            *d = (((v >> shift) & 0xffff) as i32) as f32 * sc + off;
                        }
                    }
                }
            }
            None => {
                let ch_rows = bottom - top;
                let inv = 1.0 / fx as f32;
                // planar [channel][source row][column] of horizontally averaged rows
                let mut hrows = std::mem::take(&mut self.hplanar);
                hrows.resize(c * ch_rows * ow, 0.0);
                for sy in 0..ch_rows {
                    self.load_packed(frame, prev, top + sy, false);
                    unknown |= sum_cells(&mut self.cells, &self.packed, fx);
                    for ch in 0..c {
                        let shift = 16 * ch;
                        let dst = &mut hrows[(ch * ch_rows + sy) * ow..(ch * ch_rows + sy + 1) * ow];
                        for (d, &v) in dst.iter_mut().zip(&self.cells) {
                            *d = (((v >> shift) & 0xffff) as i32) as f32 * inv;
                        }
                    }
                }
                let yk = self.ys.width;
                for ch in 0..c {
                    let (sc, off) = aff[ch];
                    let src = &hrows[ch * ch_rows * ow..(ch + 1) * ch_rows * ow];
                    for oy in 0..oh {
                        let (s0, ws) = (self.ys.starts[oy], &self.ys.weights[oy * yk..(oy + 1) * yk]);
                        let dst = &mut out[ch * plane + oy * ow..ch * plane + (oy + 1) * ow];
                        dst.iter_mut().for_each(|d| *d = 0.0);
                        for (k, &w) in ws.iter().enumerate() {
                            if w != 0.0 {
                                for (d, &v) in dst.iter_mut().zip(&src[(s0 + k) * ow..(s0 + k + 1) * ow]) {
                                    *d += w * v;
                                }
                            }
                        }
                        dst.iter_mut().for_each(|d| *d = *d * sc + off);
                    }
                }
                self.hplanar = hrows;
            }
        }
        unknown >> 48 != 0
    }

    /// Fractional path: horizontal pass over each cropped source row once, then vertical sums.
    fn process_fractional(&mut self, frame: &Frame, prev: Option<&Frame>, out: &mut [f32], aff: [(f32, f32); 3]) -> bool {
        let c = self.cfg.color.channels();
        let gray = self.cfg.color == Color::Gray;
        let Crop { top, bottom, left, right } = self.cfg.crop;
        let iw = self.cfg.in_width;
        let (oh, ow) = (self.cfg.out_height, self.cfg.out_width);
        let plane = oh * ow;
        let xk = self.xs.width;
        for sy in 0..bottom - top {
            let y = top + sy;
            let (a, b) = (y * iw + left, y * iw + right);
            let row = &mut self.row;
            match (frame, prev) {
                (Frame::Indexed(f, pal), None) => {
                    let t = pal.floats(gray);
                    for (d, &i) in row.iter_mut().zip(&f[a..b]) {
                        *d = t[i as usize];
                    }
                }
                (Frame::Rgb(f), None) => {
                    for (d, p) in row.iter_mut().zip(f[a * 3..b * 3].chunks_exact(3)) {
                        *d = rgb_px(p, gray);
                    }
                }
                (f, Some(g)) => {
                    let px = |fr: &Frame, x: usize| -> Px {
                        match fr {
                            Frame::Indexed(buf, pal) => pal.floats(gray)[buf[a + x] as usize],
                            Frame::Rgb(buf) => rgb_px(&buf[(a + x) * 3..(a + x) * 3 + 3], gray),
                        }
                    };
                    for (x, d) in row.iter_mut().enumerate() {
                        *d = max4(&px(f, x), &px(g, x));
                    }
                }
            }
            let hrow = &mut self.hrows[sy * ow..(sy + 1) * ow];
            for (ox, h) in hrow.iter_mut().enumerate() {
                let (sx, ws) = (self.xs.starts[ox], &self.xs.weights[ox * xk..(ox + 1) * xk]);
                let mut v = [0.0f32; 4];
                for (k, &w) in ws.iter().enumerate() {
                    fma4(&mut v, w, &row[sx + k]);
                }
                *h = v;
            }
        }
        let mut unknown = 0.0f32;
        let mut acc = vec![[0.0f32; 4]; ow];
        for oy in 0..oh {
            acc.iter_mut().for_each(|v| *v = [0.0; 4]);
            let (s0, ws) = self.ys.of(oy);
            for (k, &w) in ws.iter().enumerate() {
                if w != 0.0 {
                    for (d, h) in acc.iter_mut().zip(&self.hrows[(s0 + k) * ow..(s0 + k + 1) * ow]) {
                        fma4(d, w, h);
                    }
                }
            }
            for (ox, v) in acc.iter().enumerate() {
                unknown += v[3];
                for ch in 0..c {
                    out[ch * plane + oy * ow + ox] = v[ch] * aff[ch].0 + aff[ch].1;
                }
            }
        }
        unknown != 0.0
    }

    /// Run the pipeline on `frame` (max-pooled with `prev` when given) into `out` (CHW float32).
    pub fn process(&mut self, frame: Frame, prev: Option<Frame>, out: &mut [f32]) -> Result<()> {
        self.check(&frame)?;
        if let Some(p) = &prev {
            self.check(p)?;
        }
        if out.len() != self.out_len() {
            return Err(CoreError::Shape { what: "output", got: out.len(), expected: self.out_len() });
        }
        let aff: [(f32, f32); 3] = match &self.affine {
            Some(v) => std::array::from_fn(|i| v[i.min(v.len() - 1)]),
            None => [(1.0 / 255.0, 0.0); 3],
        };
        let unknown = match self.packed_cols {
            Some(fx) => self.process_packed(&frame, prev.as_ref(), out, self.packed_rows, fx, aff),
            None => self.process_fractional(&frame, prev.as_ref(), out, aff),
        };
        if unknown {
            return Err(CoreError::UnknownColour);
        }
        if self.affine.is_none() {
            self.normalizer.apply_unit(out, self.cfg.color.channels());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{test_config as cfg, AreaAxis};
    use super::*;

    #[test]
    fn resize_of_known_image_gives_known_answer() {
        // 4x4 gray ramp, each 2x2 block averages to a known value.
        let img: Vec<u8> = (0..16u8).flat_map(|v| [v * 10, v * 10, v * 10]).collect();
        let crop = Crop { top: 0, bottom: 4, left: 0, right: 4 };
        let mut p = Preprocessor::new(cfg(4, 4, crop, 2, 2, Color::Rgb), Normalizer::None).unwrap();
        let mut out = vec![0.0; 12];
        p.process(Frame::Rgb(&img), None, &mut out).unwrap();
        let expect = [25.0, 45.0, 105.0, 125.0].map(|v: f32| v / 255.0);
        for c in 0..3 {
            for i in 0..4 {
                assert!((out[c * 4 + i] - expect[i]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn crop_selects_the_window_and_rejects_bad_bounds() {
        // 6x4 image: rows 0 and 5 are 255, the rest 0; cropping rows 1..5 gives all zeros.
        let mut img = vec![0u8; 6 * 4 * 3];
        for x in 0..4 * 3 {
            img[x] = 255;
            img[5 * 12 + x] = 255;
        }
        let crop = Crop { top: 1, bottom: 5, left: 0, right: 4 };
        let mut p = Preprocessor::new(cfg(6, 4, crop, 2, 2, Color::Gray), Normalizer::None).unwrap();
        let mut out = vec![1.0; 4];
        p.process(Frame::Rgb(&img), None, &mut out).unwrap();
        assert_eq!(out, vec![0.0; 4]);
        let bad = |c: Crop, oh: usize| Preprocessor::new(cfg(6, 4, c, oh, 2, Color::Gray), Normalizer::None).is_err();
        assert!(bad(Crop { top: 4, bottom: 4, left: 0, right: 4 }, 1));
        assert!(bad(Crop { top: 0, bottom: 7, left: 0, right: 4 }, 2));
        assert!(bad(Crop { top: 0, bottom: 6, left: 0, right: 5 }, 2));
        assert!(bad(Crop { top: 0, bottom: 2, left: 0, right: 4 }, 3));
        let mut out = vec![0.0; 3];
        assert!(p.process(Frame::Rgb(&img), None, &mut out).is_err());
        assert!(p.process(Frame::Rgb(&img[..10]), None, &mut vec![0.0; 4]).is_err());
    }

    #[test]
    fn max_pool_takes_the_brighter_frame() {
        let a = vec![10u8; 4 * 3];
        let mut b = vec![0u8; 4 * 3];
        b[0] = 200;
        let crop = Crop { top: 0, bottom: 2, left: 0, right: 2 };
        let mut p = Preprocessor::new(cfg(2, 2, crop, 1, 1, Color::Rgb), Normalizer::None).unwrap();
        let mut out = vec![0.0; 3];
        p.process(Frame::Rgb(&a), Some(Frame::Rgb(&b)), &mut out).unwrap();
        assert!((out[0] - (200.0 + 30.0) / 4.0 / 255.0).abs() < 1e-6);
        assert!((out[1] - 10.0 / 255.0).abs() < 1e-6);
    }

    /// Straightforward 2-D area resize with the same taps, as the test's reference.
    fn naive(img: &[u8], h: usize, w: usize, crop: Crop, oh: usize, ow: usize, gray: bool, prev: Option<&[u8]>) -> Vec<f32> {
        let _ = h;
        let ys = AreaAxis::new(crop.bottom - crop.top, oh);
        let xs = AreaAxis::new(crop.right - crop.left, ow);
        let c = if gray { 1 } else { 3 };
        let mut out = vec![0.0f32; c * oh * ow];
        let px = |y: usize, x: usize, ch: usize| -> f64 {
            let at = |buf: &[u8]| -> f64 {
                let p = &buf[(y * w + x) * 3..(y * w + x) * 3 + 3];
                if gray { luma(p[0], p[1], p[2]) as f64 } else { p[ch] as f64 }
            };
            prev.map_or(at(img), |q| at(img).max(at(q)))
        };
        for oy in 0..oh {
            for ox in 0..ow {
                for ch in 0..c {
                    let mut v = 0.0;
                    for &(sy, wy) in ys.taps_of(oy) {
                        for &(sx, wx) in xs.taps_of(ox) {
                            v += wy as f64 * wx as f64 * px(crop.top + sy, crop.left + sx, ch);
                        }
                    }
                    out[ch * oh * ow + oy * ow + ox] = (v / 255.0) as f32;
                }
            }
        }
        out
    }

    #[test]
    fn every_path_matches_the_naive_area_resize() {
        let (h, w) = (210, 160);
        let img: Vec<u8> = (0..h * w * 3).map(|i| ((i * 2654435761usize) >> 13) as u8).collect();
        let img2: Vec<u8> = (0..h * w * 3).map(|i| ((i * 40503usize) >> 7) as u8).collect();
        let cases = [
            (Crop { top: 30, bottom: 190, left: 0, right: 160 }, 80, 80), // integer rows and columns
            (Crop { top: 12, bottom: 200, left: 0, right: 160 }, 80, 80), // fractional rows
            (Crop { top: 0, bottom: 84, left: 0, right: 96 }, 80, 80),    // fractional both (CarRacing)
            (Crop { top: 5, bottom: 205, left: 3, right: 158 }, 50, 31),  // odd window
        ];
        for (crop, oh, ow) in cases {
            for color in [Color::Rgb, Color::Gray] {
                for pool in [false, true] {
                    let cfg = PreprocessConfig { in_height: h, in_width: w, crop, out_height: oh, out_width: ow, color };
                    let mut p = Preprocessor::new(cfg, Normalizer::None).unwrap();
                    let mut out = vec![0.0; p.out_len()];
                    let prev = pool.then_some(Frame::Rgb(&img2));
                    p.process(Frame::Rgb(&img), prev, &mut out).unwrap();
                    let want = naive(&img, h, w, crop, oh, ow, color == Color::Gray, pool.then_some(&img2[..]));
                    let worst = out.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
                    assert!(worst < 1e-4, "{crop:?} {color:?} pool={pool}: {worst}");
                }
            }
        }
    }
}
