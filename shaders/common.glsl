// common.glsl: the push constants every stage sees, and the joint-colour palette.
// Included by skin.vert, blend.vert, crowd.vert and lit.frag; not compiled alone.
//
// Rust twin: `gpu::pipeline::PushConstants` (128 bytes, the minimum every device allows).

layout(push_constant) uniform Push {
    mat4 clip_from_world; // the camera: projection * view, Vulkan clip space (y down, z 0..1)
    vec4 key_light;       // xyz: unit direction towards the key light (world), w: its strength
    vec4 fill_light;      // xyz: unit direction towards the fill light (world), w: its strength
    vec4 up_cell;         // xyz: the world's up axis, w: the ground checker's cell size
    float ambient;        // light that reaches every facet, so shadowed sides still read
    uint color_mode;      // COLOR_CLAY or COLOR_JOINTS
    uvec2 crowd;          // crowd.vert only: x, the draw's first visible member; y, the
                          // capture variants' vertices per member (0 for other draws)
} pc;

const uint COLOR_CLAY = 0u;
const uint COLOR_JOINTS = 1u;

// The ground plane's vertices carry this joint index; lit.frag draws them as a checkerboard.
const uint GROUND_JOINT = 0xFFFFFFFFu;

// A distinct hue per joint: golden-ratio steps around the colour wheel, so neighbours differ.
vec3 joint_color(uint joint) {
    float h = fract(float(joint) * 0.61803398875);
    vec3 rgb = clamp(abs(mod(h * 6.0 + vec3(0.0, 4.0, 2.0), 6.0) - 3.0) - 1.0, 0.0, 1.0);
    return mix(vec3(0.9), rgb, 0.65); // pastel: lighting, not saturation, should carry the shape
}
