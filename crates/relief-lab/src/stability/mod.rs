//! Numerical stability of the shading functions: the harness's inputs and bounds ([`cases`]),
//! the independent f64 reference they are compared with ([`reference`], with the exact tracer's grid walk in `exact`), the checks
//! ([`check`]) and the runs over maps and methods ([`run`]).

pub mod cases;
pub mod check;
pub(crate) mod exact;
pub mod filter;
pub mod harness;
pub mod reference;
pub mod run;
