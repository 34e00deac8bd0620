//! # ergoscan-core
//!
//! The library behind `ergoscan`: plain data in, plain data out, errors as typed values.
//!
//! - [`detector`]: the point-by-point Bayesian anomaly detector (SPEC section 1).
//! - [`math`]: `ln`, `exp`, `hypot`, `sin`, ... and normal samples, the same bits on every target.
//! - [`io`]: readers and writers of the files users have (meshes, point clouds, manifests).
//!   Parsers work on bytes, so the crate needs no filesystem and builds for WASM.
//! - [`sequencer`]: region graphs, the four Markov chain designs, SLEM, sequences (SPEC section 2).
//! - [`sim`]: inspection scenarios, policies, studies and recorded episodes (SPEC section 3).
//! - `render` (feature `render`): the wgpu renderer, offscreen and on screen.
//!
//! Conventions (see `../shared/SPEC.md`): Markov matrices are column-stochastic, `P[(i, j)]` is the
//! probability of moving from region `j` to region `i`, and a distribution evolves as `x' = P x`.

pub mod detector;
pub mod io;
pub mod math;
pub mod sequencer;
pub mod sim;

#[cfg(feature = "render")]
pub mod render;
