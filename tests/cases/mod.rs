mod hard_cases;
mod input_switch;
mod modes;
mod no_display;
mod obj_scenes;
mod scene_needs;
mod support;
mod window;
