// The frame's environment: sun, hemispheric ambient light, fog. Colours are linear RGB,
// already multiplied by their intensity.

uniform vec3 u_eye;            // camera position, world space
uniform vec3 u_sun_dir;        // unit direction the sunlight travels (world space)
uniform vec3 u_sun_radiance;   // sun colour * intensity
uniform vec3 u_ambient_sky;    // ambient light from straight above
uniform vec3 u_ambient_ground; // ambient light from straight below
uniform vec3 u_fog_color;
uniform vec2 u_fog_range;      // fog start, fog end: distance from the eye in metres

// Linear fog between start and end, eased so that it does not start with a visible kink.
float fog_amount(float dist) {
    float t = clamp((dist - u_fog_range.x) / max(u_fog_range.y - u_fog_range.x, 1e-3), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

vec3 apply_fog(vec3 color, float dist) {
    return mix(color, u_fog_color, fog_amount(dist));
}
