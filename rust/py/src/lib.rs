//! Thin pyo3 binding over `saac-core`: conversions, GIL release, errors -> Python exceptions.
//! Python (the `saac` package) owns the spaces, argument checks and the Gymnasium API.

use numpy::{PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use saac_core::actions::{ActionTable as CoreTable, CAR_RACING_HIGH, CAR_RACING_LOW, CAR_RACING_NAMES};
use saac_core::frameskip::{skip_step, Emulator, SkipSampler as CoreSampler};
use saac_core::preprocess::{Color, Crop, Frame, Normalizer, Palette, PreprocessConfig, Preprocessor};
use saac_core::units::{Activation, NoiseMode};
use saac_core::CoreError;

fn to_py(e: CoreError) -> PyErr {
    match e {
        CoreError::InvalidArgument { .. } | CoreError::Shape { .. } => PyValueError::new_err(e.to_string()),
        CoreError::UnknownColour | CoreError::Torch(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

fn make_normalizer(mode: &str, mean: Option<Vec<f32>>, std: Option<Vec<f32>>, alpha: f64, channels: usize) -> PyResult<Normalizer> {
    match mode {
        "none" => Ok(Normalizer::None),
        "running" => Normalizer::running(alpha).map_err(to_py),
        "fixed" => match (mean, std) {
            (Some(m), Some(s)) => Normalizer::fixed(m, s, channels).map_err(to_py),
            _ => Err(PyValueError::new_err("invalid normalize: 'fixed' needs mean and std; allowed: give both")),
        },
        other => Err(PyValueError::new_err(format!(
            "invalid normalize: {other:?}; allowed: 'fixed', 'running', 'none'"
        ))),
    }
}

fn normalizer_stats(n: &Normalizer) -> Option<(f64, f64, u64)> {
    match n {
        Normalizer::Running { mean, std, count, .. } => Some((*mean, *std, *count)),
        _ => None,
    }
}

/// Draws per-step frame skips k uniformly from [low, high] (inclusive), seeded explicitly.
#[pyclass(module = "saac._core")]
struct SkipSampler(CoreSampler);

#[pymethods]
impl SkipSampler {
    #[new]
    fn new(low: u32, high: u32, seed: u64) -> PyResult<Self> {
        CoreSampler::new(low, high, seed).map(SkipSampler).map_err(to_py)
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
    ) -> PyResult<Self> {
        let color = Color::parse(color).map_err(to_py)?;
        let norm = make_normalizer(normalize, mean, std, alpha, color.channels())?;
        let cfg = PreprocessConfig {
            in_height: in_shape.0,
            in_width: in_shape.1,
            crop: Crop { top: crop.0, bottom: crop.1, left: crop.2, right: crop.3 },
            out_height: size.0,
            out_width: size.1,
            color,
        };
        Ok(FramePreprocessor { pre: Preprocessor::new(cfg, norm).map_err(to_py)? })
    }

    /// Process one RGB frame (H, W, 3) uint8; the GIL is released while pixels are processed.
    fn __call__<'py>(&mut self, py: Python<'py>, frame: PyReadonlyArray3<'py, u8>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let cfg = self.pre.config();
        let shape = frame.shape();
        if shape != [cfg.in_height, cfg.in_width, 3] {
            return Err(PyValueError::new_err(format!(
                "invalid frame: shape {shape:?}; allowed: ({}, {}, 3) uint8",
                cfg.in_height, cfg.in_width
            )));
        }
        let owned;
        let src: &[u8] = match frame.as_slice() {
            Ok(s) => s,
            Err(_) => {
                owned = frame.as_array().iter().copied().collect::<Vec<u8>>();
                &owned
            }
        };
        let (c, h, w) = (cfg.color.channels(), cfg.out_height, cfg.out_width);
        let out = PyArray3::<f32>::zeros(py, [c, h, w], false);
        {
            let mut rw = out.readwrite();
            let dst = rw.as_slice_mut()?;
            let pre = &mut self.pre;
            py.detach(|| pre.process(Frame::Rgb(src), None, dst)).map_err(to_py)?;
        }
        Ok(out)
    }

    /// Process one indexed frame (H, W) uint8 of palette indices, coloured through `palette`
    /// (ALE's `getScreen` output and a palette learned from `getScreenRGB`).
    fn process_indexed<'py>(
        &mut self,
        py: Python<'py>,
        indices: PyReadonlyArray2<'py, u8>,
        palette: &ScreenPalette,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let cfg = self.pre.config();
        if indices.shape() != [cfg.in_height, cfg.in_width] {
            return Err(PyValueError::new_err(format!(
                "invalid indices: shape {:?}; allowed: ({}, {}) uint8",
                indices.shape(),
                cfg.in_height,
                cfg.in_width
            )));
        }
        let src = indices.as_slice()?;
        let (c, h, w) = (cfg.color.channels(), cfg.out_height, cfg.out_width);
        let out = PyArray3::<f32>::zeros(py, [c, h, w], false);
        {
            let mut rw = out.readwrite();
            let dst = rw.as_slice_mut()?;
            let (pre, pal) = (&mut self.pre, &palette.0);
            py.detach(|| pre.process(Frame::Indexed(src, pal), None, dst)).map_err(|e| match e {
                CoreError::UnknownColour => PyValueError::new_err("invalid indices: a colour index the palette has not learned"),
                e => to_py(e),
            })?;
        }
        Ok(out)
    }

    /// Running normaliser state (mean, std, count) before bias correction, or None.
    #[getter]
    fn running_stats(&self) -> Option<(f64, f64, u64)> {
        normalizer_stats(self.pre.normalizer())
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
    fn learn(&mut self, indices: PyReadonlyArray2<'_, u8>, rgb: PyReadonlyArray3<'_, u8>) -> PyResult<()> {
        let (h, w) = (indices.shape()[0], indices.shape()[1]);
        if rgb.shape() != [h, w, 3] {
            return Err(PyValueError::new_err(format!("invalid rgb: shape {:?}; allowed: ({h}, {w}, 3)", rgb.shape())));
        }
        let idx: Vec<u8> = indices.as_array().iter().copied().collect();
        let px: Vec<u8> = rgb.as_array().iter().copied().collect();
        self.0.learn(&idx, &px).map_err(to_py)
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
    fn new(mode: &str, channels: usize, mean: Option<Vec<f32>>, std: Option<Vec<f32>>, alpha: f64) -> PyResult<Self> {
        if channels == 0 {
            return Err(PyValueError::new_err("invalid channels: 0; allowed: >= 1"));
        }
        Ok(PyNormalizer { norm: make_normalizer(mode, mean, std, alpha, channels)?, channels })
    }

    fn __call__<'py>(&mut self, py: Python<'py>, obs: PyReadonlyArrayDyn<'py, f32>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let shape = obs.shape().to_vec();
        if shape.first() != Some(&self.channels) {
            return Err(PyValueError::new_err(format!(
                "invalid observation: shape {shape:?}; allowed: channel-first with {} channels",
                self.channels
            )));
        }
        let out = obs.as_array().to_owned().into_dyn();
        let out = PyArrayDyn::from_owned_array(py, out);
        {
            let mut rw = out.readwrite();
            let dst = rw.as_slice_mut()?;
            let (norm, c) = (&mut self.norm, self.channels);
            py.detach(|| norm.apply_unit(dst, c));
        }
        Ok(out)
    }

    #[getter]
    fn running_stats(&self) -> Option<(f64, f64, u64)> {
        normalizer_stats(&self.norm)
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
    fn new(values: PyReadonlyArray2<'_, f32>, low: Vec<f32>, high: Vec<f32>) -> PyResult<Self> {
        let dim = values.shape()[1];
        let v: Vec<f32> = values.as_array().iter().copied().collect();
        CoreTable::new(v, dim, &low, &high).map(ActionTable).map_err(to_py)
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

    fn __getitem__<'py>(&self, py: Python<'py>, index: isize) -> PyResult<Bound<'py, numpy::PyArray1<f32>>> {
        if index < 0 {
            return Err(PyValueError::new_err(format!("invalid action: {index}; allowed: an integer in [0, {})", self.0.len())));
        }
        let row = self.0.get(index as usize).map_err(to_py)?;
        Ok(numpy::PyArray1::from_slice(py, row))
    }

    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let rows: Vec<Vec<f32>> = self.0.values().chunks(self.0.dim()).map(|r| r.to_vec()).collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }
}

/// The ale-py handles and buffers the frame-skip loop drives.
struct Ale {
    act: Py<PyAny>,
    game_over: Py<PyAny>,
    get_screen: Py<PyAny>,
    get_rgb: Py<PyAny>,
    actions: Vec<Py<PyAny>>,
    screens: [Py<PyArray2<u8>>; 2],
    rgb: Py<PyArray3<u8>>,
    palette: Palette,
    crop_rows: (usize, usize),
}

impl Ale {
    /// Learn the palette from the RGB screen matching the indexed screen in `slot`.
    fn learn_current(&mut self, py: Python<'_>, slot: usize) -> PyResult<()> {
        self.get_rgb.bind(py).call1((self.rgb.bind(py),))?;
        let idx = self.screens[slot].bind(py).readonly();
        let rgb = self.rgb.bind(py).readonly();
        self.palette.learn(idx.as_slice()?, rgb.as_slice()?).map_err(to_py)
    }
}

/// The stochastic frame-skip loop and the fused preprocessing over an ale-py `ALEInterface`,
/// one native call per agent step.
#[pyclass(module = "saac._core")]
struct AtariCore {
    ale: Ale,
    sampler: CoreSampler,
    pre: Preprocessor,
    max_pool: bool,
}

struct AleEmu<'a, 'py> {
    py: Python<'py>,
    ale: &'a mut Ale,
}

impl AtariCore {
    /// Preprocess slot 0 (max-pooled with slot 1 when `pooled`) into a fresh CHW array.
    fn render<'py>(&mut self, py: Python<'py>, pooled: bool) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let cfg = self.pre.config();
        let out = PyArray3::<f32>::zeros(py, [cfg.color.channels(), cfg.out_height, cfg.out_width], false);
        for attempt in 0..2 {
            let result = {
                let s0 = self.ale.screens[0].bind(py).readonly();
                let s1 = self.ale.screens[1].bind(py).readonly();
                let (a, b) = (s0.as_slice()?, s1.as_slice()?);
                let mut rw = out.readwrite();
                let dst = rw.as_slice_mut()?;
                let (pal, pre) = (&self.ale.palette, &mut self.pre);
                py.detach(|| pre.process(Frame::Indexed(a, pal), pooled.then_some(Frame::Indexed(b, pal)), dst))
            };
            match result {
                Ok(()) => return Ok(out),
                // A colour never seen before: the screen is still the current one, learn it, retry.
                Err(CoreError::UnknownColour) if attempt == 0 => self.ale.learn_current(py, 0)?,
                Err(e) => return Err(to_py(e)),
            }
        }
        unreachable!()
    }
}

