//! The fused optimizer step on the caller's torch tensors (in place, no copy).

use pyo3::prelude::*;
use saac_core::optim::RmsPropSettings;

use crate::errors::CoreResult;
use crate::units::unpack;

fn tensors(list: &[Bound<'_, PyAny>], name: &str) -> CoreResult<Vec<tch::Tensor>> {
    list.iter().map(|o| unpack(o, name)).collect()
}

/// One RMSprop step over a parameter group, in place, as torch's `RMSprop.step` computes it:
/// one pass over each parameter's memory. `grad_avgs` is empty unless `centered`,
/// `momentum_buffers` unless `momentum > 0`. Holds the GIL: nothing else touches the tensors.
#[pyfunction]
#[pyo3(signature = (params, grads, square_avgs, grad_avgs, momentum_buffers, *, lr, alpha, eps, weight_decay, momentum, centered, maximize))]
#[allow(clippy::too_many_arguments)]
fn rmsprop_step(
    params: Vec<Bound<'_, PyAny>>,
    grads: Vec<Bound<'_, PyAny>>,
    square_avgs: Vec<Bound<'_, PyAny>>,
    grad_avgs: Vec<Bound<'_, PyAny>>,
    momentum_buffers: Vec<Bound<'_, PyAny>>,
    lr: f64,
    alpha: f64,
    eps: f64,
    weight_decay: f64,
    momentum: f64,
    centered: bool,
    maximize: bool,
) -> CoreResult<()> {
    let settings = RmsPropSettings { lr, alpha, eps, weight_decay, momentum, centered, maximize };
    saac_core::optim::rmsprop_step(
        &tensors(&params, "params")?,
        &tensors(&grads, "grads")?,
        &tensors(&square_avgs, "square_avgs")?,
        &tensors(&grad_avgs, "grad_avgs")?,
        &tensors(&momentum_buffers, "momentum_buffers")?,
        &settings,
    )?;
    Ok(())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rmsprop_step, m)?)
}
