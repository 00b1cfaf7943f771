//! The Atari pipeline: the stochastic frame-skip loop over ale-py, the fused crop / resize /
//! normalise kernel, the learned palette and the normaliser.

use std::borrow::Cow;

use numpy::ndarray::{Array3, Dimension};
use numpy::{PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyReadonlyArray, PyReadonlyArray2, PyReadonlyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use saac_core::frameskip::{Emulator, SkipSampler as CoreSampler};
use saac_core::preprocess::{Color, Crop, Frame, Normalizer, Palette, PreprocessConfig, Preprocessor};
use saac_core::screens::StepPipeline;
use saac_core::CoreError;

use crate::errors::{host, CoreResult};

/// The array's bytes, borrowed when C-contiguous, copied otherwise.
fn bytes<'a, D: Dimension>(a: &'a PyReadonlyArray<'_, u8, D>) -> Cow<'a, [u8]> {
    match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().iter().copied().collect()),
    }
}

/// A fresh (c, h, w) float32 array filled by `fill`.
fn chw<'py>(
    py: Python<'py>,
    (c, h, w): (usize, usize, usize),
    fill: impl FnOnce(&mut [f32]) -> saac_core::error::Result<()>,
) -> CoreResult<Bound<'py, PyArray3<f32>>> {
    let mut out = vec![0.0f32; c * h * w];
    fill(&mut out)?;
    let out = Array3::from_shape_vec((c, h, w), out).expect("c * h * w elements");
    Ok(PyArray3::from_owned_array(py, out))
}

fn out_shape(pre: &Preprocessor) -> (usize, usize, usize) {
    let cfg = pre.config();
    (cfg.color.channels(), cfg.out_height, cfg.out_width)
}

/// The fused kernel from the Python-side settings.
#[allow(clippy::too_many_arguments)]
fn preprocessor(
    (in_height, in_width): (usize, usize),
    crop: (usize, usize, usize, usize),
    (out_height, out_width): (usize, usize),
    color: &str,
    normalize: &str,
    mean: Option<Vec<f32>>,
    std: Option<Vec<f32>>,
    alpha: f64,
) -> saac_core::error::Result<Preprocessor> {
    let color = Color::parse(color)?;
    let norm = Normalizer::from_mode(normalize, mean, std, alpha, color.channels())?;
    let crop = Crop { top: crop.0, bottom: crop.1, left: crop.2, right: crop.3 };
    Preprocessor::new(PreprocessConfig { in_height, in_width, crop, out_height, out_width, color }, norm)
}

/// Draws per-step frame skips k uniformly from [low, high] (inclusive), seeded explicitly.
#[pyclass(module = "saac._core")]
struct SkipSampler(CoreSampler);

#[pymethods]
impl SkipSampler {
    #[new]
    fn new(low: u32, high: u32, seed: u64) -> CoreResult<Self> {
        Ok(SkipSampler(CoreSampler::new(low, high, seed)?))
    }
    fn sample(&mut self) -> u32 {
        self.0.sample()
    }
    fn reseed(&mut self, seed: u64) {
        self.0.reseed(seed)
    }
    #[getter]
    fn bounds(&self) -> (u32, u32) {
        self.0.bounds()
    }
}

/// Fused crop + INTER_AREA resize + normalise of uint8 HxWx3 frames into float32 CHW.
#[pyclass(module = "saac._core")]
struct FramePreprocessor {
    pre: Preprocessor,
}

#[pymethods]
impl FramePreprocessor {
    #[new]
    #[pyo3(signature = (in_shape, crop, size, color="rgb", normalize="none", mean=None, std=None, alpha=0.9999))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        in_shape: (usize, usize),
        crop: (usize, usize, usize, usize),
        size: (usize, usize),
        color: &str,
        normalize: &str,
        mean: Option<Vec<f32>>,
        std: Option<Vec<f32>>,
        alpha: f64,
    ) -> CoreResult<Self> {
        Ok(FramePreprocessor { pre: preprocessor(in_shape, crop, size, color, normalize, mean, std, alpha)? })
    }

    /// Process one RGB frame (H, W, 3) uint8; the GIL is released while pixels are processed.
    fn __call__<'py>(&mut self, py: Python<'py>, frame: PyReadonlyArray3<'py, u8>) -> CoreResult<Bound<'py, PyArray3<f32>>> {
        let cfg = self.pre.config();
        let shape = frame.shape();
        if shape != [cfg.in_height, cfg.in_width, 3] {
            let allowed = format!("({}, {}, 3) uint8", cfg.in_height, cfg.in_width);
            return Err(CoreError::invalid("frame", format!("shape {shape:?}"), allowed).into());
        }
        let src = bytes(&frame);
        let (shape, pre) = (out_shape(&self.pre), &mut self.pre);
        chw(py, shape, |dst| py.detach(|| pre.process(Frame::Rgb(&src), None, dst)))
    }

    /// Process one indexed frame (H, W) uint8 of palette indices, coloured through `palette`
    /// (ALE's `getScreen` output and a palette learned from `getScreenRGB`).
    fn process_indexed<'py>(
        &mut self,
        py: Python<'py>,
        indices: PyReadonlyArray2<'py, u8>,
        palette: &ScreenPalette,
    ) -> CoreResult<Bound<'py, PyArray3<f32>>> {
        let cfg = self.pre.config();
        if indices.shape() != [cfg.in_height, cfg.in_width] {
            let allowed = format!("({}, {}) uint8", cfg.in_height, cfg.in_width);
            return Err(CoreError::invalid("indices", format!("shape {:?}", indices.shape()), allowed).into());
        }
        let src = bytes(&indices);
        let (shape, pre, pal) = (out_shape(&self.pre), &mut self.pre, &palette.0);
        chw(py, shape, |dst| py.detach(|| pre.process(Frame::Indexed(&src, pal), None, dst)))
    }

    /// Running normaliser state (mean, std, count) before bias correction, or None.
    #[getter]
    fn running_stats(&self) -> Option<(f64, f64, u64)> {
        self.pre.normalizer().running_stats()
    }

    fn reset_stats(&mut self) {
        self.pre.normalizer_mut().reset()
    }
}

