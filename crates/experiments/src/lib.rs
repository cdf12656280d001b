//! rubble-experiments: the paper's DEM experiments built on `rubble-dem` through its Rust API.
//!
//! * [`bridge`]: the granular-bridge experiments of Sánchez & Scheeres (2014) §4.1–4.3 — scene
//!   construction ([`bridge::BridgeSystem`]), contact parameters the paper omits
//!   ([`bridge::ContactParams`]), settling ([`bridge::settle`]), the stepped pull
//!   ([`bridge::pull`]) and pure analysis functions ([`bridge::analysis`]).

// `!(x > 0.0)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bridge;
pub mod error;

pub use error::{ExperimentError, Result};
