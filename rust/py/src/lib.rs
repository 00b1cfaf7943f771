//! Thin pyo3 binding over `saac-core`: conversions, GIL release, errors -> Python exceptions.
//! Python (the `saac` package) owns the spaces, argument checks and the Gymnasium API.

use std::borrow::Cow;

use numpy::ndarray::{Array2, Array3, Dimension};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyReadonlyArray, PyReadonlyArray2, PyReadonlyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use saac_core::actions::{ActionTable as CoreTable, CAR_RACING_HIGH, CAR_RACING_LOW, CAR_RACING_NAMES};
use saac_core::frameskip::{Emulator, SkipSampler as CoreSampler};
use saac_core::preprocess::{Color, Crop, Frame, Normalizer, Palette, PreprocessConfig, Preprocessor};
use saac_core::screens::StepPipeline;
use saac_core::units::{Activation, HierarchicalPriorWeights, NoiseMode};
use saac_core::CoreError;

/// The one place core errors become Python exceptions, one class per variant:
///
/// | `CoreError`        | Python exception                                   |
/// |--------------------|----------------------------------------------------|
/// | `InvalidArgument`  | `ValueError` ("invalid {param}: ...; allowed: ...") |
/// | `Shape`            | `ValueError`                                       |
/// | `UnknownColour`    | `ValueError` (an index frame the palette has not learned) |
/// | `Torch`            | `RuntimeError` (libtorch's message)                |
/// | `Host`             | the Python exception it carries, unchanged (`RuntimeError` otherwise) |
///
/// Python errors met inside the binding (a failed ALE call, a wrong argument type) travel as
/// `Host`, so every binding function returns `Result<_, PyCoreError>` and uses `?` throughout.
/// A Rust panic is not an error value: pyo3 raises it as `pyo3_runtime.PanicException`.
struct PyCoreError(CoreError);

type CoreResult<T> = Result<T, PyCoreError>;

impl From<CoreError> for PyCoreError {
    fn from(e: CoreError) -> Self {
        PyCoreError(e)
    }
}

impl From<PyErr> for PyCoreError {
    fn from(e: PyErr) -> Self {
        PyCoreError(CoreError::Host(Box::new(e)))
    }
}

impl From<tch::TchError> for PyCoreError {
    fn from(e: tch::TchError) -> Self {
        PyCoreError(CoreError::Torch(e))
    }
}

impl From<PyCoreError> for PyErr {
    fn from(PyCoreError(e): PyCoreError) -> PyErr {
        match e {
            CoreError::InvalidArgument { .. } | CoreError::Shape { .. } | CoreError::UnknownColour => PyValueError::new_err(e.to_string()),
            CoreError::Torch(_) => PyRuntimeError::new_err(e.to_string()),
            CoreError::Host(inner) => match inner.downcast::<PyErr>() {
                Ok(py_err) => *py_err,
                Err(other) => PyRuntimeError::new_err(other.to_string()),
            },
        }
    }
}

/// A Python error as the core's `Host` error (inside [`Emulator`] calls, which return core results).
fn host<T>(r: PyResult<T>) -> saac_core::error::Result<T> {
    r.map_err(|e| CoreError::Host(Box::new(e)))
}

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

/// Discrete index -> continuous action table.
#[pyclass(module = "saac._core")]
struct ActionTable(CoreTable);

#[pymethods]
impl ActionTable {
    #[new]
    fn new(values: PyReadonlyArray2<'_, f32>, low: Vec<f32>, high: Vec<f32>) -> CoreResult<Self> {
        let dim = values.shape()[1];
        let v: Vec<f32> = values.as_array().iter().copied().collect();
        Ok(ActionTable(CoreTable::new(v, dim, &low, &high)?))
    }

    /// The default CarRacing table: rows [steer, gas, brake].
    #[staticmethod]
    fn car_racing() -> Self {
        ActionTable(CoreTable::car_racing())
    }

    #[staticmethod]
    fn car_racing_names() -> Vec<&'static str> {
        CAR_RACING_NAMES.to_vec()
    }

    #[staticmethod]
    fn car_racing_bounds() -> (Vec<f32>, Vec<f32>) {
        (CAR_RACING_LOW.to_vec(), CAR_RACING_HIGH.to_vec())
    }

    fn __len__(&self) -> usize {
        self.0.len()
    }

    fn __getitem__<'py>(&self, py: Python<'py>, index: isize) -> CoreResult<Bound<'py, PyArray1<f32>>> {
        if index < 0 {
            return Err(CoreError::invalid("action", index, format!("an integer in [0, {})", self.0.len())).into());
        }
        Ok(PyArray1::from_slice(py, self.0.get(index as usize)?))
    }

    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let rows = Array2::from_shape_vec((self.0.len(), self.0.dim()), self.0.values().to_vec()).expect("len * dim values");
        PyArray2::from_owned_array(py, rows)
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

