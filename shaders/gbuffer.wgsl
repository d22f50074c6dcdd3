// The compute path's thin raster pass: the G-buffer of visibility.wgsl and depth, nothing else.
// On the data-centre GPUs this project measures, fragment work runs on a few of the chip's SMs,
// so this stage does as little as it can: no texture fetch, no lighting.

struct GBufferTargets {
    @location(0) a: vec4<u32>,
    @location(1) b: vec4<u32>,
};

@fragment
fn fs_gbuffer(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> GBufferTargets {
    let packed = gbuffer_pack(input, front_facing, dpdx(input.uv), dpdy(input.uv), draw_index(input));
    return GBufferTargets(packed[0], packed[1]);
}
