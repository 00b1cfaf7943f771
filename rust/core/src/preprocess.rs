//! The paper's input pipeline (section 5.1): crop to the play region, area-average down to
//! 80x80, scale to [0, 1], normalise, write float32 CHW. One fused, row-wise pass.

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

/// Observation normalisation after the resize (values first scaled to [0, 1]).
#[derive(Clone, Debug, PartialEq)]
pub enum Normalizer {
    /// x / 255.
    None,
    /// Per channel (x / 255 - mean) / std, with fixed statistics (the paper's per-game values).
    Fixed { mean: Vec<f32>, std: Vec<f32> },
    /// The paper code's running normaliser: EMA (weight `alpha`) of the frame mean and std,
    /// bias-corrected by 1 - alpha^n, output (x - mean) / (std + 1e-8).
    Running { alpha: f64, mean: f64, std: f64, count: u64 },
}

impl Normalizer {
    pub fn fixed(mean: Vec<f32>, std: Vec<f32>, channels: usize) -> Result<Self> {
        if mean.len() != channels || std.len() != channels {
            return Err(CoreError::invalid(
                "normalize stats",
                format!("mean of length {}, std of length {}", mean.len(), std.len()),
                format!("{channels} values each"),
            ));
        }
        if std.iter().any(|&s| !(s > 0.0) || !s.is_finite()) || mean.iter().any(|m| !m.is_finite()) {
            return Err(CoreError::invalid("normalize stats", format!("std {std:?}"), "finite mean, std > 0"));
        }
        Ok(Normalizer::Fixed { mean, std })
    }

    pub fn running(alpha: f64) -> Result<Self> {
        if !(alpha > 0.0 && alpha < 1.0) {
            return Err(CoreError::invalid("alpha", alpha, "a number in (0, 1)"));
        }
        Ok(Normalizer::Running { alpha, mean: 0.0, std: 0.0, count: 0 })
    }

    /// Per-channel affine (scale, offset) applied to raw 0..255 values, for `None` and `Fixed`.
    fn affine(&self, channels: usize) -> Option<Vec<(f32, f32)>> {
        match self {
            Normalizer::None => Some(vec![(1.0 / 255.0, 0.0); channels]),
            Normalizer::Fixed { mean, std } => {
                Some(mean.iter().zip(std).map(|(&m, &s)| (1.0 / (255.0 * s), -m / s)).collect())
            }
            Normalizer::Running { .. } => None,
        }
    }

    /// Normalise a whole frame of values already in [0, 1] (CHW, `channels` planes).
    pub fn apply_unit(&mut self, frame: &mut [f32], channels: usize) {
        match self {
            Normalizer::None => {}
            Normalizer::Fixed { mean, std } => {
                let plane = frame.len() / channels.max(1);
                for (c, chunk) in frame.chunks_mut(plane).enumerate() {
                    let (m, s) = (mean[c], std[c]);
                    chunk.iter_mut().for_each(|v| *v = (*v - m) / s);
                }
            }
            Normalizer::Running { alpha, mean, std, count } => {
                let n = frame.len().max(1) as f64;
                let fm = frame.iter().map(|&v| v as f64).sum::<f64>() / n;
                let fv = frame.iter().map(|&v| (v as f64 - fm).powi(2)).sum::<f64>() / n;
                *mean = *mean * *alpha + fm * (1.0 - *alpha);
                *std = *std * *alpha + fv.sqrt() * (1.0 - *alpha);
                *count += 1;
                let corr = 1.0 - alpha.powi((*count).min(i32::MAX as u64) as i32);
                let (um, us) = (*mean / corr, *std / corr);
                let (m, inv) = (um as f32, (1.0 / (us + 1e-8)) as f32);
                frame.iter_mut().for_each(|v| *v = (*v - m) * inv);
            }
        }
    }

    /// Forget the running statistics.
    pub fn reset(&mut self) {
        if let Normalizer::Running { mean, std, count, .. } = self {
            *mean = 0.0;
            *std = 0.0;
            *count = 0;
        }
    }
}

/// The source pixels each output pixel averages over, on one axis, as in OpenCV's INTER_AREA
/// (`computeResizeAreaTab`): fractional coverage at the ends of each cell.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaAxis {
    /// For output i: taps[offsets[i]..offsets[i + 1]].
    pub offsets: Vec<usize>,
    /// (source index, weight), weights of one output summing to 1.
    pub taps: Vec<(usize, f32)>,
}

