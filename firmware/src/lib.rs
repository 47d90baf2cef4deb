#![cfg_attr(not(feature = "std"), no_std)]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// `!(x > 0)` is deliberate throughout: unlike `x <= 0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Numeric kernels index several arrays with one loop variable; iterator chains
// over four arrays would hide the formulas.
#![allow(clippy::needless_range_loop)]
#![cfg_attr(test, allow(clippy::indexing_slicing, clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod control;
pub mod dynamics;
pub mod energy;
pub mod link;
pub mod model;
pub mod reduced;
pub mod scalar;
pub mod spatial;
pub mod stability;
