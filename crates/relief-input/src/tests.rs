#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use winit::dpi::PhysicalPosition;
use winit::event::{DeviceId, ElementState, MouseScrollDelta, TouchPhase, WindowEvent};
use winit::keyboard::KeyCode;

use crate::{InputEvent, InputState, KeyMap, KeyMapError, MouseButton, Trigger};

const DEFAULTS: &str = include_str!("../../../assets/keymap.toml");

fn defaults() -> KeyMap {
    KeyMap::from_toml_str(DEFAULTS, "keymap.toml").unwrap()
}

fn key(key: KeyCode, pressed: bool) -> InputEvent {
    InputEvent::Key { key, pressed }
}

fn mouse(button: MouseButton, pressed: bool) -> InputEvent {
    InputEvent::MouseButton { button, pressed }
}

fn moved(x: f64, y: f64) -> InputEvent {
    InputEvent::CursorMoved { x, y }
}

#[test]
fn default_file_binds_every_documented_action() {
    let map = defaults();
    let expect = [
        // The method keys are not in the file: the app generates them from the method table.
        ("shading.cycle", Trigger::Mouse(MouseButton::Left)),
        ("camera.orbit", Trigger::Mouse(MouseButton::Left)),
        ("pause", Trigger::Key(KeyCode::Space)),
        ("overlay.toggle", Trigger::Key(KeyCode::F1)),
        ("quit", Trigger::Key(KeyCode::Escape)),
        ("shader.reload", Trigger::Key(KeyCode::KeyR)),
        ("view.cycle", Trigger::Key(KeyCode::KeyV)),
        ("select", Trigger::Mouse(MouseButton::Right)),
    ];
    for (action, trigger) in expect {
        assert_eq!(map.triggers_for(action), [trigger], "{action}");
    }
    assert_eq!(map.actions().count(), expect.len());
}

#[test]
fn names_parse_case_insensitively_with_aliases() {
    let cases = [
        ("1", Trigger::Key(KeyCode::Digit1)),
        ("digit1", Trigger::Key(KeyCode::Digit1)),
        ("a", Trigger::Key(KeyCode::KeyA)),
        ("KEYZ", Trigger::Key(KeyCode::KeyZ)),
        ("space", Trigger::Key(KeyCode::Space)),
        ("Esc", Trigger::Key(KeyCode::Escape)),
        ("ESCAPE", Trigger::Key(KeyCode::Escape)),
        ("f12", Trigger::Key(KeyCode::F12)),
        ("Enter", Trigger::Key(KeyCode::Enter)),
        ("tab", Trigger::Key(KeyCode::Tab)),
        ("ArrowLeft", Trigger::Key(KeyCode::ArrowLeft)),
        ("up", Trigger::Key(KeyCode::ArrowUp)),
        ("mouseleft", Trigger::Mouse(MouseButton::Left)),
        ("MouseRight", Trigger::Mouse(MouseButton::Right)),
        ("MouseMiddle", Trigger::Mouse(MouseButton::Middle)),
    ];
    for (name, trigger) in cases {
        assert_eq!(Trigger::parse(name), Some(trigger), "{name}");
    }
    assert_eq!(Trigger::parse("Spcae"), None);
    assert_eq!(Trigger::parse("F99"), None);
    // Display gives back a name that parses to the same trigger.
    assert_eq!(Trigger::Key(KeyCode::Digit1).to_string(), "Digit1");
    assert_eq!(Trigger::Mouse(MouseButton::Left).to_string(), "MouseLeft");
}

#[test]
fn pressed_just_pressed_and_released_across_frames() {
    let mut input = InputState::new(defaults());
    input.handle(&key(KeyCode::Space, true));
    assert!(input.pressed("pause"));
    assert!(input.just_pressed("pause"));
    assert!(!input.just_released("pause"));
    assert!(!input.pressed("quit"));

    input.end_frame();
    assert!(input.pressed("pause"), "held across frames");
    assert!(!input.just_pressed("pause"), "edge lasts one frame");

    // A repeated press (as a key repeat would be) is not a new edge.
    input.handle(&key(KeyCode::Space, true));
    assert!(!input.just_pressed("pause"));

    input.handle(&key(KeyCode::Space, false));
    assert!(!input.pressed("pause"));
    assert!(input.just_released("pause"));
    input.end_frame();
    assert!(!input.just_released("pause"));

    // Tap within one frame: both edges visible, not held.
    input.handle(&key(KeyCode::Escape, true));
    input.handle(&key(KeyCode::Escape, false));
    assert!(input.just_pressed("quit") && input.just_released("quit"));
    assert!(!input.pressed("quit"));
}