impl AreaAxis {
    pub fn new(src: usize, dst: usize) -> Self {
        assert!(dst >= 1 && src >= dst, "area resize only reduces: {src} -> {dst}");
        let scale = src as f64 / dst as f64;
        let mut offsets = Vec::with_capacity(dst + 1);
        let mut taps = Vec::new();
        offsets.push(0);
        for d in 0..dst {
            let f1 = d as f64 * scale;
            let f2 = f1 + scale;
            let cell = scale.min(src as f64 - f1);
            let s2 = (f2.floor() as usize).min(src - 1);
            let s1 = (f1.ceil() as usize).min(s2);
            if s1 as f64 - f1 > 1e-3 {
                taps.push((s1 - 1, ((s1 as f64 - f1) / cell) as f32));
            }
            for s in s1..s2 {
                taps.push((s, (1.0 / cell) as f32));
            }
            if f2 - s2 as f64 > 1e-3 {
                taps.push((s2, ((f2 - s2 as f64).min(1.0).min(cell) / cell) as f32));
            }
            offsets.push(taps.len());
        }
        AreaAxis { offsets, taps }
    }

    /// Fixed-width layout for the hot loop: (starts, weights, width) with
    /// `out[i] = sum_k weights[i * width + k] * src[starts[i] + k]`; zero weights pad short cells.
    pub fn padded(&self, src: usize) -> (Vec<usize>, Vec<f32>, usize) {
        let width = (0..self.len()).map(|i| self.taps_of(i).len()).max().unwrap_or(1).max(1);
        let mut starts = Vec::with_capacity(self.len());
        let mut weights = vec![0.0f32; self.len() * width];
        for i in 0..self.len() {
            let taps = self.taps_of(i);
            let start = taps[0].0.min(src - width);
            starts.push(start);
            for &(s, w) in taps {
                weights[i * width + (s - start)] += w;
            }
        }
        (starts, weights, width)
    }

