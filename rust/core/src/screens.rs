//! The emulator-facing half of an Atari env step: the screens the frame-skip loop grabs as
//! palette indices, the palette learned from the emulator's own RGB screens, and the step
//! pipeline (skip, grab, colour through the palette inside the fused kernel).
//!
//! Grabbing indices and colouring them in the kernel is cheaper than grabbing RGB (the grab is
//! about 8% of a step); the palette is learned on the fly, so NTSC, PAL and SECAM ROMs all work.

use crate::error::{CoreError, Result};
use crate::frameskip::{skip_step, Emulator, SkipSampler, StepOutcome};
use crate::preprocess::{Frame, Palette, Preprocessor};

/// The two indexed screens of a step (slot 0 the last frame, slot 1 the one before it, for
/// max-pooling), a scratch RGB screen, and the palette learned from them.
#[derive(Clone, Debug)]
pub struct Screens {
    indexed: [Vec<u8>; 2],
    rgb: Vec<u8>,
    palette: Palette,
    width: usize,
    /// Rows [top, bottom) the kernel reads: only their colours must be known.
    crop_rows: (usize, usize),
}

impl Screens {
    pub fn new(height: usize, width: usize, crop_rows: (usize, usize)) -> Result<Self> {
        let (top, bottom) = crop_rows;
        if !(top < bottom && bottom <= height) {
            return Err(CoreError::invalid("crop", format!("rows ({top}, {bottom})"), format!("0 <= top < bottom <= {height}")));
        }
        let px = height * width;
        Ok(Screens { indexed: [vec![0; px], vec![0; px]], rgb: vec![0; px * 3], palette: Palette::default(), width, crop_rows })
    }

    /// Grab the current screen's indices into `slot`. The pooled frame (slot 1) is gone after
    /// the next `act`, so its colours are learned now if the palette does not cover them.
    pub fn grab<E: Emulator>(&mut self, emu: &mut E, slot: usize) -> Result<()> {
        emu.screen(&mut self.indexed[slot])?;
        if slot == 1 {
            let (top, bottom) = self.crop_rows;
            if !self.palette.covers(&self.indexed[1][top * self.width..bottom * self.width]) {
                self.learn(emu, 1)?;
            }
        }
        Ok(())
    }

    /// Learn the palette from the RGB screen of the frame whose indices are in `slot` (the
    /// emulator's current screen). Fails if the emulator disagrees with what was learned.
    pub fn learn<E: Emulator>(&mut self, emu: &mut E, slot: usize) -> Result<()> {
        emu.screen_rgb(&mut self.rgb)?;
        self.palette.learn(&self.indexed[slot], &self.rgb)
    }

    /// The indices grabbed into `slot`.
    pub fn indexed(&self, slot: usize) -> &[u8] {
        &self.indexed[slot]
    }

    pub fn palette(&self) -> &Palette {
        &self.palette
    }
}

/// One native call per agent step: stochastic frame skip over an [`Emulator`], the indexed
/// screens, and the fused crop / resize / normalise kernel colouring them through the palette.
#[derive(Debug)]
pub struct StepPipeline {
    sampler: SkipSampler,
    pre: Preprocessor,
    screens: Screens,
    max_pool: bool,
}

impl StepPipeline {
    /// Screens of the preprocessor's input shape; `max_pool` pools the last two frames.
    pub fn new(sampler: SkipSampler, pre: Preprocessor, max_pool: bool) -> Result<Self> {
        let cfg = pre.config();
        let screens = Screens::new(cfg.in_height, cfg.in_width, (cfg.crop.top, cfg.crop.bottom))?;
        Ok(StepPipeline { sampler, pre, screens, max_pool })
    }

    /// Reseed the frame-skip RNG (from the seed split done at reset).
    pub fn reseed(&mut self, seed: u64) {
        self.sampler.reseed(seed)
    }

    pub fn preprocessor(&self) -> &Preprocessor {
        &self.pre
    }

    pub fn preprocessor_mut(&mut self) -> &mut Preprocessor {
        &mut self.pre
    }

    pub fn screens(&self) -> &Screens {
        &self.screens
    }

    /// Observation of the current screen (after a reset) into `out`. Learns from the RGB screen
    /// first: the learned palette is checked against the emulator once per reset.
    pub fn observe<E: Emulator>(&mut self, emu: &mut E, out: &mut [f32]) -> Result<()> {
        self.screens.grab(emu, 0)?;
        self.screens.learn(emu, 0)?;
        self.render(emu, false, out)
    }

