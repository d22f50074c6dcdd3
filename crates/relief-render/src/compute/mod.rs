//! The compute shading path: a raster pass keeps the visibility buffer (or a G-buffer), a
//! compute pass shades every draw it takes per pixel over the tiles its batch covers, and a copy
//! or blit brings the result into the frame. [`path`] says what the path is and declares its
//! passes; [`passes`] records them; [`frame`] holds its state between frames and sets up each
//! frame's bindings; [`raster`] is the compute raster that can write the visibility buffer
//! instead of the raster pass; [`tiles`] plans the tile lists; [`choice`] is the forward-or-compute
//! decision `--path auto` measures. It takes what it needs from `crate::core` and must never
//! know the forward path's passes or the compare views.

pub mod choice;
pub(crate) mod frame;
pub(crate) mod passes;
pub mod path;
pub mod raster;
pub mod tiles;
