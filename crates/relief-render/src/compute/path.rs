//! The compute shading path: a thin raster pass writes a visibility buffer
//! (`shaders/visibility_raster.wgsl`) or a G-buffer (`shaders/visibility.wgsl`, `gbuffer.wgsl`)
//! and depth, a compute pass runs every draw's method per pixel (`compute.wgsl`: the same method,
//! effect and lighting functions as the fragment stage), one dispatch per batch of instanced
//! draws over the 8×8 tiles they cover ([`crate::compute::tiles`]), and a copy brings the result
//! into the frame (a blit where the frame's format cannot be stored to or the frame takes no
//! copies: [`ShadedFormat`]). The passes' nodes are in [`crate::compute::passes`], the per-frame
//! setup in [`crate::compute::frame`]; this module holds what they share: the scope, the
//! per-frame parameters and bindings, and the graph declaration.
//!
//! Why: on GPUs whose fragment work runs on a few of the chip's units while compute runs on all
//! of them, the marching methods (loops of dependent fetches) are exactly the work to move.
//!
//! What the raster pass keeps is [`Attributes`]: the visibility buffer (the default: 8 bytes a
//! pixel, the draw and triangle; `cs_shade_visibility` fetches the triangle from the mesh's
//! buffers bound as storage, transforms its vertices with the vertex stage's own function,
//! intersects the pixel's ray for barycentrics and their screen derivatives, and interpolates)
//! or the G-buffer (32 bytes a pixel, the interpolated attributes themselves).
//! `docs/gpu-timings.md` ("G-buffer or visibility buffer") has the measurement. The visibility
//! buffer needs `@builtin(primitive_index)` (wgpu's `PRIMITIVE_INDEX`; Vulkan's geometryShader);
//! without it the G-buffer is used and the renderer logs why
//! ([`crate::Renderer::visibility_unavailable`]).
//!
//! What this path does differently (and reports): a pixel keeps one surface, so a silhouette's
//! hole shows the background instead of the surface behind; the pixel depth offset is not
//! written (the depth test ran in the raster pass); draws whose method has no compute entry in
//! its row (the reference, whose work is geometry) are drawn by the forward pass on top, against
//! the raster pass's depth; a frame of more than [`GBUFFER_MAX_DRAWS`] draws on the G-buffer
//! takes the forward path (its draw field has 16 bits).

use std::collections::HashMap;

use bytemuck::{Pod, Zeroable};

pub use crate::compute::raster::{
    COMPUTE_RASTER_MAX_TRIANGLES, Raster, RasterChoice, UnknownRaster,
};
pub use crate::core::formats::{Attributes, ShadedFormat, UnknownAttributes};
pub use crate::core::pipeline::ComputeLayouts;
use crate::core::scene::FrameScene;
use crate::core::variant::FragmentOutput;
pub use crate::names::{
    BLIT_PASS, COPY_PASS, GBUFFER_A, GBUFFER_B, GBUFFER_FORMAT, GBUFFER_MAX_DRAWS, GBUFFER_PASS,
    SHADE_PASS, SHADED, VISIBILITY_FORMAT, VISIBILITY_IDS, VISIBILITY_PASS,
    VISIBILITY_STORAGE_BUFFERS,
};
use crate::names::{DEPTH, DEPTH_FORMAT, FRAME};

/// Why `device` cannot run the visibility buffer, if it cannot: it needs
/// `@builtin(primitive_index)` and one storage buffer more than WebGPU's downlevel minimum.
pub(crate) fn visibility_unavailable(device: &wgpu::Device) -> Option<String> {
    if !device.features().contains(wgpu::Features::PRIMITIVE_INDEX) {
        return Some(
            "the device lacks wgpu's PRIMITIVE_INDEX feature (Vulkan: geometryShader), which the \
             visibility buffer's @builtin(primitive_index) needs"
                .to_owned(),
        );
    }
    let storage = device.limits().max_storage_buffers_per_shader_stage;
    (storage < VISIBILITY_STORAGE_BUFFERS).then(|| {
        format!(
            "the device allows {storage} storage buffers a shader stage; the visibility buffer's \
             compute pass binds {VISIBILITY_STORAGE_BUFFERS}"
        )
    })
}

/// The compute pass's parameters (`ComputeShade` in `shaders/compute.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct ComputeShadeUniform {
    pub(crate) inverse_view_proj: [[f32; 4]; 4],
    pub(crate) background: [f32; 4],
    pub(crate) control: [u32; 4],
}

