//! App-wide state that is not attached to an entity.

use relief_material::{Effects, ParallaxParams, ShadingMethod};
use relief_render::views::ViewMode;

/// The views `V` cycles through, in order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ViewChoice {
    /// The scene, each object with its method.
    #[default]
    Single,
    /// One vertical strip per method of [`Settings::split_methods`], the reference among them.
    Split,
    /// The current methods' UV error against the reference, as a colour ramp.
    Error,
    /// The current methods' loop iterations per pixel, as a colour ramp.
    Heat,
}

impl ViewChoice {
    /// The view after this one in `V`'s cycle.
    pub fn next(self) -> Self {
        match self {
            Self::Single => Self::Split,
            Self::Split => Self::Error,
            Self::Error => Self::Heat,
            Self::Heat => Self::Single,
        }
    }

    /// What the renderer is asked to draw for this choice.
    pub fn mode(self, settings: &Settings) -> ViewMode {
        match self {
            Self::Single => ViewMode::Single,
            Self::Split => ViewMode::Split {
                methods: settings.split_methods.clone(),
            },
            Self::Error => ViewMode::Error {
                scale_texels: settings.error_scale_texels,
            },
            Self::Heat => ViewMode::Heat {
                // The longest loop the current parameters allow: layers and their refinement, or
                // cone steps.
                scale_steps: (settings.parallax.max_layers + settings.parallax.refine_steps)
                    .max(settings.parallax.cone_steps)
                    .max(1) as f32,
            },
        }
    }
}

/// What the user has chosen; the overlay edits it, systems read it.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The method last chosen: new entities start with it and the overlay shows it.
    pub method: ShadingMethod,
    /// A method the user just asked for (key, click, overlay); the method system applies it to
    /// the selected entities (all when none is selected) and clears it.
    pub requested_method: Option<ShadingMethod>,
    /// Whether spinning entities stand still.
    pub paused: bool,
    /// Whether the egui overlay is drawn.
    pub overlay_visible: bool,
    /// Set once the user asked to quit.
    pub quit_requested: bool,
    /// Set when the user asked to re-read the shader; the app clears it after trying.
    pub shader_reload_requested: bool,
    /// Why the last shader reload failed, if it did; the old shader stays in use.
    pub shader_error: Option<String>,
    /// Method parameters (scale, bias, layers, refinement, grid density) of the scene's materials.
    pub parallax: ParallaxParams,
    /// Effects of the scene's materials (self-shadowing, silhouettes, depth offset); each method
    /// runs those its row supports.
    pub effects: Effects,
    /// Light position: angle around the scene's Y axis (radians) and height.
    pub light_angle: f32,
    /// Light height above the target.
    pub light_height: f32,
    /// Light distance from the Y axis.
    pub light_radius: f32,
    /// What the frame shows (`V` cycles it).
    pub view: ViewChoice,
    /// The split view's strips, left to right.
    pub split_methods: Vec<ShadingMethod>,
    /// The error view's ramp: this many texels of UV error are red.
    pub error_scale_texels: f32,
    /// A click to pick at, in window pixels; the next frame selects what lies under it.
    pub pick_requested: Option<(f64, f64)>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: ShadingMethod::ParallaxOffset,
            requested_method: None,
            paused: false,
            overlay_visible: true,
            quit_requested: false,
            shader_reload_requested: false,
            shader_error: None,
            parallax: ParallaxParams::default(),
            effects: Effects::NONE,
            light_angle: 0.6,
            light_height: 2.0,
            light_radius: 3.0,
            view: ViewChoice::Single,
            split_methods: ShadingMethod::ALL.to_vec(),
            error_scale_texels: 4.0,
            pick_requested: None,
        }
    }
}