#[test]
fn one_trigger_fires_two_actions_and_two_triggers_hold_one() {
    let mut map = defaults();
    map.bind("pause", Trigger::Key(KeyCode::KeyP));
    assert_eq!(
        map.actions_for(Trigger::Mouse(MouseButton::Left)),
        ["camera.orbit", "shading.cycle"]
    );
    let mut input = InputState::new(map);
    input.handle(&mouse(MouseButton::Left, true));
    assert!(input.just_pressed("shading.cycle") && input.just_pressed("camera.orbit"));

    input.handle(&key(KeyCode::Space, true));
    input.handle(&key(KeyCode::KeyP, true));
    input.end_frame();
    input.handle(&key(KeyCode::Space, false));
    assert!(input.pressed("pause"), "P still holds it");
    assert!(!input.just_released("pause"));
    input.handle(&key(KeyCode::KeyP, false));
    assert!(input.just_released("pause"));
}

#[test]
fn unknown_key_error_names_file_action_and_key() {
    let text = "[bindings]\n\"quit\" = [\"Escape\"]\n\"pause\" = [\"Spcae\"]\n";
    let error = KeyMap::from_toml_str(text, "keymap.toml").unwrap_err();
    assert!(matches!(error, KeyMapError::UnknownKey { .. }));
    assert_eq!(
        error.to_string(),
        "keymap.toml: action \"pause\": unknown key \"Spcae\""
    );
}

#[test]
fn malformed_file_error_names_file_and_toml_problem() {
    let error =
        KeyMap::from_toml_str("[bindings\n\"quit\" = [\"Escape\"]\n", "user.toml").unwrap_err();
    let message = error.to_string();
    assert!(matches!(error, KeyMapError::Parse { .. }));
    assert!(
        message.starts_with("user.toml: invalid key map: "),
        "{message}"
    );
    assert!(message.contains("line 1"), "{message}");

    // Well-formed TOML of the wrong shape is caught too, e.g. a misspelt table.
    let message = KeyMap::from_toml_str("[binding]\nquit = [\"Esc\"]\n", "user.toml")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("user.toml") && message.contains("binding"),
        "{message}"
    );

    let message = KeyMap::from_toml_str("[bindings]\nquit = \"Esc\"\n", "user.toml")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("user.toml") && message.contains("sequence"),
        "{message}"
    );
}

#[test]
fn user_file_replaces_only_the_actions_it_lists() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("keys.toml");
    std::fs::write(
        &path,
        "[bindings]\n\"pause\" = [\"P\", \"Enter\"]\n\"shading.cycle\" = []\n\"zoom.reset\" = [\"Z\"]\n",
    )
    .unwrap();
    let user = KeyMap::load(&path).unwrap();
    let mut map = defaults();
    map.merge(&user);

    assert_eq!(
        map.triggers_for("pause"),
        [Trigger::Key(KeyCode::KeyP), Trigger::Key(KeyCode::Enter)]
    );
    assert!(
        map.actions_for(Trigger::Key(KeyCode::Space)).is_empty(),
        "Space no longer pauses"
    );
    assert!(
        map.triggers_for("shading.cycle").is_empty(),
        "an empty list unbinds"
    );
    assert_eq!(
        map.actions_for(Trigger::Mouse(MouseButton::Left)),
        ["camera.orbit"]
    );
    assert_eq!(
        map.triggers_for("quit"),
        [Trigger::Key(KeyCode::Escape)],
        "untouched default"
    );
    assert_eq!(
        map.triggers_for("zoom.reset"),
        [Trigger::Key(KeyCode::KeyZ)]
    );

    let missing = dir.path().join("absent.toml");
    let message = KeyMap::load(&missing).unwrap_err().to_string();
    assert!(message.contains("absent.toml"), "{message}");

    // Load errors name the path they came from.
    std::fs::write(&path, "[bindings]\nquit = [\"Nope\"]\n").unwrap();
    let message = KeyMap::load(&path).unwrap_err().to_string();
    assert_eq!(
        message,
        format!("{}: action \"quit\": unknown key \"Nope\"", path.display())
    );
}

#[test]
fn drag_delta_counts_only_while_the_action_is_held() {
    let mut input = InputState::new(defaults());
    input.handle(&moved(10.0, 10.0));
    input.handle(&moved(15.0, 10.0));
    assert_eq!(input.cursor_delta(), (5.0, 0.0));
    assert_eq!(input.drag_delta("camera.orbit"), (0.0, 0.0), "not held yet");
    input.end_frame();
    assert_eq!(input.cursor_delta(), (0.0, 0.0));

    input.handle(&mouse(MouseButton::Left, true));
    input.handle(&moved(18.0, 14.0));
    input.handle(&moved(18.0, 20.0));
    assert_eq!(input.drag_delta("camera.orbit"), (3.0, 10.0));
    assert_eq!(input.drag_distance("camera.orbit"), 11.0);
    assert_eq!(input.drag_delta("pause"), (0.0, 0.0));
    input.end_frame();
    assert_eq!(input.drag_delta("camera.orbit"), (0.0, 0.0), "per frame");

    input.handle(&mouse(MouseButton::Left, false));
    input.handle(&moved(100.0, 100.0));
    assert_eq!(input.drag_delta("camera.orbit"), (0.0, 0.0), "released");
    assert!(input.just_released("shading.cycle"));
    assert_eq!(
        input.drag_distance("camera.orbit"),
        11.0,
        "kept to judge click vs drag"
    );

    // A new press starts a new drag.
    input.end_frame();
    input.handle(&mouse(MouseButton::Left, true));
    assert_eq!(input.drag_distance("camera.orbit"), 0.0);
}

