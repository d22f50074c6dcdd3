mod input_switch;
mod modes;
mod scene_needs;
mod support;
mod window;
