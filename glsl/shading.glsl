// Phong shading of a hit, two-sided: the normal faces the viewer.

vec3 phong_colored(vec3 gradient, vec3 dir_world, vec3 base) {
    vec3 v = -dir_world;
    float len = length(gradient);
    // Values rise into the object, so the outward normal is against the gradient.
    vec3 n = len > 0.0 ? -gradient / len : v;
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    vec3 l = P.headlight != 0u ? v : P.light_dir;
    float diffuse = max(dot(n, l), 0.0);
    vec3 refl = reflect(-l, n);
    float spec = diffuse > 0.0 ? pow(max(dot(refl, v), 0.0), P.shininess) : 0.0;
    return base * (P.ambient + (1.0 - P.ambient) * diffuse) + P.specular * spec;
}

vec3 phong(vec3 gradient, vec3 dir_world) {
    return phong_colored(gradient, dir_world, P.diffuse);
}
