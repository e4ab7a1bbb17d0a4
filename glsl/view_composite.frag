// isocast's hits into the host's framebuffer: its premultiplied colour blended over the
// host's pixel (C + (1 - A) host, the pipeline's blend state), so the host's geometry that
// stopped the rays shows through transparent surfaces; and its depth converted to the
// host's NDC depth (host_depth_out.comp) written as the fragment's depth, so that host
// geometry drawn afterwards depth-tests against the first crossing. Misses keep the host's
// pixel.
#version 450

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D iso_premultiplied;
layout(set = 0, binding = 1, r32f) uniform readonly image2D iso_host_depth;

layout(push_constant) uniform Push {
    float cleared_depth;  // the host's depth clear value: where isocast's rays missed
} PC;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    float z = imageLoad(iso_host_depth, pixel).r;
    if (z == PC.cleared_depth) {
        discard;
    }
    out_color = imageLoad(iso_premultiplied, pixel);
    gl_FragDepth = z;
}
