// isocast's premultiplied colour (the crossings in front of the host's geometry, where the
// rays stopped) over the host's colour, in place: host = C + (1 - A) host, one rounding.
#version 450

#include "host_depth.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D iso_premultiplied;
layout(set = 0, binding = 1, rgba8) uniform image2D host_color;

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (pixel.x >= PC.size.x || pixel.y >= PC.size.y) {
        return;
    }
    vec4 c = imageLoad(iso_premultiplied, ivec2(pixel));
    if (c.a == 0.0) {
        return;  // nothing in front of the host's pixel
    }
    vec4 host = imageLoad(host_color, ivec2(pixel));
    imageStore(host_color, ivec2(pixel), c + (1.0 - c.a) * host);
}