#[test]
fn wheel_accumulates_per_frame_and_focus_loss_releases_everything() {
    let mut input = InputState::new(defaults());
    input.handle(&InputEvent::Wheel { lines: 1.0 });
    input.handle(&InputEvent::Wheel { lines: 0.5 });
    assert_eq!(input.wheel(), 1.5);
    input.end_frame();
    assert_eq!(input.wheel(), 0.0);

    input.handle(&moved(0.0, 0.0));
    input.handle(&key(KeyCode::Space, true));
    input.handle(&mouse(MouseButton::Left, true));
    input.end_frame();
    input.handle(&InputEvent::FocusLost);
    assert!(!input.pressed("pause") && !input.pressed("camera.orbit"));
    assert!(input.just_released("pause") && input.just_released("camera.orbit"));
    // The first position after regaining focus is not movement.
    input.handle(&moved(500.0, 500.0));
    assert_eq!(input.cursor_delta(), (0.0, 0.0));
}

#[test]
fn from_window_event_translates_mouse_cursor_wheel_and_focus() {
    let device_id = DeviceId::dummy();
    let press = WindowEvent::MouseInput {
        device_id,
        state: ElementState::Pressed,
        button: winit::event::MouseButton::Left,
    };
    assert_eq!(
        InputEvent::from_window_event(&press),
        Some(mouse(MouseButton::Left, true))
    );
    let release = WindowEvent::MouseInput {
        device_id,
        state: ElementState::Released,
        button: winit::event::MouseButton::Other(7),
    };
    assert_eq!(
        InputEvent::from_window_event(&release),
        Some(mouse(MouseButton::Other(7), false))
    );
    let cursor = WindowEvent::CursorMoved {
        device_id,
        position: PhysicalPosition::new(12.5, 40.0),
    };
    assert_eq!(
        InputEvent::from_window_event(&cursor),
        Some(moved(12.5, 40.0))
    );
    let lines = WindowEvent::MouseWheel {
        device_id,
        delta: MouseScrollDelta::LineDelta(0.0, -2.0),
        phase: TouchPhase::Moved,
    };
    assert_eq!(
        InputEvent::from_window_event(&lines),
        Some(InputEvent::Wheel { lines: -2.0 })
    );
    let pixels = WindowEvent::MouseWheel {
        device_id,
        delta: MouseScrollDelta::PixelDelta(PhysicalPosition::new(0.0, 80.0)),
        phase: TouchPhase::Moved,
    };
    assert_eq!(
        InputEvent::from_window_event(&pixels),
        Some(InputEvent::Wheel { lines: 2.0 })
    );
    assert_eq!(
        InputEvent::from_window_event(&WindowEvent::Focused(false)),
        Some(InputEvent::FocusLost)
    );
    assert_eq!(
        InputEvent::from_window_event(&WindowEvent::Focused(true)),
        None
    );
    assert_eq!(
        InputEvent::from_window_event(&WindowEvent::CloseRequested),
        None
    );
}

/// A hang guard, not a benchmark: building is linear in the actions, and the limit catches a
/// build that re-indexes the whole map for each action (quadratic: over a minute for 20,000).
#[test]
fn a_huge_key_map_builds_in_linear_time() {
    let mut text = String::from("[bindings]\n");
    for i in 0..20_000 {
        text.push_str(&format!("\"action.{i}\" = [\"A\", \"B\", \"a\"]\n"));
    }
    let started = std::time::Instant::now();
    let map = KeyMap::from_toml_str(&text, "huge.toml").expect("parses");
    assert!(
        started.elapsed() < std::time::Duration::from_secs(10),
        "took {:?}",
        started.elapsed()
    );
    assert_eq!(map.actions().count(), 20_000);
    assert_eq!(
        map.triggers_for("action.7").len(),
        2,
        "duplicates are dropped"
    );
    assert_eq!(map.actions_for(Trigger::Key(KeyCode::KeyA)).len(), 20_000);
    text.push_str("\"action.last\" = [\"NoSuchKey\"]\n");
    let error = KeyMap::from_toml_str(&text, "huge.toml").expect_err("a bad name");
    assert!(error.to_string().contains("NoSuchKey"), "{error}");
}
