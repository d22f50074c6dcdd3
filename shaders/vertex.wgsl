// Vertex stages: the plain surface (two vertex layouts), and the reference's displaced grid, seam
// strips and corner caps, which build their vertices from instance data and the vertex index (see
// relief-mesh's `displace` module for the layout of the instances and index patterns).

struct VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

fn transform_vertex(position: vec3<f32>, normal: vec3<f32>, uv: vec2<f32>, tangent: vec4<f32>, displaced_z: f32) -> VertexOutput {
    return transform_vertex_by(object.model, object.normal_matrix, position, normal, uv, tangent, displaced_z);
}

@vertex
fn vs_surface(input: VertexInput, @builtin(instance_index) slot: u32) -> VertexOutput {
    var out = transform_vertex_by(slot_matrix(slot, 0u), slot_matrix(slot, 4u), input.position, input.normal, input.uv, vec4<f32>(0.0), 0.0);
    out.instance = slot;
    return out;
}

@vertex
fn vs_surface_tangent(input: VertexInput, @location(3) tangent: vec4<f32>, @builtin(instance_index) slot: u32) -> VertexOutput {
    var out = transform_vertex_by(slot_matrix(slot, 0u), slot_matrix(slot, 4u), input.position, input.normal, input.uv, tangent, 0.0);
    out.instance = slot;
    return out;
}

// The frame's index of the draw a surface fragment belongs to: object.draw_index is the index of the
// instanced call's first draw and object.slot its slot, and the call's draws have
// consecutive slots and indices (set by the renderer).
fn draw_index(input: VertexOutput) -> u32 {
    return object.draw_index + input.instance - object.slot;
}

struct GridVertex {
    position: vec3<f32>,
    normal: vec3<f32>,
    uv: vec2<f32>,
    tangent: vec4<f32>,
};

fn lerp_vertex(a: GridVertex, b: GridVertex, t: f32) -> GridVertex {
    return GridVertex(
        a.position * (1.0 - t) + b.position * t,
        a.normal * (1.0 - t) + b.normal * t,
        a.uv * (1.0 - t) + b.uv * t,
        a.tangent * (1.0 - t) + b.tangent * t,
    );
}

// Whether `a` sorts before `b` (lexicographic by position): both triangles of a shared edge, and
// its seam, order the edge's ends the same way and so compute bit-identical edge vertices.
fn precedes(a: vec3<f32>, b: vec3<f32>) -> bool {
    if a.x != b.x {
        return a.x < b.x;
    }
    if a.y != b.y {
        return a.y < b.y;
    }
    return a.z < b.z;
}

// The point `step / steps` of the way along the edge p → q, computed from the edge's canonical end.
fn edge_vertex(p: GridVertex, q: GridVertex, step: u32, steps: u32) -> GridVertex {
    if step == 0u {
        return p;
    }
    if step == steps {
        return q;
    }
    if precedes(q.position, p.position) {
        return lerp_vertex(q, p, f32(steps - step) / f32(steps));
    }
    return lerp_vertex(p, q, f32(step) / f32(steps));
}

// Moves a grid vertex along its normal by z = s·h + b (UV units, so scaled by the mesh's object
// length of one UV unit), reading the height bilinearly at level 0: the finest geometry the map
// describes. Same lighting inputs as every other method: the undisplaced normal and tangent.
fn displace(v: GridVertex) -> VertexOutput {
    let h = textureSampleLevel(height_map, material_sampler, v.uv, 0.0).r;
    let z = height_scale() * h + height_bias();
    let n = safe_normalize(v.normal, vec3<f32>(0.0, 0.0, 1.0));
    let uv_length = object.uv_length;
    return transform_vertex(v.position + n * (z * uv_length), v.normal, v.uv, v.tangent, z);
}

fn grid_steps() -> u32 {
    return max(object.grid_steps, 1u);
}