fn unpack(o: &Bound<'_, PyAny>, name: &str) -> CoreResult<tch::Tensor> {
    // SAFETY: a live PyObject pointer; pyobject_unpack checks that it is a torch.Tensor.
    let t = unsafe { tch::Tensor::pyobject_unpack(o.as_ptr() as *mut tch::python::CPyObject) }?;
    t.ok_or_else(|| PyTypeError::new_err(format!("invalid {name}: expected a torch.Tensor, got {}", o.get_type())).into())
}

fn unpack_opt(o: &Option<Bound<'_, PyAny>>, name: &str) -> CoreResult<Option<tch::Tensor>> {
    match o {
        Some(t) if !t.is_none() => Ok(Some(unpack(t, name)?)),
        _ => Ok(None),
    }
}

fn wrap<'py>(py: Python<'py>, t: &tch::Tensor) -> CoreResult<Bound<'py, PyAny>> {
    let ptr = t.pyobject_wrap()?;
    // SAFETY: pyobject_wrap returns a new reference.
    Ok(unsafe { Bound::from_owned_ptr(py, ptr as *mut pyo3::ffi::PyObject) })
}

/// The stochastic channel of an SA unit, z = mu + sigma * eps, computed by libtorch through `tch`
/// on the caller's tensor (no copy; autograd flows back into `mu`). `eps` replays given noise.
#[pyfunction]
#[pyo3(signature = (mu, sigma, eps=None))]
fn gaussian_activation<'py>(py: Python<'py>, mu: Bound<'py, PyAny>, sigma: f64, eps: Option<Bound<'py, PyAny>>) -> CoreResult<Bound<'py, PyAny>> {
    let z = saac_core::units::gaussian_activation(&unpack(&mu, "mu")?, sigma, unpack_opt(&eps, "eps")?.as_ref())?;
    wrap(py, &z)
}

/// SA layer: returns (act(cat[x, z]), eps); `w`, `b` stack the x and mu layers, the last
/// `z_features` outputs being mu.
#[pyfunction]
#[pyo3(signature = (h, w, b, z_features, sigma, mode, activation="leaky_relu", eps=None, n_samples=None))]
#[allow(clippy::too_many_arguments)]
fn stochastic_activation<'py>(
    py: Python<'py>,
    h: Bound<'py, PyAny>,
    w: Bound<'py, PyAny>,
    b: Bound<'py, PyAny>,
    z_features: i64,
    sigma: f64,
    mode: &str,
    activation: &str,
    eps: Option<Bound<'py, PyAny>>,
    n_samples: Option<i64>,
) -> CoreResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let o = saac_core::units::stochastic_activation(
        &unpack(&h, "h")?,
        &unpack(&w, "w")?,
        &unpack(&b, "b")?,
        z_features,
        sigma,
        NoiseMode::parse(mode)?,
        Activation::parse(activation)?,
        unpack_opt(&eps, "eps")?.as_ref(),
        n_samples,
    )?;
    Ok((wrap(py, &o.out)?, wrap(py, &o.eps)?))
}

/// (act(cat[x, z]), z, kl per sample, eps) of the HP layer.
type HpResult<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>);

/// The order of the HP layer's `weights` sequence.
const HP_WEIGHTS: [&str; 8] = ["x_w", "x_b", "mu_w", "mu_b", "logvar_w", "logvar_b", "prior_w", "prior_b"];