impl Emulator for AleEmu<'_, '_> {
    type Error = PyErr;

    fn act(&mut self, action: usize) -> PyResult<f64> {
        let py = self.py;
        let a = self.ale.actions[action].bind(py);
        self.ale.act.bind(py).call1((a, 1.0f64))?.extract::<f64>()
    }

    fn game_over(&mut self) -> PyResult<bool> {
        self.ale.game_over.bind(self.py).call0()?.extract::<bool>()
    }

    fn grab(&mut self, slot: usize) -> PyResult<()> {
        let py = self.py;
        self.ale.get_screen.bind(py).call1((self.ale.screens[slot].bind(py),))?;
        if slot == 1 {
            // The pooled frame is gone after the next act: make sure its colours are known now.
            let covered = {
                let s = self.ale.screens[1].bind(py).readonly();
                let w = s.shape()[1];
                let (t, b) = self.ale.crop_rows;
                self.ale.palette.covers(&s.as_slice()?[t * w..b * w])
            };
            if !covered {
                self.ale.learn_current(py, 1)?;
            }
        }
        Ok(())
    }
}

#[pymethods]
impl AtariCore {
    #[new]
    #[pyo3(signature = (ale, actions, frame_skip, max_pool, screen_shape, crop, size, color, normalize, mean=None, std=None, alpha=0.9999, seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        ale: Bound<'_, PyAny>,
        actions: Vec<Py<PyAny>>,
        frame_skip: (u32, u32),
        max_pool: bool,
        screen_shape: (usize, usize),
        crop: (usize, usize, usize, usize),
        size: (usize, usize),
        color: &str,
        normalize: &str,
        mean: Option<Vec<f32>>,
        std: Option<Vec<f32>>,
        alpha: f64,
        seed: u64,
    ) -> PyResult<Self> {
        if actions.is_empty() {
            return Err(PyValueError::new_err("invalid actions: empty; allowed: the ROM's action set"));
        }
        let color = Color::parse(color).map_err(to_py)?;
        let norm = make_normalizer(normalize, mean, std, alpha, color.channels())?;
        let (h, w) = screen_shape;
        let cfg = PreprocessConfig {
            in_height: h,
            in_width: w,
            crop: Crop { top: crop.0, bottom: crop.1, left: crop.2, right: crop.3 },
            out_height: size.0,
            out_width: size.1,
            color,
        };
        let pre = Preprocessor::new(cfg, norm).map_err(to_py)?;
        Ok(AtariCore {
            ale: Ale {
            act: ale.getattr("act")?.unbind(),
            game_over: ale.getattr("game_over")?.unbind(),
            get_screen: ale.getattr("getScreen")?.unbind(),
            get_rgb: ale.getattr("getScreenRGB")?.unbind(),
            actions,
            screens: [PyArray2::zeros(py, [h, w], false).unbind(), PyArray2::zeros(py, [h, w], false).unbind()],
            rgb: PyArray3::zeros(py, [h, w, 3], false).unbind(),
            palette: Palette::default(),
            crop_rows: (crop.0, crop.1),
            },
            sampler: CoreSampler::new(frame_skip.0, frame_skip.1, seed).map_err(to_py)?,
            pre,
            max_pool,
        })
    }

    /// Reseed the frame-skip RNG (from the seed split done at `reset(seed=...)`).
    fn seed(&mut self, seed: u64) {
        self.sampler.reseed(seed)
    }

    /// Observation of the current screen (after a reset); checks the learned palette against RGB.
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        self.ale.get_screen.bind(py).call1((self.ale.screens[0].bind(py),))?;
        self.ale.learn_current(py, 0)?;
        self.render(py, false)
    }

    /// One agent step: returns (observation, reward, game_over, skip, frames emulated).
    fn step<'py>(&mut self, py: Python<'py>, action: usize) -> PyResult<(Bound<'py, PyArray3<f32>>, f64, bool, u32, u32)> {
        if action >= self.ale.actions.len() {
            return Err(PyValueError::new_err(format!(
                "invalid action: {action}; allowed: an integer in [0, {})",
                self.ale.actions.len()
            )));
        }
        let mut emu = AleEmu { py, ale: &mut self.ale };
        let out = skip_step(&mut emu, &mut self.sampler, action, self.max_pool)?;
        let obs = self.render(py, out.pooled)?;
        Ok((obs, out.reward, out.game_over, out.skip, out.frames))
    }

    /// Running normaliser state (mean, std, count) before bias correction, or None.
    #[getter]
    fn running_stats(&self) -> Option<(f64, f64, u64)> {
        normalizer_stats(self.pre.normalizer())
    }

    fn reset_stats(&mut self) {
        self.pre.normalizer_mut().reset()
    }
}

