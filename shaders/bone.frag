// bone.frag: the bones overlay, one flat colour per line.
//
// Inputs:  location 0 `v_world`, location 1 `v_joint` (flat), straight from skin.vert, which
//            skinned each line end by the joint palette exactly as it skins the mesh;
//          push constants `Push` (common.glsl): the colour mode.
// Outputs: location 0 `color`, linear RGB into an sRGB attachment.
//
// Drawn by `gpu::pipeline::Pipelines::bones` as a line list with no depth test, so the skeleton
// shows through the figure.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(location = 0) in vec3 v_world; // declared so skin.vert's output is consumed
layout(location = 1) flat in uint v_joint;

layout(location = 0) out vec4 color;

void main() {
    // Cyan stands out against clay, the ground and the background; over joint colours, white.
    color = pc.color_mode == COLOR_JOINTS ? vec4(1.0) : vec4(0.1, 0.85, 1.0, 1.0);
}