impl ComputeShadeUniform {
    /// The parameters of a frame of `scene` at `aspect` writing `output` (the lit colour, probe
    /// records or step records; the background is "not covered" for records), its lit colour
    /// encoded to sRGB by the shader where `encode_srgb` ([`ShadedFormat::encodes_srgb`]).
    pub(crate) fn new(
        scene: &FrameScene,
        aspect: f32,
        output: FragmentOutput,
        attributes: Attributes,
        encode_srgb: bool,
    ) -> Self {
        let background = match output {
            FragmentOutput::Shaded => {
                // Stored as it is (cs_tiles writes it to every uncovered pixel): encoded here
                // once rather than per pixel.
                let encode = |c: f64| match encode_srgb {
                    false => c as f32,
                    true => relief_material::texture::linear_to_srgb(c as f32),
                };
                let [r, g, b] = scene.clear_color.map(encode);
                [r, g, b, 1.0]
            }
            FragmentOutput::Probe | FragmentOutput::Steps => [0.0; 4],
        };
        let mode = match output {
            FragmentOutput::Shaded => 0,
            FragmentOutput::Probe => 1,
            FragmentOutput::Steps => 2,
        };
        Self {
            inverse_view_proj: scene
                .camera
                .view_projection(aspect)
                .inverse()
                .to_cols_array_2d(),
            background,
            control: [
                u32::from(attributes == Attributes::Visibility),
                u32::from(encode_srgb),
                mode,
                0,
            ],
        }
    }
}

/// The WGSL mirror of `ComputeShadeUniform`, checked by a test against `compute.wgsl`.
pub const COMPUTE_SHADE_FIELDS: [(&str, usize); 3] = [
    (
        "inverse_view_proj",
        std::mem::offset_of!(ComputeShadeUniform, inverse_view_proj),
    ),
    (
        "background",
        std::mem::offset_of!(ComputeShadeUniform, background),
    ),
    (
        "control",
        std::mem::offset_of!(ComputeShadeUniform, control),
    ),
];

/// Which methods the compute path shades when it is chosen; the others draw forward in the same
/// frame, after the compute passes, against the raster pass's depth.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ComputeScope {
    /// Every method whose row lists the compute path (`--path compute`).
    #[default]
    Every,
    /// Only methods that march ([`MethodSpec::marches`](crate::core::method::MethodSpec::marches)):
    /// what `--path auto` picks where its probe of a method that does not march measured the
    /// forward path faster, so a one-fetch draw does not pay the compute path's fixed passes.
    Marching,
}

impl ComputeScope {
    /// Whether a draw of `method` is shaded by the compute pass on the compute path.
    pub fn takes(self, method: relief_material::ShadingMethod) -> bool {
        let row = crate::core::method::spec(method);
        row.paths
            .contains(&crate::core::method::ShadingPath::Compute)
            && (self == Self::Every || row.marches())
    }

    /// The path a draw of `method` takes where `path` is chosen with this scope.
    pub fn path_of(
        self,
        path: crate::core::method::ShadingPath,
        method: relief_material::ShadingMethod,
    ) -> crate::core::method::ShadingPath {
        use crate::core::method::ShadingPath;
        if path == ShadingPath::Compute && self.takes(method) {
            ShadingPath::Compute
        } else {
            ShadingPath::Forward
        }
    }

    /// Stable id for reports and `relief plan`.
    pub fn id(self) -> &'static str {
        match self {
            Self::Every => "every",
            Self::Marching => "marching",
        }
    }
}

/// The compute path's bind groups for one frame's transients.
pub(crate) struct ComputeBindGroups {
    /// What the raster pass kept.
    pub(crate) attributes: Attributes,
    /// Group 3 of `cs_shade` (the G-buffer).
    pub(crate) shade: Option<wgpu::BindGroup>,
    /// Group 3 of `cs_shade_visibility` per mesh (by index) its computed draws use.
    pub(crate) visibility: HashMap<usize, wgpu::BindGroup>,
    /// Group 3 of `cs_tiles` and `cs_tile_args`.
    pub(crate) tiles: wgpu::BindGroup,
    /// The blit's source binding (none where the result is copied:
    /// [`crate::compute::passes::copies_into`]).
    pub(crate) blit: Option<wgpu::BindGroup>,
    /// The compute raster's setup groups (by mesh) and tile group, where the frame takes it.
    pub(crate) raster: Option<(HashMap<usize, wgpu::BindGroup>, wgpu::BindGroup)>,
}

