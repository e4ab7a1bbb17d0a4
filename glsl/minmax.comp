// Min/max of the samples of each macrocell (its cells' corners, one-sample border included).
#version 450

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

layout(set = 0, binding = 0) uniform sampler3D volume_tex;
layout(std430, set = 0, binding = 1) writeonly buffer MacroRanges {
    vec2 range[];
} M;

layout(push_constant) uniform Push {
    ivec4 dims;        // xyz: samples per axis
    ivec4 macro_dims;  // xyz: macrocells per axis; w: cells per macrocell edge
} PC;

void main() {
    ivec3 macro = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(macro, PC.macro_dims.xyz))) {
        return;
    }
    int size = PC.macro_dims.w;
    ivec3 lo = macro * size;
    ivec3 hi = min(lo + size, PC.dims.xyz - 1);
    float vmin = 1.0 / 0.0;
    float vmax = -1.0 / 0.0;
    for (int z = lo.z; z <= hi.z; ++z) {
        for (int y = lo.y; y <= hi.y; ++y) {
            for (int x = lo.x; x <= hi.x; ++x) {
                float v = texelFetch(volume_tex, ivec3(x, y, z), 0).r;
                vmin = min(vmin, v);
                vmax = max(vmax, v);
            }
        }
    }
    int index = macro.x + PC.macro_dims.x * (macro.y + PC.macro_dims.y * macro.z);
    M.range[index] = vec2(vmin, vmax);
}
