// The tutorial's three methods (flat, normal mapping, offset limiting): at most one height fetch.

// (a) and (b) shade the rasterised point itself: no parallax, and the face is the surface (z = 0).
fn flat_hit(s: Surface) -> Hit {
    return Hit(s.uv, 0.0, 0u);
}

// (c) Offset limiting (Welsh 2004): t_n = t_0 + (h·s + b)·v.xy, with v the unit view vector in
// tangent space. There is deliberately no division by v.z: that keeps the offset bounded by
// |h·s + b| at grazing angles (and makes it wrong there, which is the method's known failure).
fn parallax_offset_hit(s: Surface) -> Hit {
    let z = surface_z(s.uv, s);
    return Hit(s.uv + z * to_texture_space(s.view_ts.xy), z, 1u);
}
