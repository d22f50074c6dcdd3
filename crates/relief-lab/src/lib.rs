//! The lab: everything relief measures, as a library.
//!
//! It owns the numerical stability harness's checks and its independent f64 reference
//! ([`stability`]: the GPU harness and its f64 reference together), the probe of one face
//! with its CPU ray caster ([`probe`]), the accuracy and cost sweep with its report and plots
//! ([`bench`]), the check of the relaxed cones against the exact tracer ([`cone_check`]), the texel-fetch calibration ([`calibrate`]) and the raster floor
//! ([`raster_floor`]). Every per-method figure it needs (loop bounds, offset bounds, fetches)
//! comes from the method's row, `relief_render::method::spec`.
//!
//! It returns values and typed errors and never prints: progress goes to a caller's sink, files
//! are written by the caller. It must never know about command-line parsing (clap), windows, the
//! ECS world or the app: the `relief` command line parses flags and calls it.

pub mod bench;
pub mod calibrate;
pub mod cone_check;
pub mod probe;
pub mod raster_floor;
pub mod stability;
