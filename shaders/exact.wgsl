// The exact family: a max-mip hierarchical tracer (Tevs, Ihrke & Seidel, "Maximum Mipmaps for
// Fast, Accurate, and Scalable Dynamic Height Field Rendering", I3D 2008) that ends in the exact
// intersection of the view ray with the surface every method describes: z = s·h + b with h
// bilinear between texel centres.
//
// Cell space: q = uv·size − 0.5, so texel (i, j) sits at q = (i, j) and cell (i, j) is the
// bilinear patch over q ∈ [i, i+1) × [j, j+1) between the texels (i, j), (i+1, j), (i, j+1),
// (i+1, j+1) (wrapping, as the sampler repeats). The height pyramid (`height_pyramid`,
// relief_material::pyramid) holds per cell, and per 2ᵏ × 2ᵏ block of cells at level k, the largest
// and smallest height. The march runs in height units as the cone family does: t ∈ [0, 1] from
// the slab's top to its bottom, the ray at height 1 − t; for s < 0 the relief hangs below the face
// and the field it meets is 1 − h (so the pyramid's minimum bounds it).
//
// Each iteration looks at one cell of one level. Where the ray leaves the cell before coming down
// to the cell's highest point, it moves to the next cell, climbing to the highest level whose cell
// changed; where it comes down inside a block, it advances to that height and descends; in a leaf
// cell it solves the ray against the bilinear patch exactly (a quadratic in t, from the four
// texels read with one textureGather: no filter weights, so no filter precision enters). A ray
// never skips a cell that could hold its intersection, and crosses open ground in large steps.
//
// Cell indices are integers within one period of the map (`period` counts the periods crossed),
// and the next cell is found by an integer step across the face the ray left by, so a ray that
// lands exactly on a boundary cannot stall on it.
//
// Bounds: MAX_TRACE_STEPS iterations, left as soon as the hit is found. A ray crossing n cells of level 0 takes at most about
// 2·n + 2·levels iterations (each leaf once, each climb and descent once); the bottom of the slab
// lies below every surface point, so a ray that reaches t = 1 hits there. A ray still above the
// surface when the bound runs out shades where it stopped. The grazing guard, the finite
// parameters and the wrapping are the marching family's (`relief_ray`).

struct ExactTrace {
    t: f32,
    found: bool,
    steps: u32,
};

// The smallest τ ∈ [0, span] where g(τ) = a·τ² + b·τ + c reaches 0 from below (c < 0), or −1.
fn first_root(a: f32, b: f32, c: f32, span: f32) -> f32 {
    if c >= 0.0 {
        return 0.0;
    }
    var root = -1.0;
    if abs(a) <= 1e-7 * abs(b) {
        // A straight line along the cell (a ray along an axis, or a planar patch).
        if b > 0.0 {
            root = -c / b;
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            // The cancellation-free pair of roots.
            let q = -0.5 * (b + select(sqrt(disc), -sqrt(disc), b < 0.0));
            let r1 = q / a;
            let r2 = select(-1.0, c / q, q != 0.0);
            let lo = min(r1, r2);
            let hi = max(r1, r2);
            root = select(hi, lo, lo >= 0.0);
        }
    }
    return select(-1.0, root, root >= 0.0 && root <= span);
}

// A walk through the pyramid along q(t) = q0 + t·dq: the level-0 cell under the ray, the level
// looked at, the periods of the map crossed, and the ray parameter reached.
struct Walk {
    q0: vec2<f32>,
    dq: vec2<f32>,
    inv: vec2<f32>,
    size: vec2<i32>,
    top: i32,
    cell: vec2<i32>,
    period: vec2<f32>,
    level: i32,
    t: f32,
};

// The block of the walk's level under its cell: its level-0 cells [lo, hi), when the ray leaves
// it (never before t) and whether through an x face.
struct Block {
    index: vec2<i32>,
    lo: vec2<i32>,
    hi: vec2<i32>,
    t_exit: f32,
    exit_x: bool,
};

