// The compare views' GPU work (`crates/relief-render/src/views.rs`): per-pixel UV error against
// the reference (or a method's loop count), a histogram per strip, and its median and 95th
// percentile — so the overlay's figures never wait for a readback of whole images.
//
// Inputs are probe records (`probe_record` in prelude.wgsl: R,G = UV of the hit, A > 0 where the
// pixel is covered) or step records (`steps_record`: R = loop iterations, A = 1 where covered).
// Standalone: it needs none of the method library, so it is not composed with it.

// Histogram bins per strip. Error bins are log-spaced over ERROR_DECADES decades from
// ERROR_FLOOR texels (bin 0 holds everything below, i.e. exact hits); step bins are one per
// iteration count.
const BINS: u32 = 256u;
const ERROR_FLOOR: f32 = 1.0e-4;
const ERROR_DECADES: f32 = 6.0;
// The per-strip slots after the bins: pixels covered by one image but not the other.
const SLOTS: u32 = 257u;
const MAX_STRIPS: u32 = 16u;

struct ViewParams {
    // x = frame width, y = frame height, z = strip count, w = mode (0 = error, 1 = steps).
    control: vec4<u32>,
    // x, y = the height map's size in texels (UV error → texels); z = the ramp's full scale
    // (texels or steps); w = 1 to draw the legend bar.
    scale: vec4<f32>,
    // The x where each strip starts (strip i covers [starts[i], starts[i + 1])).
    starts: array<vec4<u32>, 4>,
    // x: bit i set when strip i's method is the reference itself (its records are the
    // reference's, not drawn twice).
    flags: vec4<u32>,
}

@group(0) @binding(0) var reference_records: texture_2d<f32>;
@group(0) @binding(1) var method_records: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> histogram: array<atomic<u32>>;
@group(0) @binding(3) var<uniform> params: ViewParams;
@group(0) @binding(4) var<storage, read_write> stats: array<vec4<f32>>;
@group(1) @binding(0) var image: texture_storage_2d<rgba32float, write>;

fn strip_start(i: u32) -> u32 {
    return params.starts[i / 4u][i % 4u];
}

fn strip_of(x: u32) -> u32 {
    var strip = 0u;
    for (var i = 1u; i < min(params.control.z, MAX_STRIPS); i = i + 1u) {
        if x >= strip_start(i) {
            strip = i;
        }
    }
    return strip;
}

fn error_bin(texels: f32) -> u32 {
    if !(texels >= ERROR_FLOOR) {
        return 0u;
    }
    let t = (log2(texels / ERROR_FLOOR) / log2(10.0)) / ERROR_DECADES;
    return clamp(1u + u32(t * f32(BINS - 1u)), 1u, BINS - 1u);
}

// The value a bin stands for: its geometric centre (errors) or its count (steps).
fn bin_value(bin: u32, steps: bool) -> f32 {
    if steps {
        return f32(bin);
    }
    if bin == 0u {
        return 0.0;
    }
    let t = (f32(bin - 1u) + 0.5) / f32(BINS - 1u);
    return ERROR_FLOOR * pow(10.0, t * ERROR_DECADES);
}

// Turbo (Google's perceptual rainbow), the polynomial fit by its author: dark blue at 0, red at 1.
fn ramp(t_in: f32) -> vec3<f32> {
    let t = clamp(t_in, 0.0, 1.0);
    let r = vec4<f32>(0.13572138, 4.61539260, -42.66032258, 132.13108234);
    let g = vec4<f32>(0.09140261, 2.19418839, 4.84296658, -14.18503333);
    let b = vec4<f32>(0.10667330, 12.64194608, -60.58204836, 110.36276771);
    let r2 = vec2<f32>(-152.94239396, 59.28637943);
    let g2 = vec2<f32>(4.27729857, 2.82956604);
    let b2 = vec2<f32>(-89.90310912, 27.34824973);
    let v4 = vec4<f32>(1.0, t, t * t, t * t * t);
    let v2 = v4.zw * v4.z;
    return vec3<f32>(dot(v4, r) + dot(v2, r2), dot(v4, g) + dot(v2, g2), dot(v4, b) + dot(v2, b2));
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    return select(pow((x + 0.055) / 1.055, vec3<f32>(2.4)), x / 12.92, x <= vec3<f32>(0.04045));
}

// Mid grey: apart from both ends of the ramp.
const BACKGROUND: vec3<f32> = vec3<f32>(0.32, 0.32, 0.32);
// Covered in one image and not the other: a silhouette the method got wrong.
const MISMATCH: vec3<f32> = vec3<f32>(0.85, 0.0, 0.85);