    pub fn taps_of(&self, i: usize) -> &[(usize, f32)] {
        &self.taps[self.offsets[i]..self.offsets[i + 1]]
    }

    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

const UNKNOWN_LANE: u64 = 1 << 48;

#[inline(always)]
fn pack_rgb(r: u8, g: u8, b: u8) -> u64 {
    r as u64 | (g as u64) << 16 | (b as u64) << 32
}

/// Per-lane max of two packed pixels.
#[inline(always)]
fn max_lanes(a: u64, b: u64) -> u64 {
    let mut out = 0;
    for shift in [0, 16, 32, 48] {
        out |= ((a >> shift) & 0xffff).max((b >> shift) & 0xffff) << shift;
    }
    out
}

/// `cells[i] = sum of acc[i * fx .. (i + 1) * fx]`; returns the OR of all cells.
#[inline]
fn sum_cells(cells: &mut [u64], acc: &[u64], fx: usize) -> u64 {
    #[inline(always)]
    fn fixed<const K: usize>(cells: &mut [u64], acc: &[u64]) -> u64 {
        let mut any = 0;
        for (d, c) in cells.iter_mut().zip(acc.chunks_exact(K)) {
            let mut v = 0;
            for &x in c {
                v += x;
            }
            *d = v;
            any |= v;
        }
        any
    }
    match fx {
        1 => fixed::<1>(cells, acc),
        2 => fixed::<2>(cells, acc),
        3 => fixed::<3>(cells, acc),
        4 => fixed::<4>(cells, acc),
        _ => {
            let mut any = 0;
            for (d, c) in cells.iter_mut().zip(acc.chunks_exact(fx)) {
                *d = c.iter().sum();
                any |= *d;
            }
            any
        }
    }
}

/// Colour lookup for indexed (palette) frames, learned from the emulator's own RGB screens,
/// so it is right for NTSC, PAL and SECAM ROMs alike.
#[derive(Clone, Debug)]
pub struct Palette {
    rgb: [[u8; 3]; 256],
    known: [bool; 256],
    /// Per index: RGBX bytes packed little-endian, and the gray (luma) byte.
    lut_rgbx: [u32; 256],
    lut_gray: [u8; 256],
    /// 1 for an index not learned yet.
    unknown: [u8; 256],
    /// Per index, 16-bit lanes packed in a u64: [R, G, B, unknown] and [Y, 0, 0, unknown].
    /// Sums of up to 257 pixels stay within their lanes (SWAR box filter).
    packed_rgb: [u64; 256],
    packed_gray: [u64; 256],
}

impl Default for Palette {
    fn default() -> Self {
        Palette {
            rgb: [[0; 3]; 256],
            known: [false; 256],
            lut_rgbx: [0; 256],
            lut_gray: [0; 256],
            unknown: [1; 256],
            packed_rgb: [UNKNOWN_LANE; 256],
            packed_gray: [UNKNOWN_LANE; 256],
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
                self.lut_rgbx[k] = u32::from_le_bytes([c[0], c[1], c[2], 0]);
                self.lut_gray[k] = luma(c[0], c[1], c[2]);
                self.unknown[k] = 0;
                self.packed_rgb[k] = pack_rgb(c[0], c[1], c[2]);
                self.packed_gray[k] = luma(c[0], c[1], c[2]) as u64;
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
}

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

/// One axis of the resize in the hot loop's fixed-width layout (see [`AreaAxis::padded`]).
#[derive(Clone, Debug)]
struct Taps {
    starts: Vec<usize>,
    weights: Vec<f32>,
    width: usize,
}

impl Taps {
    fn new(src: usize, dst: usize) -> Self {
        let (starts, weights, width) = AreaAxis::new(src, dst).padded(src);
        Taps { starts, weights, width }
    }

    fn of(&self, i: usize) -> (usize, &[f32]) {
        (self.starts[i], &self.weights[i * self.width..(i + 1) * self.width])
    }
}

/// Write row `y` of the crop as interleaved bytes into `dst` (RGBX words for indexed RGB,
/// one luma byte per pixel for gray) and return the bytes to accumulate with their lane count.
/// Sets `*bad` when an index has no known colour.
#[inline]
fn row_bytes<'a>(frame: &Frame<'a>, a: usize, b: usize, gray: bool, dst: &'a mut [u32], bad: &mut u8) -> (&'a [u8], usize) {
    let n = b - a;
    match *frame {
        Frame::Rgb(f) if !gray => {
            for (d, p) in dst[..n].iter_mut().zip(f[a * 3..b * 3].chunks_exact(3)) {
                *d = u32::from_le_bytes([p[0], p[1], p[2], 0]);
            }
            (&bytes_mut(&mut dst[..n])[..n * 4], 4)
        }
        Frame::Rgb(f) => {
            let out = bytes_mut(&mut dst[..n.div_ceil(4)]);
            for (d, p) in out.iter_mut().zip(f[a * 3..b * 3].chunks_exact(3)) {
                *d = luma(p[0], p[1], p[2]);
            }
            (&out[..n], 1)
        }
        Frame::Indexed(f, pal) if !gray => {
            let mut u = 0u8;
            for (d, &i) in dst[..n].iter_mut().zip(&f[a..b]) {
                *d = pal.lut_rgbx[i as usize];
                u |= pal.unknown[i as usize];
            }
            *bad |= u;
            (&bytes_mut(&mut dst[..n])[..n * 4], 4)
        }
        Frame::Indexed(f, pal) => {
            let mut u = 0u8;
            let out = bytes_mut(&mut dst[..n.div_ceil(4)]);
            for (d, &i) in out.iter_mut().zip(&f[a..b]) {
                *d = pal.lut_gray[i as usize];
                u |= pal.unknown[i as usize];
            }
            *bad |= u;
            (&out[..n], 1)
        }
    }
}

fn bytes_mut(words: &mut [u32]) -> &mut [u8] {
    // SAFETY: u8 has alignment 1 and every bit pattern is a valid u8; the length covers the words.
    unsafe { std::slice::from_raw_parts_mut(words.as_mut_ptr() as *mut u8, words.len() * 4) }
}

/// Crop + INTER_AREA resize + normalisation into float32 CHW.
///
/// Separable and vertical-first: for each output row, the weighted sum of its source rows is
/// accumulated as 4-lane pixels (palette lookup or RGB bytes, max-pooled on the fly), then
/// resampled horizontally, with the normaliser's affine map fused into the write.
#[derive(Clone, Debug)]
pub struct Preprocessor {
    cfg: PreprocessConfig,
    xs: Taps,
    ys: Taps,
    normalizer: Normalizer,
    affine: Option<Vec<(f32, f32)>>,
    /// Vertical accumulator of one output row, interleaved like the row bytes.
    acc: Vec<f32>,
    /// Row byte buffers for the frame and the pooled frame.
    row: Vec<u32>,
    row2: Vec<u32>,
    pooled: Vec<u8>,
    /// Integer scale factors (rows, columns) when the crop is an exact multiple of the output:
    /// then cells are plain box sums, done in integers.
    boxed: Option<(usize, usize)>,
    packed: Vec<u64>,
    cells: Vec<u64>,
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
        if cfg.out_height == 0 || cfg.out_width == 0 || cfg.out_height > ch || cfg.out_width > cw {
            return Err(CoreError::invalid(
                "size",
                format!("{}x{}", cfg.out_height, cfg.out_width),
                format!("1..={ch} rows and 1..={cw} columns (area resize only shrinks the {ch}x{cw} crop)"),
            ));
        }
        let c = cfg.color.channels();
        if let Normalizer::Fixed { mean, .. } = &normalizer {
            if mean.len() != c {
                return Err(CoreError::invalid("normalize stats", format!("{} channels", mean.len()), format!("{c}")));
            }
        }
        Ok(Preprocessor {
            xs: Taps::new(cw, cfg.out_width),
            ys: Taps::new(ch, cfg.out_height),
            affine: normalizer.affine(c),
            normalizer,
            acc: vec![0.0; cw * 4],
            row: vec![0; cw],
            row2: vec![0; cw],
            pooled: vec![0; cw * 4],
            boxed: (ch % cfg.out_height == 0 && cw % cfg.out_width == 0 && (ch / cfg.out_height) * (cw / cfg.out_width) <= 257)
                .then(|| (ch / cfg.out_height, cw / cfg.out_width)),
            packed: vec![0; cw],
            cells: vec![0; cfg.out_width],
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

    /// Row `y` of the crop as interleaved bytes (max-pooled with `prev`), with its lane count.
    #[inline]
    fn fetch_row<'s>(
        row: &'s mut [u32],
        row2: &'s mut [u32],
        pooled: &'s mut [u8],
        cfg: &PreprocessConfig,
        frame: &Frame<'s>,
        prev: Option<&Frame<'s>>,
        y: usize,
        bad: &mut u8,
    ) -> (&'s [u8], usize) {
        let Crop { left, right, .. } = cfg.crop;
        let gray = cfg.color == Color::Gray;
        let (a, b) = (y * cfg.in_width + left, y * cfg.in_width + right);
        let (bytes, lanes) = row_bytes(frame, a, b, gray, row, bad);
        match prev {
            None => (bytes, lanes),
            Some(p) => {
                let (other, _) = row_bytes(p, a, b, gray, row2, bad);
                let pooled = &mut pooled[..bytes.len()];
                for ((d, &x), &z) in pooled.iter_mut().zip(bytes).zip(other) {
                    *d = x.max(z);
                }
                (pooled, lanes)
            }
        }
    }

    /// Integer path: every output pixel is the mean of an `fy x fx` block, summed as packed
    /// 16-bit lanes (one u64 add per source pixel), then split into planar floats.
    fn process_boxed(&mut self, frame: &Frame, prev: Option<&Frame>, out: &mut [f32], fy: usize, fx: usize, aff: [(f32, f32); 3]) -> bool {
        let c = self.cfg.color.channels();
        let gray = self.cfg.color == Color::Gray;
        let Crop { top, left, right, .. } = self.cfg.crop;
        let iw = self.cfg.in_width;
        let (oh, ow) = (self.cfg.out_height, self.cfg.out_width);
        let plane = oh * ow;
        let inv = 1.0 / (fy * fx) as f32;
        let pack = |p: &[u8]| if gray { luma(p[0], p[1], p[2]) as u64 } else { pack_rgb(p[0], p[1], p[2]) };
        let lut = |pal: &'_ Palette| if gray { pal.packed_gray } else { pal.packed_rgb };
        let mut unknown = 0u64;
        for oy in 0..oh {
            let acc = &mut self.packed;
            acc.iter_mut().for_each(|v| *v = 0);
            for dy in 0..fy {
                let y = top + oy * fy + dy;
                let (a, b) = (y * iw + left, y * iw + right);
                match (frame, prev) {
                    (Frame::Indexed(f, pal), None) => {
                        let t = if gray { &pal.packed_gray } else { &pal.packed_rgb };
                        for (d, &i) in acc.iter_mut().zip(&f[a..b]) {
                            *d += t[i as usize];
                        }
                    }
                    (Frame::Rgb(f), None) => {
                        for (d, p) in acc.iter_mut().zip(f[a * 3..b * 3].chunks_exact(3)) {
                            *d += pack(p);
                        }
                    }
                    (f, Some(g)) => {
                        let px = |fr: &Frame, x: usize| -> u64 {
                            match fr {
                                Frame::Indexed(buf, pal) => lut(pal)[buf[a + x] as usize],
                                Frame::Rgb(buf) => pack(&buf[(a + x) * 3..(a + x) * 3 + 3]),
                            }
                        };
                        for (x, d) in acc.iter_mut().enumerate() {
                            *d += max_lanes(px(f, x), px(g, x));
                        }
                    }
                }
            }
            unknown |= sum_cells(&mut self.cells, acc, fx);
            for ch in 0..c {
                let (sc, off) = (aff[ch].0 * inv, aff[ch].1);
                let shift = 16 * ch;
                let dst = &mut out[ch * plane + oy * ow..ch * plane + (oy + 1) * ow];
                for (d, &v) in dst.iter_mut().zip(&self.cells) {
                    *d = (((v >> shift) & 0xffff) as i32) as f32 * sc + off;
                }
            }
        }
        unknown >> 48 != 0
    }

    /// `acc += w * row y` of the crop (max-pooled with `prev`); returns the lane count.
    #[inline]
    fn accumulate(&mut self, frame: &Frame, prev: Option<&Frame>, y: usize, w: f32, bad: &mut u8) -> usize {
        let (bytes, lanes) = Self::fetch_row(&mut self.row, &mut self.row2, &mut self.pooled, &self.cfg, frame, prev, y, bad);
        for (acc, &v) in self.acc.iter_mut().zip(bytes) {
            *acc += w * v as f32;
        }
        lanes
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
        let c = self.cfg.color.channels();
        let top = self.cfg.crop.top;
        let (oh, ow) = (self.cfg.out_height, self.cfg.out_width);
        let plane = oh * ow;
        let aff: [(f32, f32); 3] = match &self.affine {
            Some(v) => std::array::from_fn(|i| v[i.min(v.len() - 1)]),
            None => [(1.0 / 255.0, 0.0); 3],
        };
        if let Some((fy, fx)) = self.boxed {
            if self.process_boxed(&frame, prev.as_ref(), out, fy, fx, aff) {
                return Err(CoreError::UnknownColour);
            }
            if self.affine.is_none() {
                self.normalizer.apply_unit(out, c);
            }
            return Ok(());
        }
        let mut bad = 0u8;
        let mut lanes = c;
        for oy in 0..oh {
            self.acc.iter_mut().for_each(|v| *v = 0.0);
            let (s0, _) = self.ys.of(oy);
            for k in 0..self.ys.width {
                let w = self.ys.weights[oy * self.ys.width + k];
                if w != 0.0 {
                    lanes = self.accumulate(&frame, prev.as_ref(), top + s0 + k, w, &mut bad);
                }
            }
            let xw = self.xs.width;
            if lanes == 4 {
                for ox in 0..ow {
                    let sx = self.xs.starts[ox];
                    let mut v = [0.0f32; 4];
                    for (k, &w) in self.xs.weights[ox * xw..(ox + 1) * xw].iter().enumerate() {
                        let p = &self.acc[(sx + k) * 4..(sx + k) * 4 + 4];
                        for l in 0..4 {
                            v[l] += w * p[l];
                        }
                    }
                    for ch in 0..c {
                        out[ch * plane + oy * ow + ox] = v[ch] * aff[ch].0 + aff[ch].1;
                    }
                }
            } else {
                let (sc, off) = aff[0];
                let dst = &mut out[oy * ow..(oy + 1) * ow];
                for (ox, d) in dst.iter_mut().enumerate() {
                    let sx = self.xs.starts[ox];
                    let ws = &self.xs.weights[ox * xw..(ox + 1) * xw];
                    let v: f32 = ws.iter().zip(&self.acc[sx..sx + xw]).map(|(w, a)| w * a).sum();
                    *d = v * sc + off;
                }
            }
        }
        if bad != 0 {
            return Err(CoreError::UnknownColour);
        }
        if self.affine.is_none() {
            self.normalizer.apply_unit(out, c);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(h: usize, w: usize, crop: Crop, oh: usize, ow: usize, color: Color) -> PreprocessConfig {
        PreprocessConfig { in_height: h, in_width: w, crop, out_height: oh, out_width: ow, color }
    }

    #[test]
    fn area_axis_integer_scale_is_plain_average() {
        let a = AreaAxis::new(160, 80);
        assert_eq!(a.len(), 80);
        for i in 0..80 {
            assert_eq!(a.taps_of(i), &[(2 * i, 0.5), (2 * i + 1, 0.5)]);
        }
    }

    #[test]
    fn area_axis_fractional_weights_cover_each_cell() {
        // 5 -> 2: cells [0, 2.5) and [2.5, 5).
        let a = AreaAxis::new(5, 2);
        assert_eq!(a.taps_of(0), &[(0, 0.4), (1, 0.4), (2, 0.2)]);
        assert_eq!(a.taps_of(1), &[(2, 0.2), (3, 0.4), (4, 0.4)]);
        for src in [84usize, 96, 160, 188, 210] {
            let a = AreaAxis::new(src, 80);
            for i in 0..80 {
                let s: f32 = a.taps_of(i).iter().map(|t| t.1).sum();
                assert!((s - 1.0).abs() < 1e-5, "{src}: {s}");
            }
        }
    }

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

    #[test]
    fn fixed_normaliser_uses_channel_stats() {
        let img = vec![51u8; 4 * 3]; // 0.2
        let crop = Crop { top: 0, bottom: 2, left: 0, right: 2 };
        let norm = Normalizer::fixed(vec![0.1, 0.2, 0.3], vec![0.5, 0.25, 0.1], 3).unwrap();
        let mut p = Preprocessor::new(cfg(2, 2, crop, 1, 1, Color::Rgb), norm).unwrap();
        let mut out = vec![0.0; 3];
        p.process(Frame::Rgb(&img), None, &mut out).unwrap();
        for (o, e) in out.iter().zip([0.2, 0.0, -1.0]) {
            assert!((o - e).abs() < 1e-5, "{out:?}");
        }
        assert!(Normalizer::fixed(vec![0.0; 3], vec![0.0, 1.0, 1.0], 3).is_err());
        assert!(Normalizer::fixed(vec![0.0; 2], vec![1.0; 2], 3).is_err());
    }

    #[test]
    fn running_normaliser_statistics_are_bias_corrected_emas() {
        let mut n = Normalizer::running(0.9).unwrap();
        let mut f1 = vec![0.0, 1.0, 0.0, 1.0]; // mean 0.5, std 0.5
        n.apply_unit(&mut f1, 1);
        // after one frame the corrected stats equal the frame's own
        for (v, e) in f1.iter().zip([-1.0, 1.0, -1.0, 1.0]) {
            assert!((v - e).abs() < 1e-5);
        }
        let mut f2 = vec![1.0, 1.0, 1.0, 1.0]; // mean 1, std 0
        n.apply_unit(&mut f2, 1);
        let (m, s) = match &n {
            Normalizer::Running { mean, std, count, .. } => {
                assert_eq!(*count, 2);
                (*mean / (1.0 - 0.81), *std / (1.0 - 0.81))
            }
            _ => unreachable!(),
        };
        let em = (0.5 * 0.1 * 0.9 + 1.0 * 0.1) / 0.19;
        let es = (0.5 * 0.1 * 0.9) / 0.19;
        assert!((m - em).abs() < 1e-12 && (s - es).abs() < 1e-12);
        assert!(((f2[0] as f64) - (1.0 - em) / (es + 1e-8)).abs() < 1e-5);
        assert!(Normalizer::running(1.0).is_err());
        n.reset();
        assert!(matches!(n, Normalizer::Running { count: 0, .. }));
    }
}