// A walk starting at `q_start` (cell space, any period) at the pyramid's top.
fn walk_from(q_start: vec2<f32>, dq: vec2<f32>) -> Walk {
    let size = vec2<i32>(textureDimensions(height_map, 0));
    let size_f = vec2<f32>(size);
    let q = vec2<f32>(finite_or(q_start.x, 0.0), finite_or(q_start.y, 0.0));
    // The origin moved into the first period: positions stay small whatever the UV.
    let q0 = q - size_f * floor(q / size_f);
    let inv = vec2<f32>(select(0.0, 1.0 / dq.x, dq.x != 0.0), select(0.0, 1.0 / dq.y, dq.y != 0.0));
    let top = i32(textureNumLevels(height_pyramid)) - 1;
    let cell = clamp(vec2<i32>(floor(q0)), vec2<i32>(0), size - 1);
    return Walk(q0, dq, inv, size, top, cell, vec2<f32>(0.0), top, 0.0);
}

fn walk_block(w: Walk) -> Block {
    let index = w.cell >> vec2<u32>(u32(w.level));
    let extent = 1 << u32(w.level);
    let lo = index * extent;
    let hi = min(lo + extent, w.size);
    let exit_lo = (vec2<f32>(lo) + w.period - w.q0) * w.inv;
    let exit_hi = (vec2<f32>(hi) + w.period - w.q0) * w.inv;
    let exit_x = select(select(exit_lo.x, exit_hi.x, w.dq.x > 0.0), 3.0e38, w.dq.x == 0.0);
    let exit_y = select(select(exit_lo.y, exit_hi.y, w.dq.y > 0.0), 3.0e38, w.dq.y == 0.0);
    return Block(index, lo, hi, max(min(exit_x, exit_y), w.t), exit_x <= exit_y);
}

// The walk moved to `t` inside block `b`, one level down (rounding cannot take the cell out of
// the block, so its child is one of the block's).
fn walk_descend(w: Walk, b: Block, t: f32) -> Walk {
    var next = w;
    next.t = t;
    next.level = w.level - 1;
    next.cell = clamp(vec2<i32>(floor(w.q0 + t * w.dq - w.period)), b.lo, b.hi - 1);
    return next;
}

// The walk moved across the face block `b` is left by (an integer step, so a ray that lands on a
// boundary cannot stall there), into the next period where it wraps, climbing to the highest
// level whose block changed (the whole map after a wrap).
fn walk_across(w: Walk, b: Block) -> Walk {
    var next = w;
    let q = w.q0 + b.t_exit * w.dq - w.period;
    var cell = clamp(vec2<i32>(floor(q)), b.lo, b.hi - 1);
    if b.exit_x {
        cell.x = select(b.lo.x - 1, b.hi.x, w.dq.x > 0.0);
    } else {
        cell.y = select(b.lo.y - 1, b.hi.y, w.dq.y > 0.0);
    }
    let below = cell < vec2<i32>(0);
    let above = cell >= w.size;
    let size_f = vec2<f32>(w.size);
    next.period = w.period + select(vec2<f32>(0.0), -size_f, below) + select(vec2<f32>(0.0), size_f, above);
    cell = cell + select(vec2<i32>(0), w.size, below) - select(vec2<i32>(0), w.size, above);
    let changed = u32((w.cell.x ^ cell.x) | (w.cell.y ^ cell.y));
    next.level = select(clamp(i32(firstLeadingBit(changed)), 0, w.top), w.top, any(below) || any(above));
    next.cell = cell;
    next.t = b.t_exit;
    return next;
}

// The leaf patch f = f00 + a·x + b·y + c·x·y of `cell` from its gathered texels (x = (i, j+1),
// y = (i+1, j+1), z = (i+1, j), w = (i, j)), as (f00, a, b, c); 1 − h for a relief below the face.
fn leaf_patch(texels: vec4<f32>, flip: bool) -> vec4<f32> {
    let h = select(texels, vec4<f32>(1.0) - texels, flip);
    return vec4<f32>(h.w, h.z - h.w, h.x - h.w, h.w - h.z - h.x + h.y);
}