    /// One agent step with `action`; the observation goes into `out`.
    pub fn step<E: Emulator>(&mut self, emu: &mut E, action: usize, out: &mut [f32]) -> Result<StepOutcome> {
        let outcome = skip_step(emu, &mut self.sampler, &mut self.screens, action, self.max_pool)?;
        self.render(emu, outcome.pooled, out)?;
        Ok(outcome)
    }

    /// Slot 0 (max-pooled with slot 1 when `pooled`) through the kernel. A colour never seen
    /// before: slot 0 is still the emulator's screen, so learn it from RGB and retry once.
    fn render<E: Emulator>(&mut self, emu: &mut E, pooled: bool, out: &mut [f32]) -> Result<()> {
        for attempt in 0..2 {
            let (pre, screens) = (&mut self.pre, &self.screens);
            let result = emu.detached(|| {
                let pal = &screens.palette;
                let prev = pooled.then_some(Frame::Indexed(&screens.indexed[1], pal));
                pre.process(Frame::Indexed(&screens.indexed[0], pal), prev, &mut *out)
            });
            match result {
                Err(CoreError::UnknownColour) if attempt == 0 => self.screens.learn(emu, 0)?,
                other => return other,
            }
        }
        unreachable!("slot 0 was learned from its own RGB screen")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fake_emulator::FakeAtari;
    use crate::preprocess::{Color, Crop, Normalizer, PreprocessConfig};

    fn pipeline(emu: &FakeAtari, crop: Crop, out: (usize, usize), skip: u32, max_pool: bool) -> StepPipeline {
        let cfg = PreprocessConfig {
            in_height: emu.height,
            in_width: emu.width,
            crop,
            out_height: out.0,
            out_width: out.1,
            color: Color::Rgb,
        };
        let pre = Preprocessor::new(cfg, Normalizer::None).unwrap();
        StepPipeline::new(SkipSampler::new(skip, skip, 0).unwrap(), pre, max_pool).unwrap()
    }

    /// The kernel on the emulator's RGB screens of frames `last` (and `before`, pooled).
    fn rgb_reference(p: &StepPipeline, emu: &FakeAtari, last: u32, before: Option<u32>) -> Vec<f32> {
        let mut pre = p.preprocessor().clone();
        let mut out = vec![0.0; pre.out_len()];
        let (a, b) = (emu.rgb_at(last), before.map(|f| emu.rgb_at(f)));
        pre.process(Frame::Rgb(&a), b.as_deref().map(Frame::Rgb), &mut out).unwrap();
        out
    }

    #[test]
    fn max_pool_of_two_frames_has_the_hand_computed_means() {
        // 2x2 screens into one pixel; skip 2 pools frames 1 and 2. Frame 1 indices (2, 4, 4, 6),
        // frame 2 (4, 6, 6, 0); colour of index i is (i, i / 2 + 10, 255 - i): per-channel maxima
        // R (4, 6, 6, 6), G (12, 13, 13, 13), B (253, 251, 251, 255).
        let mut emu = FakeAtari::new(2, 2, 100);
        let mut p = pipeline(&emu, Crop { top: 0, bottom: 2, left: 0, right: 2 }, (1, 1), 2, true);
        let mut out = vec![0.0; 3];
        p.observe(&mut emu, &mut out).unwrap();
        let outcome = p.step(&mut emu, 3, &mut out).unwrap();
        assert_eq!(outcome, StepOutcome { reward: 6.0, skip: 2, frames: 2, game_over: false, pooled: true });
        for (got, want) in out.iter().zip([22.0 / 4.0, 51.0 / 4.0, 1010.0 / 4.0]) {
            assert!((got - want / 255.0).abs() < 1e-6, "{out:?}");
        }
    }

    #[test]
    fn observe_learns_the_palette_and_matches_the_rgb_kernel() {
        let mut emu = FakeAtari::new(12, 8, 1000);
        let mut p = pipeline(&emu, Crop { top: 2, bottom: 10, left: 0, right: 8 }, (4, 4), 3, true);
        let mut out = vec![0.0; 48];
        p.observe(&mut emu, &mut out).unwrap();
        assert_eq!((emu.index_grabs, emu.rgb_grabs), (1, 1));
        assert_eq!(out, rgb_reference(&p, &emu, 0, None));
        for step in 1..=5 {
            p.step(&mut emu, 0, &mut out).unwrap();
            assert_eq!(out, rgb_reference(&p, &emu, 3 * step, Some(3 * step - 1)));
        }
        // Every colour was known after the reset: one index grab per pooled frame, no RGB.
        assert_eq!((emu.index_grabs, emu.rgb_grabs), (11, 1));
    }

    #[test]
    fn a_colour_that_appears_later_is_learned_and_the_kernel_retried() {
        // Index 200 shows up at row 5 from frame 7 on (inside the crop): the step ending on
        // frame 9 meets it first, on frame 8 (pooled) and frame 9 (last).
        let mut emu = FakeAtari::new(12, 8, 1000).with_late(200, 7..1000, 5);
        let mut p = pipeline(&emu, Crop { top: 2, bottom: 10, left: 0, right: 8 }, (4, 4), 3, true);
        let mut out = vec![0.0; 48];
        p.observe(&mut emu, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        assert!(!p.screens().palette().is_known(200));
        assert_eq!(emu.rgb_grabs, 1);
        p.step(&mut emu, 0, &mut out).unwrap();
        assert!(p.screens().palette().is_known(200));
        assert_eq!(emu.rgb_grabs, 2, "the pooled frame's new colour is learned once, at its grab");
        assert_eq!(out, rgb_reference(&p, &emu, 9, Some(8)));

        // Without pooling, the last frame meets it in the kernel: UnknownColour, learn, retry.
        let mut emu = FakeAtari::new(12, 8, 1000).with_late(200, 7..1000, 5);
        let mut p = pipeline(&emu, Crop { top: 2, bottom: 10, left: 0, right: 8 }, (4, 4), 3, false);
        p.observe(&mut emu, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        assert_eq!(emu.rgb_grabs, 2);
        assert_eq!(out, rgb_reference(&p, &emu, 9, None));
        p.step(&mut emu, 0, &mut out).unwrap();
        assert_eq!(emu.rgb_grabs, 2, "learned once");
        assert_eq!(out, rgb_reference(&p, &emu, 12, None));
    }

    #[test]
    fn a_colour_only_in_the_pooled_frame_is_learned_before_it_is_gone() {
        // Index 200 flashes on frame 5 only, the pooled frame of the second step (frames 4..6).
        // Retrying on slot 0 could not recover it: it must be learned when slot 1 is grabbed.
        let mut emu = FakeAtari::new(12, 8, 1000).with_late(200, 5..6, 5);
        let mut p = pipeline(&emu, Crop { top: 2, bottom: 10, left: 0, right: 8 }, (4, 4), 3, true);
        let mut out = vec![0.0; 48];
        p.observe(&mut emu, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        assert!(p.screens().palette().is_known(200));
        assert_eq!(out, rgb_reference(&p, &emu, 6, Some(5)));

        // Outside the crop rows it is never needed, so never learned.
        let mut emu = FakeAtari::new(12, 8, 1000).with_late(200, 5..6, 11);
        let mut p = pipeline(&emu, Crop { top: 2, bottom: 10, left: 0, right: 8 }, (4, 4), 3, true);
        p.observe(&mut emu, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        p.step(&mut emu, 0, &mut out).unwrap();
        assert!(!p.screens().palette().is_known(200));
        assert_eq!(emu.rgb_grabs, 1);
        assert_eq!(out, rgb_reference(&p, &emu, 6, Some(5)));
    }

    #[test]
    fn a_palette_that_disagrees_with_the_emulator_is_an_error() {
        let mut emu = FakeAtari::new(4, 4, 1000);
        let mut p = pipeline(&emu, Crop { top: 0, bottom: 4, left: 0, right: 4 }, (2, 2), 2, false);
        let mut out = vec![0.0; 12];
        p.observe(&mut emu, &mut out).unwrap();
        emu.recolour = 1; // the same indices now come with other RGB values
        let err = p.observe(&mut emu, &mut out).unwrap_err();
        assert!(matches!(err, CoreError::InvalidArgument { param: "palette", .. }), "{err}");
    }

    #[test]
    fn host_failures_pass_through_and_bad_buffers_are_shape_errors() {
        let mut emu = FakeAtari::new(4, 4, 1000);
        let mut p = pipeline(&emu, Crop { top: 0, bottom: 4, left: 0, right: 4 }, (2, 2), 2, false);
        let mut out = vec![0.0; 12];
        p.observe(&mut emu, &mut out).unwrap();
        emu.fail_at = Some(2);
        match p.step(&mut emu, 0, &mut out) {
            Err(CoreError::Host(e)) => assert_eq!(e.to_string(), "emulator failed at frame 2"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(p.observe(&mut emu, &mut [0.0; 5]), Err(CoreError::Shape { what: "output", .. })));
        assert!(Screens::new(4, 4, (3, 5)).is_err());
    }
}
