//! Text normalisation and the OBJ pre-pass.
//!
//! `tobj` rejects or misreads whole files for reasons that have nothing to do with geometry
//! (a BOM, CR-only line ends, `\` continuations, an empty `usemtl`, a stray non-UTF-8 byte).
//! Every OBJ and MTL text goes through [`lines::logical_lines`] first. The OBJ pre-pass then
//! rewrites the text into a form `tobj` reads faithfully: absolute, validated face indices; no
//! `l`/`p` primitives; no `w` components; and it records, per face, what `tobj` would
//! otherwise hide (which corners had `vt`/`vn`, the smoothing group, the source line).
//!
//! The code is split by concern: [`lines`] decodes text and reads logical lines, [`prepass`]
//! holds the OBJ pre-pass (its general, diagnosing code) and the MTL normalisation, [`face`] parses
//! plain face corners for both, and [`fast`] the one-pass fast path for plain `v`/`vt`/`vn`/`f` lines that the pre-pass tries
//! first.

mod face;
mod fast;
mod lines;
mod prepass;
#[cfg(test)]
mod tests;

pub(crate) use prepass::{FaceInfo, PreObj, PreStats, normalise_mtl, preprocess_obj};