fn exact_trace(ray: Ray) -> ExactTrace {
    let scale = height_scale();
    let flip = scale < 0.0;
    let size_f = vec2<f32>(textureDimensions(height_map, 0));
    var w = walk_from(ray_uv(ray, 0.0) * size_f - 0.5, -abs(scale) * ray.uv_per_z * size_f);
    var trace = ExactTrace(1.0, false, 0u);
    for (var i = 0u; i < MAX_TRACE_STEPS; i = i + 1u) {
        let b = walk_block(w);
        let bounds = textureLoad(height_pyramid, b.index, w.level).rg;
        if !trace.found {
            trace.steps = i + 1u;
            // Where the ray, at height 1 − t, comes down to the block's highest point.
            let t_reach = max(1.0 - select(bounds.r, 1.0 - bounds.g, flip), w.t);
            var leave = t_reach >= b.t_exit;
            if !leave && w.level > 0 {
                // It may meet the surface in this block: advance to that height, look closer.
                w = walk_descend(w, b, t_reach);
            } else if !leave {
                // A leaf: its four texels in one gather at the cell's centre (read only here:
                // most iterations are climbs and descents), solved against the ray.
                let texels = textureGather(0, height_map, material_sampler, (vec2<f32>(w.cell) + 1.0) / size_f);
                let f = leaf_patch(texels, flip);
                let p = w.q0 + t_reach * w.dq - w.period - vec2<f32>(w.cell);
                let dq = w.dq;
                let c0 = f.x + f.y * p.x + f.z * p.y + f.w * p.x * p.y - (1.0 - t_reach);
                let b1 = f.y * dq.x + f.z * dq.y + f.w * (p.x * dq.y + p.y * dq.x) + 1.0;
                let a2 = f.w * dq.x * dq.y;
                let root = first_root(a2, b1, c0, min(b.t_exit, 1.0) - t_reach);
                if root >= 0.0 {
                    trace.t = min(t_reach + root, 1.0);
                    trace.found = true;
                }
                leave = !trace.found;
            }
            if leave {
                w = walk_across(w, b);
                if w.t >= 1.0 {
                    // Past the slab's bottom, which lies below every surface point.
                    trace.t = 1.0;
                    trace.found = true;
                }
            }
        }
        // Leaves as soon as it has its hit on every adapter, lavapipe included: what lavapipe's
        // early exit breaks is a divergent loop of textureSampleGrad (march.wgsl); this loop
        // reads with textureLoad and textureGather only (the stability check runs it there).
        if trace.found {
            break;
        }
    }
    trace.t = select(w.t, trace.t, trace.found);
    return trace;
}

// The exact intersection of the view ray with the bilinear surface, found through the pyramid.
fn exact_hit(s: Surface) -> Hit {
    let ray = relief_ray(s);
    if height_scale() == 0.0 {
        // No relief: the surface is the plane z = b.
        return Hit(ray_uv(ray, 0.0), ray_z(ray, 0.0), 0u);
    }
    let trace = exact_trace(ray);
    return Hit(ray_uv(ray, trace.t), ray_z(ray, trace.t), trace.steps);
}

// g(u)/(t_e + u) for g(u) = a·u² + b·u + c.
fn rise_ratio(a: f32, b: f32, c: f32, t_e: f32, u: f32) -> f32 {
    return ((a * u + b) * u + c) / max(t_e + u, 1e-30);
}

// The largest of g(u)/(t_e + u) over u ∈ [u0, u1]: at the ends or where its derivative vanishes,
// a·u² + 2a·t_e·u + b·t_e − c = 0, that is u = −t_e ± √(t_e² − (b·t_e − c)/a).
fn largest_ratio(a: f32, b: f32, c: f32, t_e: f32, u0: f32, u1: f32) -> f32 {
    var best = max(rise_ratio(a, b, c, t_e, u0), rise_ratio(a, b, c, t_e, u1));
    if a != 0.0 {
        let d = t_e * t_e - (b * t_e - c) / a;
        if d >= 0.0 {
            let r = sqrt(d);
            for (var k = 0; k < 2; k = k + 1) {
                let u = -t_e + select(-r, r, k == 1);
                if u > u0 && u < u1 {
                    best = max(best, rise_ratio(a, b, c, t_e, u));
                }
            }
        }
    }
    return best;
}

