// Samples the volume at given index-space positions: hardware trilinear and texelFetch.
#version 450

layout(local_size_x = 64) in;

layout(set = 0, binding = 0) uniform sampler3D volume_tex;
layout(std430, set = 0, binding = 1) readonly buffer Positions {
    vec4 position[];  // xyz: voxel-index position (sample (i,j,k) at (i,j,k))
} IN;
layout(std430, set = 0, binding = 2) writeonly buffer Samples {
    vec2 value[];     // x: hardware trilinear at the position; y: texelFetch at floor(position)
} OUT;

layout(push_constant) uniform Push {
    ivec4 dims;  // xyz: samples per axis; w: number of positions
} PC;

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= PC.dims.w) {
        return;
    }
    vec3 p = IN.position[i].xyz;
    float filtered = textureLod(volume_tex, (p + 0.5) / vec3(PC.dims.xyz), 0.0).r;
    float fetched = texelFetch(volume_tex, ivec3(floor(p)), 0).r;
    OUT.value[i] = vec2(filtered, fetched);
}