fn unpack(o: &Bound<'_, PyAny>, name: &str) -> PyResult<tch::Tensor> {
    // SAFETY: a live PyObject pointer; pyobject_unpack checks that it is a torch.Tensor.
    unsafe { tch::Tensor::pyobject_unpack(o.as_ptr() as *mut tch::python::CPyObject) }
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .ok_or_else(|| PyTypeError::new_err(format!("invalid {name}: expected a torch.Tensor, got {}", o.get_type())))
}

fn unpack_opt(o: &Option<Bound<'_, PyAny>>, name: &str) -> PyResult<Option<tch::Tensor>> {
    match o {
        Some(t) if !t.is_none() => Ok(Some(unpack(t, name)?)),
        _ => Ok(None),
    }
}

fn wrap<'py>(py: Python<'py>, t: &tch::Tensor) -> PyResult<Bound<'py, PyAny>> {
    let ptr = t.pyobject_wrap().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    // SAFETY: pyobject_wrap returns a new reference.
    Ok(unsafe { Bound::from_owned_ptr(py, ptr as *mut pyo3::ffi::PyObject) })
}

/// The stochastic channel of an SA unit, z = mu + sigma * eps, computed by libtorch through `tch`
/// on the caller's tensor (no copy; autograd flows back into `mu`). `eps` replays given noise.
#[pyfunction]
#[pyo3(signature = (mu, sigma, eps=None))]
fn gaussian_activation<'py>(py: Python<'py>, mu: Bound<'py, PyAny>, sigma: f64, eps: Option<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
    let z = saac_core::units::gaussian_activation(&unpack(&mu, "mu")?, sigma, unpack_opt(&eps, "eps")?.as_ref()).map_err(to_py)?;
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
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let mode = NoiseMode::parse(mode).map_err(to_py)?;
    let act = Activation::parse(activation).map_err(to_py)?;
    let o = saac_core::units::stochastic_activation(
        &unpack(&h, "h")?,
        &unpack(&w, "w")?,
        &unpack(&b, "b")?,
        z_features,
        sigma,
        mode,
        act,
        unpack_opt(&eps, "eps")?.as_ref(),
        n_samples,
    )
    .map_err(to_py)?;
    Ok((wrap(py, &o.out)?, wrap(py, &o.eps)?))
}

