//! The GPU core, which knows no path: the device and its limits ([`gpu`]), meshes
//! ([`mesh`]), materials and their textures ([`material`], [`texture`]), the method table
//! ([`method`]) and the pipeline variants it derives ([`variant`]), the shader library
//! ([`shader`]), the uniform blocks mirrored into WGSL ([`uniforms`]), bind layouts and the
//! pipeline cache ([`pipeline`], with the compute kernels' formats in [`formats`]), the object
//! buffer's per-draw slots ([`objects`]), a frame's prepared draws and the recording of them
//! ([`draw`]), pass timing ([`timing`]) and the readback ring it shares ([`readback`]),
//! offscreen targets ([`offscreen`]), the exact tracer's height pyramid ([`pyramid`]), what a frame is given and reports ([`scene`],
//! [`report`]), and all of it held together ([`resources`]).
//!
//! Nothing here imports the path folders (`forward`, `compute`, `views`) or the renderer: paths
//! take what they need from the core.

pub(crate) mod draw;
pub mod formats;
pub mod gpu;
pub mod material;
pub mod mesh;
pub mod method;
pub(crate) mod objects;
pub mod offscreen;
pub mod pipeline;
pub mod pyramid;
pub mod readback;
pub mod report;
pub(crate) mod resources;
pub mod scene;
pub mod shader;
pub mod texture;
pub mod timing;
pub mod uniforms;
pub mod variant;