// Self-shadowing by the same walk, up the ray from the hit towards the light: the soft shadow's
// penumbra (effects.wgsl: a blocker rising above the ray by more than 1/SHADOW_SOFTNESS of the
// distance travelled shadows fully), with its largest rise taken over the continuous ray — every
// cell's patch maximised exactly — instead of at method.shadow_steps samples, from the first of
// those samples' heights on (the hit itself lies on the surface). A block the ray passes above
// cannot rise above it and is crossed in one step; the walk stops once the light is fully
// blocked or the ray leaves the slab's top. 1 = lit, 0 = in shadow.
fn exact_shadow(s: Surface, hit: Hit) -> f32 {
    let l = light_tangent_space(s);
    if !(l.z > 1e-4) {
        return 0.0;
    }
    let scale = height_scale();
    if scale == 0.0 {
        return 1.0;
    }
    let flip = scale < 0.0;
    let size_f = vec2<f32>(textureDimensions(height_map, 0));
    let floor_cos = clamp(finite_or(method.min_view_cos, 0.05), 1e-3, 1.0);
    let lz = max(l.z, floor_cos);
    // In height units the ray rises at 1 per unit of its parameter from the surface at the hit,
    // h0 = f(hit.uv) from the patch there (not from hit.z: z − b cancels to nothing when |b| is
    // large).
    let q_hit = vec2<f32>(finite_or(hit.uv.x, 0.0), finite_or(hit.uv.y, 0.0)) * size_f - 0.5;
    let corner = floor(q_hit);
    let at = leaf_patch(textureGather(0, height_map, material_sampler, (corner + 1.0) / size_f), flip);
    let local = q_hit - corner;
    let h0 = clamp(finite_or(at.x + at.y * local.x + at.z * local.y + at.w * local.x * local.y, 0.0), 0.0, 1.0);
    let t_end = 1.0 - h0;
    let t_min = t_end / f32(clamp(method.shadow_steps, 1u, MAX_SHADOW_STEPS));
    let dq = to_texture_space(l.xy) / lz * abs(scale) * size_f;
    var w = walk_from(hit.uv * size_f - 0.5, dq);
    var blocked = 0.0;
    var done = !(t_end > 0.0);
    for (var i = 0u; i < MAX_TRACE_STEPS; i = i + 1u) {
        let b = walk_block(w);
        let bounds = textureLoad(height_pyramid, b.index, w.level).rg;
        if !done {
            let highest = select(bounds.r, 1.0 - bounds.g, flip);
            // Rising, the ray is lowest where it enters the block.
            var leave = highest <= h0 + w.t || b.t_exit <= t_min;
            if !leave && w.level > 0 {
                w = walk_descend(w, b, w.t);
            } else if !leave {
                let texels = textureGather(0, height_map, material_sampler, (vec2<f32>(w.cell) + 1.0) / size_f);
                let f = leaf_patch(texels, flip);
                let t_e = max(w.t, t_min);
                let p = w.q0 + t_e * dq - w.period - vec2<f32>(w.cell);
                // g(u) = f − (h0 + t_e + u) over the cell, u from its entry.
                let c0 = f.x + f.y * p.x + f.z * p.y + f.w * p.x * p.y - (h0 + t_e);
                let b1 = f.y * dq.x + f.z * dq.y + f.w * (p.x * dq.y + p.y * dq.x) - 1.0;
                let a2 = f.w * dq.x * dq.y;
                let span = max(min(b.t_exit, t_end) - t_e, 0.0);
                // The rise per unit of distance along the ray (UV units: rise·|s| over t·|s|/l.z).
                blocked = max(blocked, largest_ratio(a2, b1, c0, t_e, 0.0, span) * lz);
                leave = true;
            }
            if leave {
                w = walk_across(w, b);
                done = w.t >= t_end || blocked * SHADOW_SOFTNESS >= 1.0;
            }
        }
        if done {
            break;
        }
    }
    return 1.0 - clamp(blocked * SHADOW_SOFTNESS, 0.0, 1.0);
}
