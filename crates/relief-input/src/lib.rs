//! Turns device events into named actions through a key map that is data, not code: a TOML
//! file binds keys and mouse buttons to action names, and [`InputState`] reports per frame
//! which actions are held, just pressed or just released, plus cursor, drag and wheel motion.
//! It owns event translation, key names and binding files only; it must never know about
//! materials, shading methods, rendering or the ECS — an action such as `"shading.cycle"` is
//! just a string whose meaning the app decides.

mod event;
mod keymap;
mod names;
mod state;
#[cfg(test)]
mod tests;

pub use event::{InputEvent, MouseButton};
pub use keymap::{KeyMap, KeyMapError};
pub use names::Trigger;
pub use state::InputState;