/// HPA3C layer: returns (act(cat[x, z]), z, kl per sample, eps).
#[pyfunction]
#[pyo3(signature = (h, w_x, b_x, w_mu, b_mu, w_lv, b_lv, z_prev, w_p, b_p, prior_logvar, logvar_range, crelu_prior=false, activation="leaky_relu", eps=None))]
#[allow(clippy::too_many_arguments)]
fn hierarchical_prior<'py>(
    py: Python<'py>,
    h: Bound<'py, PyAny>,
    w_x: Bound<'py, PyAny>,
    b_x: Bound<'py, PyAny>,
    w_mu: Bound<'py, PyAny>,
    b_mu: Bound<'py, PyAny>,
    w_lv: Bound<'py, PyAny>,
    b_lv: Bound<'py, PyAny>,
    z_prev: Bound<'py, PyAny>,
    w_p: Bound<'py, PyAny>,
    b_p: Bound<'py, PyAny>,
    prior_logvar: f64,
    logvar_range: (f64, f64),
    crelu_prior: bool,
    activation: &str,
    eps: Option<Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let act = Activation::parse(activation).map_err(to_py)?;
    let o = saac_core::units::hierarchical_prior(
        &unpack(&h, "h")?,
        &unpack(&w_x, "w_x")?,
        &unpack(&b_x, "b_x")?,
        &unpack(&w_mu, "w_mu")?,
        &unpack(&b_mu, "b_mu")?,
        &unpack(&w_lv, "w_lv")?,
        &unpack(&b_lv, "b_lv")?,
        &unpack(&z_prev, "z_prev")?,
        &unpack(&w_p, "w_p")?,
        &unpack(&b_p, "b_p")?,
        prior_logvar,
        logvar_range,
        crelu_prior,
        act,
        unpack_opt(&eps, "eps")?.as_ref(),
    )
    .map_err(to_py)?;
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
) -> PyResult<Bound<'py, PyAny>> {
    let y = saac_core::units::noisy_linear(
        &unpack(&x, "x")?,
        &unpack(&mu_w, "mu_w")?,
        &unpack(&sigma_w, "sigma_w")?,
        &unpack(&mu_b, "mu_b")?,
        &unpack(&sigma_b, "sigma_b")?,
        &unpack(&eps_w, "eps_w")?,
        &unpack(&eps_b, "eps_b")?,
    )
    .map_err(to_py)?;
    wrap(py, &y)
}