/// HPA3C layer: returns (act(cat[x, z]), z, kl per sample, eps). `weights` is the sequence
/// (x_w, x_b, mu_w, mu_b, logvar_w, logvar_b, prior_w, prior_b).
#[pyfunction]
#[pyo3(signature = (h, weights, z_prev, prior_logvar, logvar_range, crelu_prior=false, activation="leaky_relu", eps=None))]
#[allow(clippy::too_many_arguments)]
fn hierarchical_prior<'py>(
    py: Python<'py>,
    h: Bound<'py, PyAny>,
    weights: Vec<Bound<'py, PyAny>>,
    z_prev: Bound<'py, PyAny>,
    prior_logvar: f64,
    logvar_range: (f64, f64),
    crelu_prior: bool,
    activation: &str,
    eps: Option<Bound<'py, PyAny>>,
) -> CoreResult<HpResult<'py>> {
    let [x_w, x_b, mu_w, mu_b, logvar_w, logvar_b, prior_w, prior_b] = <[Bound<'py, PyAny>; 8]>::try_from(weights)
        .map_err(|w| CoreError::invalid("weights", format!("{} tensors", w.len()), format!("8 tensors ({})", HP_WEIGHTS.join(", "))))?;
    let weights = HierarchicalPriorWeights {
        x_w: unpack(&x_w, HP_WEIGHTS[0])?,
        x_b: unpack(&x_b, HP_WEIGHTS[1])?,
        mu_w: unpack(&mu_w, HP_WEIGHTS[2])?,
        mu_b: unpack(&mu_b, HP_WEIGHTS[3])?,
        logvar_w: unpack(&logvar_w, HP_WEIGHTS[4])?,
        logvar_b: unpack(&logvar_b, HP_WEIGHTS[5])?,
        prior_w: unpack(&prior_w, HP_WEIGHTS[6])?,
        prior_b: unpack(&prior_b, HP_WEIGHTS[7])?,
    };
    let o = saac_core::units::hierarchical_prior(
        &unpack(&h, "h")?,
        &weights,
        &unpack(&z_prev, "z_prev")?,
        prior_logvar,
        logvar_range,
        crelu_prior,
        Activation::parse(activation)?,
        unpack_opt(&eps, "eps")?.as_ref(),
    )?;
    Ok((wrap(py, &o.out)?, wrap(py, &o.z)?, wrap(py, &o.kl)?, wrap(py, &o.eps)?))
}

/// NoisyNet linear layer with the given noise.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn noisy_linear<'py>(
    py: Python<'py>,
    x: Bound<'py, PyAny>,
    mu_w: Bound<'py, PyAny>,
    sigma_w: Bound<'py, PyAny>,
    mu_b: Bound<'py, PyAny>,
    sigma_b: Bound<'py, PyAny>,
    eps_w: Bound<'py, PyAny>,
    eps_b: Bound<'py, PyAny>,
) -> CoreResult<Bound<'py, PyAny>> {
    let y = saac_core::units::noisy_linear(
        &unpack(&x, "x")?,
        &unpack(&mu_w, "mu_w")?,
        &unpack(&sigma_w, "sigma_w")?,
        &unpack(&mu_b, "mu_b")?,
        &unpack(&sigma_b, "sigma_b")?,
        &unpack(&eps_w, "eps_w")?,
        &unpack(&eps_b, "eps_b")?,
    )?;
    wrap(py, &y)
}

/// Fresh NoisyNet noise (eps_w, eps_b) for an (out, in) layer, dtype/device of `like`.
#[pyfunction]
fn noisy_noise<'py>(py: Python<'py>, out_features: i64, in_features: i64, factorised: bool, like: Bound<'py, PyAny>) -> CoreResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    if out_features < 1 || in_features < 1 {
        return Err(CoreError::invalid("features", format!("({out_features}, {in_features})"), "positive sizes").into());
    }
    let (w, b) = saac_core::units::noisy_noise(out_features, in_features, factorised, &unpack(&like, "like")?)?;
    Ok((wrap(py, &w)?, wrap(py, &b)?))
}

/// Bernoulli dropout unit: returns (x * m / (1 - p), m).
#[pyfunction]
#[pyo3(signature = (x, p, mask=None))]
fn bernoulli_dropout<'py>(py: Python<'py>, x: Bound<'py, PyAny>, p: f64, mask: Option<Bound<'py, PyAny>>) -> CoreResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (y, m) = saac_core::units::bernoulli_dropout(&unpack(&x, "x")?, p, unpack_opt(&mask, "mask")?.as_ref())?;
    Ok((wrap(py, &y)?, wrap(py, &m)?))
}

/// CReLU, cat[relu(x), relu(-x)] on the last dimension.
#[pyfunction]
fn crelu<'py>(py: Python<'py>, x: Bound<'py, PyAny>) -> CoreResult<Bound<'py, PyAny>> {
    wrap(py, &saac_core::units::crelu(&unpack(&x, "x")?)?)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<SkipSampler>()?;
    m.add_class::<FramePreprocessor>()?;
    m.add_class::<PyNormalizer>()?;
    m.add_class::<ActionTable>()?;
    m.add_class::<ScreenPalette>()?;
    m.add_class::<AtariCore>()?;
    m.add_function(wrap_pyfunction!(gaussian_activation, m)?)?;
    m.add_function(wrap_pyfunction!(stochastic_activation, m)?)?;
    m.add_function(wrap_pyfunction!(hierarchical_prior, m)?)?;
    m.add_function(wrap_pyfunction!(noisy_linear, m)?)?;
    m.add_function(wrap_pyfunction!(noisy_noise, m)?)?;
    m.add_function(wrap_pyfunction!(bernoulli_dropout, m)?)?;
    m.add_function(wrap_pyfunction!(crelu, m)?)?;
    Ok(())
}
