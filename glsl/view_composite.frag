// isocast's hits into the host's framebuffer: its premultiplied colour over the host's
// pixel, C + (1 - A) host, in f32 with one rounding (a blend unit may round the
// premultiplied colour and opacity to 8 bits first), so the host's geometry that stopped
// the rays shows through transparent surfaces; and its depth converted to the host's NDC
// depth (host_depth_out.comp) written as the fragment's depth, so that host geometry drawn
// afterwards depth-tests against the first crossing. Misses keep the host's pixel.
#version 450

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D iso_premultiplied;
layout(set = 0, binding = 1, r32f) uniform readonly image2D iso_host_depth;
// A copy of the host's colour attachment as drawn before the ray cast (its bytes in the
// swapchain's channel order).
layout(set = 0, binding = 2, rgba8) uniform readonly image2D host_color;
// isocast's colour of an opaque frame (every hit opaque: nothing to see through).
layout(set = 0, binding = 3, rgba8) uniform readonly image2D iso_color;

layout(push_constant) uniform Push {
    float cleared_depth;  // the host's depth clear value: where isocast's rays missed
    uint host_bgra;       // 1: host_color's bytes are B, G, R, A
    uint over;            // 1: a frame with transparent surfaces (premultiplied over host)
} PC;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    float z = imageLoad(iso_host_depth, pixel).r;
    if (z == PC.cleared_depth) {
        discard;
    }
    if (PC.over == 0u) {
        out_color = imageLoad(iso_color, pixel);
        gl_FragDepth = z;
        return;
    }
    vec4 c = imageLoad(iso_premultiplied, pixel);
    vec4 host = imageLoad(host_color, pixel);
    if (PC.host_bgra != 0u) {
        host = host.bgra;
    }
    out_color = c + (1.0 - c.a) * host;
    gl_FragDepth = z;
}
