//! Native core of saac.
//!
//! Pure Rust, no Python objects: the stochastic frame-skip loop (generic over an [`frameskip::Emulator`]),
//! the fused crop / area-resize / normalise kernel behind the paper's 80x80 input (section 5.1),
//! discrete action tables (CarRacing), and the stochastic units on `tch`.

pub mod actions;
pub mod error;
pub mod frameskip;
pub mod preprocess;
pub mod units;

pub use error::CoreError;
