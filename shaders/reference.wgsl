// The true-displacement reference: the geometry itself is displaced (vertex.wgsl's grid entry
// points), so the rasterised point already is the first intersection of the view ray with the
// displaced surface. Shading uses the same normal map and lighting as every other method.

fn reference_hit(s: Surface) -> Hit {
    return Hit(s.uv, s.displaced_z, 0u);
}