/// What the compute path's passes share, beside the frame context.
pub(crate) struct ComputeFrame<'a> {
    pub(crate) groups: &'a ComputeBindGroups,
    /// Per draw (by its index in the frame) its batch's bounds and tile segment
    /// (`compute_draws` in `compute.wgsl`; [`crate::compute::tiles::plan`]).
    pub(crate) draws: &'a [crate::compute::tiles::ComputeDraw],
    /// The tile lists' buffers (their counts are cleared and their dispatch sizes read here).
    pub(crate) tiles: &'a crate::compute::tiles::TileBuffers,
    /// The frame's size in pixels.
    pub(crate) size: (u32, u32),
    /// The compute raster's dispatches and its count buffer (where the frame takes it).
    pub(crate) raster: Option<(
        &'a [crate::compute::raster::RasterDispatch],
        &'a wgpu::Buffer,
    )>,
}

/// Declares the compute path's raster pass (creating its targets — both G-buffer targets, or the
/// visibility buffer — and the depth buffer, which the compute pass reads) and its shading pass
/// (creating [`SHADED`] of `shaded`'s format, or writing the frame itself where `into_frame`:
/// [`crate::compute::passes::written_into`]) in a `size` frame's graph. The caller adds what
/// reads [`SHADED`]: the frame's copy or blit, or a compare view's pass; and the raster pass's
/// node, [`raster_node`](crate::compute::passes::raster_node).
pub(crate) fn declare_passes(
    graph: &mut relief_graph::RenderGraph,
    size: (u32, u32),
    (attributes, raster): (Attributes, crate::compute::raster::Raster),
    shaded: ShadedFormat,
    into_frame: bool,
) {
    use relief_graph::{PassKind, TextureInfo};
    let sampled = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    let target = |format, label: &str| TextureInfo::new(size, format, sampled).with_label(label);
    let depth = TextureInfo::new(size, DEPTH_FORMAT, sampled).with_label("depth");
    let mut shade = match attributes {
        Attributes::GBuffer => {
            graph
                .add_pass(GBUFFER_PASS, PassKind::Render)
                .creates(GBUFFER_A, target(GBUFFER_FORMAT, "gbuffer a"))
                .creates(GBUFFER_B, target(GBUFFER_FORMAT, "gbuffer b"))
                .creates(DEPTH, depth);
            graph
                .add_pass(SHADE_PASS, PassKind::Compute)
                .reads(GBUFFER_A)
                .reads(GBUFFER_B)
        }
        Attributes::Visibility => {
            match raster {
                crate::compute::raster::Raster::Hardware => {
                    graph
                        .add_pass(VISIBILITY_PASS, PassKind::Render)
                        .creates(VISIBILITY_IDS, target(VISIBILITY_FORMAT, "visibility ids"))
                        .creates(DEPTH, depth);
                }
                // No depth buffer: the compute raster keeps each pixel's depth in registers.
                crate::compute::raster::Raster::Compute => {
                    let stored =
                        wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING;
                    graph.add_pass(VISIBILITY_PASS, PassKind::Compute).creates(
                        VISIBILITY_IDS,
                        TextureInfo::new(size, VISIBILITY_FORMAT, stored)
                            .with_label("visibility ids"),
                    );
                }
            }
            graph
                .add_pass(SHADE_PASS, PassKind::Compute)
                .reads(VISIBILITY_IDS)
        }
    };
    // The G-buffer's shading takes each pixel's position from depth; the visibility buffer's
    // intersects the pixel's ray with its triangle, and the tile lists read the draw field.
    if attributes == Attributes::GBuffer {
        shade = shade.reads(DEPTH);
    }
    if into_frame {
        shade.writes(FRAME);
        return;
    }
    shade.creates(
        SHADED,
        TextureInfo::new(
            size,
            shaded.texture_format(),
            wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
        )
        .with_label("shaded"),
    );
}