struct TriangleInstance {
    @location(0) p0: vec3<f32>,
    @location(1) n0: vec3<f32>,
    @location(2) uv0: vec2<f32>,
    @location(3) t0: vec4<f32>,
    @location(4) p1: vec3<f32>,
    @location(5) n1: vec3<f32>,
    @location(6) uv1: vec2<f32>,
    @location(7) t1: vec4<f32>,
    @location(8) p2: vec3<f32>,
    @location(9) n2: vec3<f32>,
    @location(10) uv2: vec2<f32>,
    @location(11) t2: vec4<f32>,
};

// One vertex of an n-step barycentric grid over the instance's triangle: local id
// row·(n + 1) + column, with `column` steps towards corner 1 and `row` towards corner 2.
@vertex
fn vs_grid(@builtin(vertex_index) id: u32, tri: TriangleInstance) -> VertexOutput {
    let n = grid_steps();
    let row = min(id / (n + 1u), n);
    let column = min(id % (n + 1u), n - row);
    let c0 = n - row - column;
    let v0 = GridVertex(tri.p0, tri.n0, tri.uv0, tri.t0);
    let v1 = GridVertex(tri.p1, tri.n1, tri.uv1, tri.t1);
    let v2 = GridVertex(tri.p2, tri.n2, tri.uv2, tri.t2);
    var v: GridVertex;
    if row == 0u {
        v = edge_vertex(v0, v1, column, n);
    } else if c0 == 0u {
        v = edge_vertex(v1, v2, row, n);
    } else if column == 0u {
        v = edge_vertex(v2, v0, c0, n);
    } else {
        let w1 = f32(column) / f32(n);
        let w2 = f32(row) / f32(n);
        let w0 = 1.0 - w1 - w2;
        v = GridVertex(
            tri.p0 * w0 + tri.p1 * w1 + tri.p2 * w2,
            tri.n0 * w0 + tri.n1 * w1 + tri.n2 * w2,
            tri.uv0 * w0 + tri.uv1 * w1 + tri.uv2 * w2,
            tri.t0 * w0 + tri.t1 * w1 + tri.t2 * w2,
        );
    }
    return displace(v);
}

struct SeamInstance {
    @location(0) pa0: vec3<f32>,
    @location(1) na0: vec3<f32>,
    @location(2) uva0: vec2<f32>,
    @location(3) ta0: vec4<f32>,
    @location(4) pa1: vec3<f32>,
    @location(5) na1: vec3<f32>,
    @location(6) uva1: vec2<f32>,
    @location(7) ta1: vec4<f32>,
    @location(8) pb0: vec3<f32>,
    @location(9) nb0: vec3<f32>,
    @location(10) uvb0: vec2<f32>,
    @location(11) tb0: vec4<f32>,
    @location(12) pb1: vec3<f32>,
    @location(13) nb1: vec3<f32>,
    @location(14) uvb1: vec2<f32>,
    @location(15) tb1: vec4<f32>,
};

// One vertex of the strip joining two faces' displaced copies of a split edge: local id
// 2·step + side. Each side's vertex is computed exactly as its own grid computes that edge.
@vertex
fn vs_seam(@builtin(vertex_index) id: u32, seam: SeamInstance) -> VertexOutput {
    let n = grid_steps();
    let step = min(id / 2u, n);
    if id % 2u == 0u {
        return displace(edge_vertex(GridVertex(seam.pa0, seam.na0, seam.uva0, seam.ta0), GridVertex(seam.pa1, seam.na1, seam.uva1, seam.ta1), step, n));
    }
    return displace(edge_vertex(GridVertex(seam.pb0, seam.nb0, seam.uvb0, seam.tb0), GridVertex(seam.pb1, seam.nb1, seam.uvb1, seam.tb1), step, n));
}

// One corner of a cap triangle (vertex index 0, 1 or 2 of the instance), displaced like the grid's
// corners, so the cap meets the seam strips' ends exactly.
@vertex
fn vs_cap(@builtin(vertex_index) id: u32, tri: TriangleInstance) -> VertexOutput {
    if id == 1u {
        return displace(GridVertex(tri.p1, tri.n1, tri.uv1, tri.t1));
    }
    if id == 2u {
        return displace(GridVertex(tri.p2, tri.n2, tri.uv2, tri.t2));
    }
    return displace(GridVertex(tri.p0, tri.n0, tri.uv0, tri.t0));
}
