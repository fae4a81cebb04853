// Colour space helpers. All lighting happens in linear RGB; vertex and uniform colours
// arrive linear (the renderer converts the scene's sRGB colours on upload). The output
// framebuffer is a plain RGBA8 one, so the fragment shaders encode sRGB themselves.

vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    // a fit of the sRGB curve from three square roots instead of a pow (a software
    // rasteriser pays for a pow's log and exp on every pixel), with the exact linear toe:
    // within 0.25/255 of the exact curve everywhere
    vec3 s1 = sqrt(c);
    vec3 s2 = sqrt(s1);
    vec3 s3 = sqrt(s2);
    vec3 hi = 0.662002687 * s1 + 0.684122060 * s2 - 0.323583601 * s3 - 0.0225411470 * c;
    return mix(hi, c * 12.92, vec3(lessThanEqual(c, vec3(0.0031308))));
}

// Hue-preserving highlight shoulder: values below KNEE pass unchanged; above it the
// brightest channel rolls off smoothly toward 1 and the others scale with it, so a
// strongly lit red platform stays red instead of clipping toward orange or white.
#ifndef TONEMAP_KNEE
#error "TONEMAP_KNEE is defined by anima_app/render/shaders.py (GLSL_CONSTANTS)"
#endif

vec3 tonemap_shoulder(vec3 c) {
    float m = max(max(c.r, c.g), c.b);
    if (m <= TONEMAP_KNEE) {
        return c;
    }
    float w = 1.0 - TONEMAP_KNEE;
    float mapped = TONEMAP_KNEE + w * (1.0 - exp(-(m - TONEMAP_KNEE) / w));
    return c * (mapped / m);
}

vec3 encode_output(vec3 linear_rgb) {
    return linear_to_srgb(tonemap_shoulder(linear_rgb));
}
