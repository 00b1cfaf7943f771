//! Native core of saac.
//!
//! Pure Rust, no Python objects: the stochastic frame-skip loop (generic over an
//! [`frameskip::Emulator`]), the indexed screens and their learned palette ([`screens`]), the
//! fused crop / area-resize / normalise kernel behind the paper's 80x80 input (section 5.1),
//! discrete action tables (CarRacing), the stochastic units on `tch`, and a fused optimizer step
//! ([`optim`]).

pub mod actions;
pub mod error;
pub mod frameskip;
pub mod minatar;
pub mod optim;
pub mod preprocess;
pub mod screens;
pub mod units;

#[cfg(test)]
mod fake_emulator;

pub use error::CoreError;
