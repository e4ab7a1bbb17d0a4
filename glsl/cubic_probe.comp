// Evaluates Parker's cubic for given cells, rays and parameters (tests the coefficients).
#version 450

layout(local_size_x = 64) in;

#include "cubic.glsl"

struct Case {
    vec4 c_lo;  // corners 0..3 (bit 0 = +x, bit 1 = +y, bit 2 = +z)
    vec4 c_hi;  // corners 4..7
    vec4 qa;    // xyz: cell-local entry point
    vec4 d;     // xyz: direction per unit s; w: s
};

layout(std430, set = 0, binding = 0) readonly buffer Cases {
    Case cases[];
} IN;
layout(std430, set = 0, binding = 1) writeonly buffer Values {
    float value[];
} OUT;

layout(push_constant) uniform Push {
    uint count;
} PC;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= PC.count) {
        return;
    }
    Case k = IN.cases[i];
    float c[8] = float[8](k.c_lo.x, k.c_lo.y, k.c_lo.z, k.c_lo.w, k.c_hi.x, k.c_hi.y, k.c_hi.z, k.c_hi.w);
    vec4 cubic = parker_cubic(c, k.qa.xyz, k.d.xyz);
    OUT.value[i] = eval_cubic(cubic, k.d.w);
}
