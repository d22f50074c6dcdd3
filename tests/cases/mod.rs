mod input_switch;
mod modes;
mod no_display;
mod scene_needs;
mod support;
mod window;
