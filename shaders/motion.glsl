// motion.glsl: what a vertex shader needs for motion vectors (`--motion-vectors`): the previous
// frame's camera and joint palette, and the pixel position of a clip-space point. Included by
// skin.vert and blend.vert in their `motion` variants; not compiled alone.
//
// Inputs:  set 3 binding 0, `Motion`, one storage buffer per mesh and frame slot, written by
//            `gpu::pass::SkinPass::write_palette` (the palette part) and
//            `SkinPass::write_motion_view` (the camera part); the Rust twin is `gpu::motion`:
//              mat4 previous_clip_from_world   the camera of the frame before (64 bytes)
//              vec4 viewport                   x, y, width, height of the viewport, in pixels
//              previous palette[]              what set 0 held the frame before: a mat4 per
//                                              joint, or a DualQuat with VKSKIN_DUALQUAT
//
// Why a copy of the previous palette in *this* frame slot's buffer, and not a second binding of
// the previous slot's palette: with frames in flight, frame N reads slot N % k while the CPU
// already writes slot (N + 1) % k, which for k = 2 is frame N - 1's slot. A frame reading the
// previous slot's palette would read it while it is being rewritten (a race the fences do not
// cover). A slot's buffers are only rewritten after its own fence, so a copy kept in them is safe.
//
// The convention (`gpu::motion`): velocity = where the surface point is now, minus where it was
// the frame before, in framebuffer pixels, x right and y DOWN (Vulkan's framebuffer), so
// previous pixel = current pixel - velocity.

#ifndef VKSKIN_MOTION_GLSL
#define VKSKIN_MOTION_GLSL

// cache.vert (the compute path) declares its own block, the header alone, at another binding,
// and defines VKSKIN_MOTION_BLOCK.
#ifndef VKSKIN_MOTION_BLOCK
layout(std430, set = 3, binding = 0) readonly buffer Motion {
    mat4 previous_clip_from_world;
    vec4 viewport;
#ifdef VKSKIN_DUALQUAT
    DualQuat previous_palette[];
#else
    mat4 previous_palette[];
#endif
} motion;
#endif

// The pixel position of the clip-space point `clip`, *times clip.w*, with clip.w beside it:
// pixel = viewport.xy + (clip.xy / clip.w * 0.5 + 0.5) * viewport.zw. The division by w is left
// to the fragment shader: these three values are linear in the vertex's position, so the
// rasterizer's perspective-correct interpolation gives every fragment its own point's values,
// and dividing there gives that point's exact pixel. Dividing here and interpolating the
// quotient would be wrong under perspective (the quotient is not linear in the position).
// `precise`: no fused multiply-adds, so that the same inputs always give the same bits, and a
// figure that did not move gets exactly zero, not rounding noise.
vec3 motion_pixel_w(vec4 clip) {
    precise vec2 xy = (clip.xy * 0.5 + 0.5 * clip.w) * motion.viewport.zw + motion.viewport.xy * clip.w;
    return vec3(xy, clip.w);
}

#endif // VKSKIN_MOTION_GLSL
