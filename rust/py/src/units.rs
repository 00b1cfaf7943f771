//! The stochastic units on the caller's torch tensors (no copy; autograd flows through).

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use saac_core::units::{Activation, HierarchicalPriorWeights, NoiseMode};

use saac_core::CoreError;

use crate::errors::CoreResult;

pub(crate) fn unpack(o: &Bound<'_, PyAny>, name: &str) -> CoreResult<tch::Tensor> {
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

/// New NoisyNet noise written into a layer's noise tensors eps_w (out, in) and eps_b (out,).
#[pyfunction]
fn noisy_noise_(eps_w: Bound<'_, PyAny>, eps_b: Bound<'_, PyAny>, factorised: bool) -> CoreResult<()> {
    let (mut w, mut b) = (unpack(&eps_w, "eps_w")?, unpack(&eps_b, "eps_b")?);
    saac_core::units::noisy_noise_(&mut w, &mut b, factorised)?;
    Ok(())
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


pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(gaussian_activation, m)?)?;
    m.add_function(wrap_pyfunction!(stochastic_activation, m)?)?;
    m.add_function(wrap_pyfunction!(hierarchical_prior, m)?)?;
    m.add_function(wrap_pyfunction!(noisy_linear, m)?)?;
    m.add_function(wrap_pyfunction!(noisy_noise, m)?)?;
    m.add_function(wrap_pyfunction!(noisy_noise_, m)?)?;
    m.add_function(wrap_pyfunction!(bernoulli_dropout, m)?)?;
    m.add_function(wrap_pyfunction!(crelu, m)?)
}
