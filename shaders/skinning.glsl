// Skinning from a joint palette in a float texture (see anima_app/render/skinned.py).
//
// u_palette is RGBA32F: one row per character instance, three texels per palette entry
// (joint). Linear blend skinning (default): the three texels are the rows of the entry's
// 3x4 world-space skinning matrix (character model matrix @ joint model matrix @ inverse
// bind). Dual-quaternion skinning (#define SKIN_DQS): texel 0 is the rotation quaternion
// (x, y, z, w), texel 1 the dual part, texel 2.x the entry's uniform scale.
// The instance's row is u_row_base + gl_InstanceID: a draw covers consecutive rows.

uniform sampler2D u_palette;
uniform int u_row_base;

#ifdef SKIN_DQS
// Rotate and translate p by the unit dual quaternion (r, d).
vec3 dq_transform(vec4 r, vec4 d, vec3 p) {
    vec3 t = 2.0 * (r.w * d.xyz - d.w * r.xyz + cross(r.xyz, d.xyz));
    return p + 2.0 * cross(r.xyz, cross(r.xyz, p) + r.w * p) + t;
}

vec3 dq_rotate(vec4 r, vec3 v) {
    return v + 2.0 * cross(r.xyz, cross(r.xyz, v) + r.w * v);
}

void skin_vertex(vec3 pos, vec3 nrm, vec4 joints, vec4 weights, out vec3 pos_ws, out vec3 nrm_ws) {
    int row = u_row_base + gl_InstanceID;
    ivec4 j = ivec4(joints) * 3;
    vec4 r0 = texelFetch(u_palette, ivec2(j.x, row), 0);
    vec4 r = vec4(0.0), d = vec4(0.0);
    float s = 0.0;
    for (int i = 0; i < 4; ++i) {
        float w = weights[i];
        vec4 qr = texelFetch(u_palette, ivec2(j[i], row), 0);
        vec4 qd = texelFetch(u_palette, ivec2(j[i] + 1, row), 0);
        float sc = texelFetch(u_palette, ivec2(j[i] + 2, row), 0).x;
        w = dot(qr, r0) < 0.0 ? -w : w;   // blend in r0's hemisphere (shortest path)
        r += w * qr;
        d += w * qd;
        s += abs(w) * sc;
    }
    float len = length(r);
    r /= len;
    d /= len;
    pos_ws = dq_transform(r, d, pos * s);
    nrm_ws = dq_rotate(r, nrm);
}
#else
void skin_vertex(vec3 pos, vec3 nrm, vec4 joints, vec4 weights, out vec3 pos_ws, out vec3 nrm_ws) {
    int row = u_row_base + gl_InstanceID;
    ivec4 j = ivec4(joints) * 3;
    vec4 m0 = vec4(0.0), m1 = vec4(0.0), m2 = vec4(0.0);
    for (int i = 0; i < 4; ++i) {
        float w = weights[i];
        m0 += w * texelFetch(u_palette, ivec2(j[i], row), 0);
        m1 += w * texelFetch(u_palette, ivec2(j[i] + 1, row), 0);
        m2 += w * texelFetch(u_palette, ivec2(j[i] + 2, row), 0);
    }
    vec4 p = vec4(pos, 1.0);
    pos_ws = vec3(dot(m0, p), dot(m1, p), dot(m2, p));
    // normals: the cofactor of the blended 3x3 (its inverse transpose times det), which
    // stays right where blending shears it; the sign follows det (mirrored bones)
    vec3 c0 = vec3(m0.x, m1.x, m2.x), c1 = vec3(m0.y, m1.y, m2.y), c2 = vec3(m0.z, m1.z, m2.z);
    vec3 k0 = cross(c1, c2), k1 = cross(c2, c0), k2 = cross(c0, c1);
    nrm_ws = mat3(k0, k1, k2) * nrm * sign(dot(c0, k0));
}
#endif
