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

fn exact_trace(ray: Ray) -> ExactTrace {
    let scale = height_scale();
    let flip = scale < 0.0;
    let size = vec2<i32>(textureDimensions(height_map, 0));
    let size_f = vec2<f32>(size);
    let top = i32(textureNumLevels(height_pyramid)) - 1;
    // The ray in cell space: q(t) = q0 + t·dq, the origin moved into the first period.
    let raw_q0 = ray_uv(ray, 0.0) * size_f - 0.5;
    let q_start = vec2<f32>(finite_or(raw_q0.x, 0.0), finite_or(raw_q0.y, 0.0));
    let q0 = q_start - size_f * floor(q_start / size_f);
    let dq = -abs(scale) * ray.uv_per_z * size_f;
    let inv = vec2<f32>(select(0.0, 1.0 / dq.x, dq.x != 0.0), select(0.0, 1.0 / dq.y, dq.y != 0.0));
    let step = vec2<i32>(select(-1, 1, dq.x > 0.0), select(-1, 1, dq.y > 0.0));
    var cell = clamp(vec2<i32>(floor(q0)), vec2<i32>(0), size - 1);
    var period = vec2<f32>(0.0);
    var level = top;
    var t = 0.0;
    var trace = ExactTrace(1.0, false, 0u);
    for (var i = 0u; i < MAX_TRACE_STEPS; i = i + 1u) {
        let block = cell >> vec2<u32>(u32(level));
        let bounds = textureLoad(height_pyramid, block, level).rg;
        if !trace.found {
            trace.steps = i + 1u;
            let extent = 1 << u32(level);
            let lo = block * extent;
            let hi = min(lo + extent, size);
            // When the ray leaves the block, and through which face.
            let exit_lo = (vec2<f32>(lo) + period - q0) * inv;
            let exit_hi = (vec2<f32>(hi) + period - q0) * inv;
            let exit_x = select(select(exit_lo.x, exit_hi.x, dq.x > 0.0), 3.0e38, dq.x == 0.0);
            let exit_y = select(select(exit_lo.y, exit_hi.y, dq.y > 0.0), 3.0e38, dq.y == 0.0);
            let t_exit = max(min(exit_x, exit_y), t);
            let highest = select(bounds.r, 1.0 - bounds.g, flip);
            // Where the ray comes down to the block's highest point.
            let t_reach = max(1.0 - highest, t);
            var leave = t_reach >= t_exit;
            if !leave && level > 0 {
                // It may meet the surface in this block: advance to that height, look closer.
                t = t_reach;
                level = level - 1;
                // Inside the block whatever the rounding: its child is then one of the block's.
                cell = clamp(vec2<i32>(floor(q0 + t * dq - period)), lo, hi - 1);
            } else if !leave {
                // A leaf: the bilinear patch f = f00 + a·x + b·y + c·x·y against the ray, its
                // four texels in one gather at the cell's centre (read only here: most
                // iterations are climbs and descents).
                let texels = textureGather(0, height_map, material_sampler, (vec2<f32>(cell) + 1.0) / size_f);
                let h = select(texels, vec4<f32>(1.0) - texels, flip);
                // textureGather: x = (i, j+1), y = (i+1, j+1), z = (i+1, j), w = (i, j).
                let f00 = h.w;
                let fa = h.z - h.w;
                let fb = h.x - h.w;
                let fc = h.w - h.z - h.x + h.y;
                let p = q0 + t_reach * dq - period - vec2<f32>(cell);
                let c0 = f00 + fa * p.x + fb * p.y + fc * p.x * p.y - (1.0 - t_reach);
                let b1 = fa * dq.x + fb * dq.y + fc * (p.x * dq.y + p.y * dq.x) + 1.0;
                let a2 = fc * dq.x * dq.y;
                let root = first_root(a2, b1, c0, min(t_exit, 1.0) - t_reach);
                if root >= 0.0 {
                    trace.t = min(t_reach + root, 1.0);
                    trace.found = true;
                }
                leave = !trace.found;
            }
            if leave {
                // Step across the face the ray leaves by; the other coordinate from the exit point.
                let q = q0 + t_exit * dq - period;
                var next = clamp(vec2<i32>(floor(q)), lo, hi - 1);
                if exit_x <= exit_y {
                    next.x = select(lo.x - 1, hi.x, dq.x > 0.0);
                } else {
                    next.y = select(lo.y - 1, hi.y, dq.y > 0.0);
                }
                // Into the next period of the map: the index wraps, the origin moves with it.
                let below = next < vec2<i32>(0);
                let above = next >= size;
                period = period + select(vec2<f32>(0.0), -size_f, below) + select(vec2<f32>(0.0), size_f, above);
                next = next + select(vec2<i32>(0), size, below) - select(vec2<i32>(0), size, above);
                // Climb to the highest level whose block changed (the whole map after a wrap).
                let changed = u32((cell.x ^ next.x) | (cell.y ^ next.y));
                let wrapped = any(below) || any(above);
                level = select(clamp(i32(firstLeadingBit(changed)), 0, top), top, wrapped);
                cell = next;
                t = t_exit;
                if t >= 1.0 {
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
    trace.t = select(t, trace.t, trace.found);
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
