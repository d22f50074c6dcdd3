//! Per-frame action state built from a stream of input events.

use std::collections::{HashMap, HashSet};

use crate::event::InputEvent;
use crate::keymap::KeyMap;
use crate::names::Trigger;

#[derive(Debug, Default, Clone, Copy)]
struct Drag {
    /// Cursor movement while held, this frame.
    frame: (f64, f64),
    /// Path length since the latest press; survives the release so the app can tell a click
    /// from a drag when it sees `just_released`.
    distance: f64,
}

/// Which actions are held, which changed this frame, and how the pointer moved.
///
/// Feed it events with [`InputState::handle`], read it during the frame, then call
/// [`InputState::end_frame`].
#[derive(Debug, Clone)]
pub struct InputState {
    map: KeyMap,
    held: HashSet<Trigger>,
    just_pressed: HashSet<String>,
    just_released: HashSet<String>,
    cursor: Option<(f64, f64)>,
    cursor_delta: (f64, f64),
    wheel: f32,
    drags: HashMap<String, Drag>,
}

impl InputState {
    /// State with nothing held, reading actions through `map`.
    pub fn new(map: KeyMap) -> Self {
        Self {
            map,
            held: HashSet::new(),
            just_pressed: HashSet::new(),
            just_released: HashSet::new(),
            cursor: None,
            cursor_delta: (0.0, 0.0),
            wheel: 0.0,
            drags: HashMap::new(),
        }
    }

    /// The pointer's last position in window pixels, once it has moved over the window.
    pub fn cursor(&self) -> Option<(f64, f64)> {
        self.cursor
    }

    /// The key map in use.
    pub fn key_map(&self) -> &KeyMap {
        &self.map
    }

    /// Applies one event.
    pub fn handle(&mut self, event: &InputEvent) {
        match *event {
            InputEvent::Key { key, pressed } => self.set_trigger(Trigger::Key(key), pressed),
            InputEvent::MouseButton { button, pressed } => {
                self.set_trigger(Trigger::Mouse(button), pressed);
            }
            InputEvent::CursorMoved { x, y } => {
                // The first position after start-up or focus loss has no meaningful
                // predecessor; treating it as movement would make the camera jump.
                if let Some((old_x, old_y)) = self.cursor.replace((x, y)) {
                    let delta = (x - old_x, y - old_y);
                    self.cursor_delta.0 += delta.0;
                    self.cursor_delta.1 += delta.1;
                    let held: Vec<String> = self
                        .map
                        .actions()
                        .filter(|action| self.pressed(action))
                        .map(str::to_owned)
                        .collect();
                    for action in held {
                        let drag = self.drags.entry(action).or_default();
                        drag.frame.0 += delta.0;
                        drag.frame.1 += delta.1;
                        drag.distance += delta.0.hypot(delta.1);
                    }
                }
            }
            InputEvent::Wheel { lines } => self.wheel += lines,
            InputEvent::FocusLost => {
                let held: Vec<Trigger> = self.held.iter().copied().collect();
                for trigger in held {
                    self.set_trigger(trigger, false);
                }
                self.cursor = None;
            }
        }
    }

    /// Whether any trigger of `action` is held.
    pub fn pressed(&self, action: &str) -> bool {
        self.map
            .triggers_for(action)
            .iter()
            .any(|trigger| self.held.contains(trigger))
    }

    /// Whether `action` went from released to pressed this frame.
    pub fn just_pressed(&self, action: &str) -> bool {
        self.just_pressed.contains(action)
    }

    /// Whether `action` went from pressed to released this frame (a press and release within
    /// one frame report both).
    pub fn just_released(&self, action: &str) -> bool {
        self.just_released.contains(action)
    }

    /// Cursor movement this frame, in physical pixels.
    pub fn cursor_delta(&self) -> (f64, f64) {
        self.cursor_delta
    }

    /// Cursor movement this frame while `action` was held, e.g. orbiting on a left drag.
    pub fn drag_delta(&self, action: &str) -> (f64, f64) {
        self.drags.get(action).map_or((0.0, 0.0), |drag| drag.frame)
    }

    /// Distance the cursor travelled since `action` was last pressed, counting only while it
    /// was held; still readable in the frame it is released, which tells a click (small) from
    /// a drag.
    pub fn drag_distance(&self, action: &str) -> f64 {
        self.drags.get(action).map_or(0.0, |drag| drag.distance)
    }

    /// Wheel lines scrolled this frame.
    pub fn wheel(&self) -> f32 {
        self.wheel
    }

    /// Clears the per-frame edges and deltas; held actions stay held.
    pub fn end_frame(&mut self) {
        self.just_pressed.clear();
        self.just_released.clear();
        self.cursor_delta = (0.0, 0.0);
        self.wheel = 0.0;
        for drag in self.drags.values_mut() {
            drag.frame = (0.0, 0.0);
        }
    }

    fn set_trigger(&mut self, trigger: Trigger, pressed: bool) {
        if self.held.contains(&trigger) == pressed {
            return;
        }
        let actions = self.map.actions_for(trigger).to_vec();
        let before: Vec<bool> = actions.iter().map(|a| self.pressed(a)).collect();
        if pressed {
            self.held.insert(trigger);
        } else {
            self.held.remove(&trigger);
        }
        for (action, was) in actions.into_iter().zip(before) {
            match (was, self.pressed(&action)) {
                (false, true) => {
                    self.drags.insert(action.clone(), Drag::default());
                    self.just_pressed.insert(action);
                }
                (true, false) => {
                    self.just_released.insert(action);
                }
                _ => {}
            }
        }
    }
}
