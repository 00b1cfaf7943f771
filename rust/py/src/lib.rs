//! Thin pyo3 binding over `saac-core`: conversions, GIL release, errors -> Python exceptions.
//! Python (the `saac` package) owns the spaces, argument checks and the Gymnasium API.
//!
//! One file per domain it binds: [`errors`] (the one mapping onto exceptions), [`atari`] (the
//! frame-skip loop over ale-py and the preprocessing kernels), [`actions`] (action tables),
//! [`minatar`] (the MinAtar games and their vector), [`units`] (the stochastic units on torch
//! tensors), [`optim`] (the fused optimizer step).

mod actions;
mod atari;
mod errors;
mod minatar;
mod optim;
mod units;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    atari::register(m)?;
    actions::register(m)?;
    minatar::register(m)?;
    optim::register(m)?;
    units::register(m)
}