/// Palette-index -> RGB table learned from pairs of screens (`getScreen`, `getScreenRGB`).
#[pyclass(module = "saac._core", name = "Palette")]
struct ScreenPalette(Palette);

#[pymethods]
impl ScreenPalette {
    #[new]
    fn new() -> Self {
        ScreenPalette(Palette::default())
    }

    /// Learn from an indexed screen (H, W) and the RGB screen (H, W, 3) of the same frame.
    fn learn(&mut self, indices: PyReadonlyArray2<'_, u8>, rgb: PyReadonlyArray3<'_, u8>) -> CoreResult<()> {
        let (h, w) = (indices.shape()[0], indices.shape()[1]);
        if rgb.shape() != [h, w, 3] {
            return Err(CoreError::invalid("rgb", format!("shape {:?}", rgb.shape()), format!("({h}, {w}, 3)")).into());
        }
        Ok(self.0.learn(&bytes(&indices), &bytes(&rgb))?)
    }

    fn __contains__(&self, index: u8) -> bool {
        self.0.is_known(index)
    }
}

/// Normalises float32 observations already scaled to [0, 1] (channel-first), in place on a copy.
#[pyclass(module = "saac._core", name = "Normalizer")]
struct PyNormalizer {
    norm: Normalizer,
    channels: usize,
}

#[pymethods]
impl PyNormalizer {
    #[new]
    #[pyo3(signature = (mode, channels, mean=None, std=None, alpha=0.9999))]
    fn new(mode: &str, channels: usize, mean: Option<Vec<f32>>, std: Option<Vec<f32>>, alpha: f64) -> CoreResult<Self> {
        if channels == 0 {
            return Err(CoreError::invalid("channels", 0, ">= 1").into());
        }
        Ok(PyNormalizer { norm: Normalizer::from_mode(mode, mean, std, alpha, channels)?, channels })
    }

    fn __call__<'py>(&mut self, py: Python<'py>, obs: PyReadonlyArrayDyn<'py, f32>) -> CoreResult<Bound<'py, PyArrayDyn<f32>>> {
        let shape = obs.shape().to_vec();
        if shape.first() != Some(&self.channels) {
            let allowed = format!("channel-first with {} channels", self.channels);
            return Err(CoreError::invalid("observation", format!("shape {shape:?}"), allowed).into());
        }
        let mut out = obs.as_array().to_owned();
        {
            let dst = out.as_slice_mut().expect("a fresh array is contiguous");
            let (norm, c) = (&mut self.norm, self.channels);
            py.detach(|| norm.apply_unit(dst, c));
        }
        Ok(PyArrayDyn::from_owned_array(py, out))
    }

    #[getter]
    fn running_stats(&self) -> Option<(f64, f64, u64)> {
        self.norm.running_stats()
    }

    fn reset_stats(&mut self) {
        self.norm.reset()
    }
}

/// An ale-py `ALEInterface` as the core's [`Emulator`]: each call forwards to Python, and the
/// screens go through numpy buffers ALE fills, copied into the core's own.
struct Ale {
    act: Py<PyAny>,
    game_over: Py<PyAny>,
    get_screen: Py<PyAny>,
    get_rgb: Py<PyAny>,
    actions: Vec<Py<PyAny>>,
    screen: Py<PyArray2<u8>>,
    rgb: Py<PyArray3<u8>>,
}

/// [`Ale`] while the GIL is held.
struct AleEmu<'a, 'py> {
    py: Python<'py>,
    ale: &'a Ale,
}

impl AleEmu<'_, '_> {
    /// Call `getter(buffer)` and copy the filled buffer into `out`.
    fn fill<D: Dimension>(&self, getter: &Py<PyAny>, buffer: &Bound<'_, numpy::PyArray<u8, D>>, out: &mut [u8]) -> saac_core::error::Result<()> {
        host(getter.bind(self.py).call1((buffer,)))?;
        let filled = buffer.readonly();
        out.copy_from_slice(&bytes(&filled));
        Ok(())
    }
}