/// Fresh NoisyNet noise (eps_w, eps_b) for an (out, in) layer, dtype/device of `like`.
#[pyfunction]
fn noisy_noise<'py>(py: Python<'py>, out_features: i64, in_features: i64, factorised: bool, like: Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    if out_features < 1 || in_features < 1 {
        return Err(PyValueError::new_err(format!(
            "invalid features: ({out_features}, {in_features}); allowed: positive sizes"
        )));
    }
    let (w, b) = saac_core::units::noisy_noise(out_features, in_features, factorised, &unpack(&like, "like")?).map_err(to_py)?;
    Ok((wrap(py, &w)?, wrap(py, &b)?))
}

/// Bernoulli dropout unit: returns (x * m / (1 - p), m).
#[pyfunction]
#[pyo3(signature = (x, p, mask=None))]
fn bernoulli_dropout<'py>(py: Python<'py>, x: Bound<'py, PyAny>, p: f64, mask: Option<Bound<'py, PyAny>>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (y, m) = saac_core::units::bernoulli_dropout(&unpack(&x, "x")?, p, unpack_opt(&mask, "mask")?.as_ref()).map_err(to_py)?;
    Ok((wrap(py, &y)?, wrap(py, &m)?))
}

/// CReLU, cat[relu(x), relu(-x)] on the last dimension.
#[pyfunction]
fn crelu<'py>(py: Python<'py>, x: Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    wrap(py, &saac_core::units::crelu(&unpack(&x, "x")?).map_err(to_py)?)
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