/// The 8 corners of the box `(lo, hi)`.
pub(crate) fn box_corners((lo, hi): (glam::Vec3, glam::Vec3)) -> [glam::Vec3; 8] {
    std::array::from_fn(|c| {
        glam::Vec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// The world box holding the mesh box `(lo, hi)` under every one of `transforms` (affine): each
/// box carried as its centre and extents, a few operations a transform, so a batch of thousands
/// of instances is projected once. `None` where a transform is not finite.
pub(crate) fn world_bounds(
    (lo, hi): (glam::Vec3, glam::Vec3),
    transforms: impl IntoIterator<Item = glam::Mat4>,
) -> Option<(glam::Vec3, glam::Vec3)> {
    let (centre, extent) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
    let mut bounds = (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY);
    for m in transforms {
        let at = m.transform_point3(centre);
        let reach = m.x_axis.truncate().abs() * extent.x
            + m.y_axis.truncate().abs() * extent.y
            + m.z_axis.truncate().abs() * extent.z;
        if !(at.is_finite() && reach.is_finite()) {
            return None;
        }
        bounds = (bounds.0.min(at - reach), bounds.1.max(at + reach));
    }
    Some(bounds)
}

/// The pixels `corners` (object-space points) cover under `clip_from_object` in a `size` frame,
/// `[x0, y0, x1, y1)`, one pixel wider each way for rasterisation's edges; the whole frame when a
/// corner is at or behind the eye (its projection is unbounded).
pub(crate) fn pixel_rect(
    clip_from_object: glam::Mat4,
    corners: impl IntoIterator<Item = glam::Vec3>,
    size: (u32, u32),
) -> [u32; 4] {
    let full = [0, 0, size.0, size.1];
    let (mut lo, mut hi) = (
        glam::Vec2::splat(f32::INFINITY),
        glam::Vec2::splat(f32::NEG_INFINITY),
    );
    for corner in corners {
        let clip = clip_from_object * corner.extend(1.0);
        // NaN fails `is_finite`, so the comparison below sees numbers only.
        if !clip.is_finite() || clip.w <= 1e-6 {
            return full;
        }
        let ndc = glam::Vec2::new(clip.x, clip.y) / clip.w;
        // NDC y is up; pixel rows run down.
        let pixel = glam::Vec2::new(
            (ndc.x * 0.5 + 0.5) * size.0 as f32,
            (0.5 - ndc.y * 0.5) * size.1 as f32,
        );
        lo = lo.min(pixel);
        hi = hi.max(pixel);
    }
    if lo.x > hi.x || lo.y > hi.y {
        return [0, 0, 0, 0];
    }
    let clamp = |v: f32, max: u32| v.clamp(0.0, max as f32) as u32;
    [
        clamp(lo.x.floor() - 1.0, size.0),
        clamp(lo.y.floor() - 1.0, size.1),
        clamp(hi.x.ceil() + 1.0, size.0),
        clamp(hi.y.ceil() + 1.0, size.1),
    ]
}

#[cfg(test)]
mod tests {
    use glam::{Mat4, Quat, Vec3};

    use super::*;

    #[test]
    fn a_batchs_world_box_holds_each_of_its_draws_pixels() {
        let mesh = (Vec3::splat(-0.5), Vec3::new(0.5, 1.0, 0.25));
        let transforms: Vec<Mat4> = (0..6)
            .map(|i| {
                let i = i as f32;
                Mat4::from_scale_rotation_translation(
                    Vec3::new(0.4 + 0.1 * i, 0.6, 0.3 + 0.2 * i),
                    Quat::from_euler(glam::EulerRot::XYZ, 0.3 * i, 0.7 * i, -0.2 * i),
                    Vec3::new(1.3 * i - 3.0, 0.5 * i - 1.0, -0.8 * i),
                )
            })
            .collect();
        let view_proj = Mat4::perspective_rh(0.9, 1.5, 0.05, 50.0)
            * Mat4::look_at_rh(Vec3::new(0.5, 2.0, 9.0), Vec3::ZERO, Vec3::Y);
        let size = (300, 200);
        let world = world_bounds(mesh, transforms.iter().copied()).expect("finite");
        let batch = pixel_rect(view_proj, box_corners(world), size);
        assert!(batch[2] > batch[0] && batch[3] > batch[1], "{batch:?}");
        for transform in &transforms {
            let own = pixel_rect(view_proj * *transform, box_corners(mesh), size);
            assert!(
                own[0] >= batch[0]
                    && own[1] >= batch[1]
                    && own[2] <= batch[2]
                    && own[3] <= batch[3],
                "{own:?} is not inside {batch:?}"
            );
        }
        let mut broken = transforms.clone();
        broken[3].w_axis.x = f32::NAN;
        assert_eq!(world_bounds(mesh, broken), None);
    }
}