struct Pixel {
    covered: bool,
    // Covered by exactly one of the two images (error mode only).
    mismatch: bool,
    value: f32,
}

fn pixel_at(p: vec2<i32>, strip: u32) -> Pixel {
    var m = textureLoad(method_records, p, 0);
    var out: Pixel;
    if params.control.w == 1u {
        out.covered = m.a > 0.0;
        out.mismatch = false;
        out.value = max(m.r, 0.0);
        return out;
    }
    let r = textureLoad(reference_records, p, 0);
    if (params.flags.x & (1u << strip)) != 0u {
        m = r;
    }
    let in_m = m.a > 0.0;
    let in_r = r.a > 0.0;
    out.covered = in_m && in_r;
    out.mismatch = in_m != in_r;
    let d = (m.xy - r.xy) * params.scale.xy;
    out.value = length(d);
    return out;
}

fn count(strip: u32, px: Pixel) {
    if px.covered {
        var bin = error_bin(px.value);
        if params.control.w == 1u {
            bin = min(u32(px.value + 0.5), BINS - 1u);
        }
        atomicAdd(&histogram[strip * SLOTS + bin], 1u);
    } else if px.mismatch {
        atomicAdd(&histogram[strip * SLOTS + BINS], 1u);
    }
}

// Split view: statistics only, no image.
@compute @workgroup_size(8, 8)
fn cs_view_stats(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= params.control.x || id.y >= params.control.y {
        return;
    }
    let strip = strip_of(id.x);
    count(strip, pixel_at(vec2<i32>(id.xy), strip));
}

// Error and heat views: the ramp image (with a legend bar along the bottom) and the statistics.
@compute @workgroup_size(8, 8)
fn cs_view_image(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = params.control.xy;
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let px = pixel_at(vec2<i32>(id.xy), 0u);
    count(0u, px);
    var colour = BACKGROUND;
    if px.covered {
        colour = ramp(px.value / max(params.scale.z, 1e-6));
    } else if px.mismatch {
        colour = MISMATCH;
    }
    // The legend: the ramp from 0 to full scale across the middle half, LEGEND_HEIGHT pixels
    // high, LEGEND_HEIGHT above the bottom edge (the overlay labels it).
    let legend = legend_box(size);
    if params.scale.w > 0.0 && id.x >= legend.x && id.x < legend.z && id.y >= legend.y && id.y < legend.w {
        colour = ramp(f32(id.x - legend.x) / f32(max(legend.z - legend.x, 1u) - 1u));
    }
    // The ramp is in display values; the frame's sRGB target encodes what it is given.
    textureStore(image, vec2<i32>(id.xy), vec4<f32>(srgb_to_linear(colour), 1.0));
}

const LEGEND_HEIGHT: u32 = 12u;

// x0, y0, x1, y1 of the legend bar (`views::legend_box` mirrors it for the overlay's labels).
fn legend_box(size: vec2<u32>) -> vec4<u32> {
    let y1 = size.y - min(size.y, LEGEND_HEIGHT);
    return vec4<u32>(size.x / 4u, y1 - min(y1, LEGEND_HEIGHT), size.x - size.x / 4u, y1);
}

// One invocation per strip: walks its histogram for the median and the 95th percentile.
// stats[strip] = (median, p95, covered pixels, mismatched pixels).
@compute @workgroup_size(16)
fn cs_view_reduce(@builtin(global_invocation_id) id: vec3<u32>) {
    let strip = id.x;
    if strip >= max(params.control.z, 1u) || strip >= MAX_STRIPS {
        return;
    }
    let steps = params.control.w == 1u;
    var total = 0u;
    for (var bin = 0u; bin < BINS; bin = bin + 1u) {
        total = total + atomicLoad(&histogram[strip * SLOTS + bin]);
    }
    var median = 0.0;
    var p95 = 0.0;
    var seen = 0u;
    var have_median = false;
    for (var bin = 0u; bin < BINS; bin = bin + 1u) {
        seen = seen + atomicLoad(&histogram[strip * SLOTS + bin]);
        if !have_median && 2u * seen >= total && total > 0u {
            median = bin_value(bin, steps);
            have_median = true;
        }
        if 100u * seen >= 95u * total && total > 0u {
            p95 = bin_value(bin, steps);
            break;
        }
    }
    let mismatch = atomicLoad(&histogram[strip * SLOTS + BINS]);
    stats[strip] = vec4<f32>(median, p95, f32(total), f32(mismatch));
}
