//! Device events, reduced to what key maps and input state care about.

use winit::event::{ElementState, MouseScrollDelta, WindowEvent};
use winit::keyboard::{KeyCode, PhysicalKey};

/// Pixels of a touchpad's smooth scroll that count as one wheel line; roughly what desktop
/// toolkits scroll per notch, so wheel and touchpad zoom at a similar rate.
const PIXELS_PER_LINE: f64 = 40.0;

/// A mouse button, independent of winit so key maps and tests can name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MouseButton {
    /// Primary button.
    Left,
    /// Secondary button.
    Right,
    /// Wheel button.
    Middle,
    /// "Back" side button.
    Back,
    /// "Forward" side button.
    Forward,
    /// Any other button, by platform index.
    Other(u16),
}

impl From<winit::event::MouseButton> for MouseButton {
    fn from(button: winit::event::MouseButton) -> Self {
        match button {
            winit::event::MouseButton::Left => Self::Left,
            winit::event::MouseButton::Right => Self::Right,
            winit::event::MouseButton::Middle => Self::Middle,
            winit::event::MouseButton::Back => Self::Back,
            winit::event::MouseButton::Forward => Self::Forward,
            winit::event::MouseButton::Other(index) => Self::Other(index),
        }
    }
}

/// One input event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputEvent {
    /// A key, by physical position (so bindings survive keyboard layouts).
    Key {
        /// Which key.
        key: KeyCode,
        /// `true` on press, `false` on release.
        pressed: bool,
    },
    /// A mouse button.
    MouseButton {
        /// Which button.
        button: MouseButton,
        /// `true` on press, `false` on release.
        pressed: bool,
    },
    /// The cursor's new position in physical pixels from the window's top-left corner.
    CursorMoved {
        /// Horizontal position.
        x: f64,
        /// Vertical position.
        y: f64,
    },
    /// Vertical scrolling in lines; positive scrolls up (away from the user).
    Wheel {
        /// Lines scrolled.
        lines: f32,
    },
    /// The window lost focus: releases arrive elsewhere, so everything held is let go.
    FocusLost,
}

impl InputEvent {
    /// Translates a winit window event; `None` for events input state does not track
    /// (including key repeats, which change no state, and keys winit cannot identify).
    pub fn from_window_event(event: &WindowEvent) -> Option<Self> {
        match event {
            WindowEvent::KeyboardInput { event, .. } => {
                if event.repeat {
                    return None;
                }
                let PhysicalKey::Code(key) = event.physical_key else {
                    return None;
                };
                Some(Self::Key {
                    key,
                    pressed: event.state == ElementState::Pressed,
                })
            }
            WindowEvent::MouseInput { state, button, .. } => Some(Self::MouseButton {
                button: (*button).into(),
                pressed: *state == ElementState::Pressed,
            }),
            WindowEvent::CursorMoved { position, .. } => Some(Self::CursorMoved {
                x: position.x,
                y: position.y,
            }),
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => *y,
                    #[allow(
                        clippy::cast_possible_truncation,
                        reason = "wheel deltas are far inside f32 range"
                    )]
                    MouseScrollDelta::PixelDelta(position) => (position.y / PIXELS_PER_LINE) as f32,
                };
                Some(Self::Wheel { lines })
            }
            WindowEvent::Focused(false) => Some(Self::FocusLost),
            _ => None,
        }
    }
}