impl Emulator for AleEmu<'_, '_> {
    fn act(&mut self, action: usize) -> saac_core::error::Result<f64> {
        let py = self.py;
        host(self.ale.act.bind(py).call1((self.ale.actions[action].bind(py), 1.0f64)).and_then(|r| r.extract::<f64>()))
    }

    fn game_over(&mut self) -> saac_core::error::Result<bool> {
        host(self.ale.game_over.bind(self.py).call0().and_then(|r| r.extract::<bool>()))
    }

    fn screen(&mut self, out: &mut [u8]) -> saac_core::error::Result<()> {
        self.fill(&self.ale.get_screen, self.ale.screen.bind(self.py), out)
    }

    fn screen_rgb(&mut self, out: &mut [u8]) -> saac_core::error::Result<()> {
        self.fill(&self.ale.get_rgb, self.ale.rgb.bind(self.py), out)
    }

    fn detached<T: Send>(&mut self, work: impl FnOnce() -> T + Send) -> T {
        self.py.detach(work)
    }
}

/// (observation, reward, game_over, skip drawn, frames emulated).
type StepResult<'py> = (Bound<'py, PyArray3<f32>>, f64, bool, u32, u32);

/// The stochastic frame-skip loop and the fused preprocessing over an ale-py `ALEInterface`,
/// one native call per agent step.
#[pyclass(module = "saac._core")]
struct AtariCore {
    ale: Ale,
    pipeline: StepPipeline,
}

#[pymethods]
impl AtariCore {
    #[new]
    /// `preprocessor` is copied: its crop, size, colour and normaliser process every frame (its
    /// input shape is the screen's).
    #[pyo3(signature = (ale, actions, frame_skip, max_pool, preprocessor, seed=0))]
    fn new(
        py: Python<'_>,
        ale: Bound<'_, PyAny>,
        actions: Vec<Py<PyAny>>,
        frame_skip: (u32, u32),
        max_pool: bool,
        preprocessor: PyRef<'_, FramePreprocessor>,
        seed: u64,
    ) -> CoreResult<Self> {
        if actions.is_empty() {
            return Err(CoreError::invalid("actions", "empty", "the ROM's action set").into());
        }
        let pre = preprocessor.pre.clone();
        let screen_shape = (pre.config().in_height, pre.config().in_width);
        let pipeline = StepPipeline::new(CoreSampler::new(frame_skip.0, frame_skip.1, seed)?, pre, max_pool)?;
        let (h, w) = screen_shape;
        let ale = Ale {
            act: ale.getattr("act")?.unbind(),
            game_over: ale.getattr("game_over")?.unbind(),
            get_screen: ale.getattr("getScreen")?.unbind(),
            get_rgb: ale.getattr("getScreenRGB")?.unbind(),
            actions,
            screen: PyArray2::zeros(py, [h, w], false).unbind(),
            rgb: PyArray3::zeros(py, [h, w, 3], false).unbind(),
        };
        Ok(AtariCore { ale, pipeline })
    }

    /// Reseed the frame-skip RNG (from the seed split done at `reset(seed=...)`).
    fn seed(&mut self, seed: u64) {
        self.pipeline.reseed(seed)
    }

    /// Observation of the current screen (after a reset); checks the learned palette against RGB.
    fn observe<'py>(&mut self, py: Python<'py>) -> CoreResult<Bound<'py, PyArray3<f32>>> {
        let (pipeline, mut emu) = (&mut self.pipeline, AleEmu { py, ale: &self.ale });
        chw(py, out_shape(pipeline.preprocessor()), |out| pipeline.observe(&mut emu, out))
    }

    /// One agent step: returns (observation, reward, game_over, skip, frames emulated).
    fn step<'py>(&mut self, py: Python<'py>, action: usize) -> CoreResult<StepResult<'py>> {
        let n = self.ale.actions.len();
        if action >= n {
            return Err(CoreError::invalid("action", action, format!("an integer in [0, {n})")).into());
        }
        let (pipeline, mut emu) = (&mut self.pipeline, AleEmu { py, ale: &self.ale });
        let mut outcome = None;
        let obs = chw(py, out_shape(pipeline.preprocessor()), |out| {
            outcome = Some(pipeline.step(&mut emu, action, out)?);
            Ok(())
        })?;
        let o = outcome.expect("set by the step");
        Ok((obs, o.reward, o.game_over, o.skip, o.frames))
    }

    /// Running normaliser state (mean, std, count) before bias correction, or None.
    #[getter]
    fn running_stats(&self) -> Option<(f64, f64, u64)> {
        self.pipeline.preprocessor().normalizer().running_stats()
    }

    fn reset_stats(&mut self) {
        self.pipeline.preprocessor_mut().normalizer_mut().reset()
    }
}


pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SkipSampler>()?;
    m.add_class::<FramePreprocessor>()?;
    m.add_class::<PyNormalizer>()?;
    m.add_class::<ScreenPalette>()?;
    m.add_class::<AtariCore>()
}
