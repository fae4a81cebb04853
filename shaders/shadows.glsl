// Sun shadows: two cascades of an orthographic shadow map, side by side in one depth
// texture (an atlas of 2N x N texels: cascade 0 on the left half, cascade 1 on the right).
//   cascade 0: a box around the near part of the view frustum (small texels, so the
//              contact shadow under a foot is sharp); it is snapped to a coarse grid in
//              light space, so it stays put (and its cached static depth stays valid)
//              while the camera moves a little;
//   cascade 1: the whole scene (the far field; static, so it is rendered once).
// Each fragment samples one cascade only: cascade 0 where it lies inside it, cascade 1
// elsewhere, with a dithered hand-over across the outer edge of cascade 0 (one lookup
// per fragment instead of two: software rasterisers pay for both sides of a branch).
// The lookup points of both cascades are computed per vertex (shadow_lookup_points, in
// the vertex shader) and interpolated: for flat faces they are affine in the position,
// so this is exact, and the fragment shader is left with the cascade choice and one
// texture lookup (on llvmpipe the per-fragment matrix products cost as much as the lookup).
// Acne is avoided by offsetting the lookup point along the surface normal (in texels of
// the cascade used) plus a small depth bias. The shadow pass culls no face of the static
// scene, open, thin or double-sided meshes, so they cast shadows from either side; only
// closed one-sided characters are drawn with the faces turned from the sun culled, which
// leaves the same depth (skinned.py, CharacterFrame.draw_shadow).

uniform sampler2DShadow u_shadow_atlas;
uniform mat4 u_light_vp0;             // world -> cascade 0 clip space
uniform mat4 u_light_vp1;             // world -> cascade 1 clip space
uniform vec2 u_shadow_texel_ws;       // world size of one texel, per cascade
uniform vec2 u_shadow_depth_bias;     // depth bias in shadow-map depth units, per cascade
uniform float u_shadow_normal_offset; // normal offset at grazing light, in texels
uniform float u_shadow_map_size;      // texels per side of one cascade
uniform int u_shadows_enabled;

// CASCADE_BLEND, the width (uv of cascade 0) of the hand-over band, is defined once in
// anima_app/render/shaders.py (GLSL_CONSTANTS) and put into every stage: the shadow maps
// leave casters out of cascade 1 by the same band.
#ifndef CASCADE_BLEND
#error "CASCADE_BLEND is defined by anima_app/render/shaders.py (GLSL_CONSTANTS)"
#endif

#ifndef SHADOW_PCF_TAPS
#define SHADOW_PCF_TAPS 9
#endif

// The lookup points of surface point p_ws with unit normal n (facing the viewer) in both
// cascades: atlas-cascade uv and depth, bias applied. Offsetting the lookup by d along the
// normal clears the surface by d / cos(theta) in depth, and a filter reaching r texels
// needs r * tan(theta): so an offset of r * sin(theta) texels is enough at every angle
// theta between normal and sun, and nothing is offset (no peter-panning) where the sun
// shines straight on.
void shadow_lookup_points(vec3 p_ws, vec3 n, out vec3 sc0, out vec3 sc1) {
    float cos_t = clamp(abs(dot(n, u_sun_dir)), 0.0, 1.0);
    float k = u_shadow_normal_offset * sqrt(1.0 - cos_t * cos_t);
    vec4 c0 = u_light_vp0 * vec4(p_ws + n * (u_shadow_texel_ws.x * k), 1.0);   // ortho: w == 1
    vec4 c1 = u_light_vp1 * vec4(p_ws + n * (u_shadow_texel_ws.y * k), 1.0);
    sc0 = c0.xyz * 0.5 + 0.5;
    sc1 = c1.xyz * 0.5 + 0.5;
    sc0.z -= u_shadow_depth_bias.x;
    sc1.z -= u_shadow_depth_bias.y;
}

#ifndef SHADOW_VERTEX_STAGE   // (a vertex shader includes only the lookup points)
// Percentage-closer filtering over hardware-filtered (bilinear) depth comparisons:
// 9 taps one texel apart (a smooth 4x4-texel kernel), 4 taps (3x3) or 1 tap (the
// bilinear comparison alone: a 2x2 kernel, the cheapest).
float shadow_pcf(vec2 uv, float z, vec2 lo, vec2 hi) {
    vec2 texel = vec2(0.5, 1.0) / u_shadow_map_size;   // atlas uv per texel
    float sum = 0.0;
#if SHADOW_PCF_TAPS == 1
    return texture(u_shadow_atlas, vec3(clamp(uv, lo, hi), z));
#elif SHADOW_PCF_TAPS == 4
    for (int y = 0; y < 2; ++y) {
        for (int x = 0; x < 2; ++x) {
            vec2 p = clamp(uv + (vec2(x, y) - 0.5) * texel, lo, hi);
            sum += texture(u_shadow_atlas, vec3(p, z));
        }
    }
    return sum * 0.25;
#else
    for (int y = -1; y <= 1; ++y) {
        for (int x = -1; x <= 1; ++x) {
            vec2 p = clamp(uv + vec2(x, y) * texel, lo, hi);
            sum += texture(u_shadow_atlas, vec3(p, z));
        }
    }
    return sum * (1.0 / 9.0);
#endif
}

// Fraction of sunlight reaching the surface point whose lookup points are sc0, sc1.
// SHADOWS_OFF compiles the frame-without-shadows variant: llvmpipe evaluates the lookups
// below even when the uniform switch is off (about 80 ms of CPU per 1280x720 frame), so
// the renderer picks this program when a frame has no shadows.
#ifdef SHADOWS_OFF
float sun_visibility(vec3 sc0, vec3 sc1) {
    return 1.0;
}
#else
float sun_visibility(vec3 sc0, vec3 sc1) {
    if (u_shadows_enabled == 0) {
        return 1.0;
    }
    vec2 edge = min(sc0.xy, 1.0 - sc0.xy);
    float inside0 = min(edge.x, edge.y);
    // interleaved gradient noise: a fixed per-pixel dither for the cascade hand-over
    float noise = fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
    bool near = inside0 > CASCADE_BLEND * noise + 1.5 / u_shadow_map_size;
    vec3 uvz = near ? sc0 : sc1;
    if (any(lessThan(uvz.xy, vec2(0.0))) || any(greaterThan(uvz.xy, vec2(1.0))) || uvz.z >= 1.0) {
        return 1.0;   // outside the shadow maps: nothing casts a shadow there
    }
    float half_texel = 0.5 / u_shadow_map_size;
    float base = near ? 0.0 : 0.5;
    vec2 lo = vec2(base + 0.5 * half_texel, half_texel);
    vec2 hi = vec2(base + 0.5 - 0.5 * half_texel, 1.0 - half_texel);
    return shadow_pcf(vec2(base + uvz.x * 0.5, uvz.y), uvz.z, lo, hi);
}
#endif

// The same, from the surface point and normal (for fragment shaders whose normal only the
// fragment stage knows, e.g. per-face normals from derivatives).
float sun_visibility_at(vec3 p_ws, vec3 n) {
    vec3 sc0, sc1;
    shadow_lookup_points(p_ws, n, sc0, sc1);
    return sun_visibility(sc0, sc1);
}
#endif
