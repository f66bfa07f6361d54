"""The radiance pass on OpenGL: the same light as :mod:`scenes.radiance`, as a fragment shader.

:class:`scenes.radiance.RadianceRenderer` computes a frame's radiance in numpy, pixel by pixel;
that implementation is the reference. This module runs the same arithmetic as one GLSL 4.50
fragment shader over a full-screen triangle, in its own offscreen context on the same
backend (EGL or OSMesa), reading the same renders and baked rasters as textures, and
writing radiance and flame opacity to a float framebuffer. On this machine's CPU renderer
(Mesa llvmpipe) shaders are compiled to multi-threaded SIMD code, which is what brings the
visual camera within its frame budget; on a GPU it is faster still.

What differs from the reference, by construction (and bounded by the tests that compare
them): float32 arithmetic throughout; the texture units' own bilinear and trilinear
filtering instead of ``cv2.remap`` (whose weights are quantised to 1/32) and numpy's
interpolation; and the smoke traced per pixel (the reference traces it on a coarser grid
and upsamples it).

Decision (issue 13, pyrender): pyrender's PBR shaders render meshes under point and
directional lights; they have no volumes, no sky model, no baked DEM shadows and no
camera-unit radiometry, and cannot read MuJoCo's scene. The photoreal pass is therefore our
own shader on MuJoCo's renders, and pyrender stays the cross-check renderer of the geometry
(:mod:`sensors.pyrender_backend`).
"""

from __future__ import annotations

import ctypes

import numpy as np

__all__ = ["MAX_FIRES", "MAX_TONGUES", "GLRadianceShader"]

MAX_FIRES = 16
MAX_TONGUES = 16  # per fire (scenes.fire.FireConfig.max_tongues is 10 by default)
MAX_DISKS = MAX_FIRES

_VERTEX = """
#version 450
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
"""

_COMMON = """
#version 450

uniform int W;
uniform int H;
uniform mat3 R;
uniform vec3 C;
uniform vec4 K;

uniform sampler2D t_ground;  // the ground texture's linear albedo, an explicit pyramid
uniform vec4 ground_geo;     // x_min, y_max, width (m), height (m) of the texture's span
uniform vec2 ground_lod;     // level 0's texel (m), the last level
uniform float detail_sigma[8];  // per land-cover class: the detail's std per octave
uniform int detail_octaves;
uniform int detail_base;     // the pyramid level the detail replaces the texture below
uniform float detail_base_m; // that level's texel, metres
uniform float value_noise_std;
uniform sampler2D t_depth;
uniform isampler2D t_gid;
uniform sampler2D t_geom;
uniform int terrain_code;
uniform mat3 inv_ccm;

uniform sampler2D t_terrain;
uniform vec4 ter_geo;
uniform sampler2D t_shade;
uniform vec4 shade_geo;
uniform usampler2D t_cover;
uniform vec4 cover_geo;
uniform int water_code;
uniform sampler2D t_sky;
uniform float sky_step;

uniform vec3 sun;
uniform vec3 sky_level;
uniform float ground_albedo;
uniform float beta;
uniform float char_albedo;
uniform vec3 ember;
uniform float glint_var;

uniform int n_fires;
uniform float time_s;
uniform usampler2D t_burn;    // every lattice fire's cells: bit 0 burning, bit 1 burnt
uniform vec4 burn_geo;        // x0, y0, cell, any lattice fire (1) or none (0)
uniform int n_disks;          // the static fires whose ground is in view
uniform vec4 burn_disk[16];   // centre x, y, radius, burning

uniform sampler3D t_turb;     // the fires' flame turbulence stacked along z, one padded plane each
uniform sampler3D t_smoke_turb;
uniform ivec3 turb_shape;     // one field's lattice
uniform sampler2D t_puff;     // one row per fire: its puffing latent series
uniform vec4 puff_geo[16];    // first sample time (s), dt (s), samples, unused
uniform sampler1D t_bb;
uniform vec2 bb_geo;
uniform int n_tongues[16];
uniform vec4 tongue[256];
uniform vec4 flame_a[16];
uniform vec4 flame_b[16];
uniform vec3 flame_kappa[16];
uniform vec3 flame_lo[16];
uniform vec3 flame_hi[16];
uniform int flame_samples;

uniform int smoke_on[16];
uniform vec4 smoke_a[16];
uniform vec4 smoke_b[16];
uniform vec3 smoke_fire[16];
uniform vec3 smoke_lo[16];
uniform vec3 smoke_hi[16];
uniform int smoke_samples;

const float PI = 3.14159265358979;
const float INTERMITTENCY_WIDTH = 0.35;
const float TOP_FRACTION = 1.0 + 3.5 * 0.35;
const float PUFF_WEIGHT = 0.8;
const float PUFF_OFFSET = 60.0;
const float SOOT_COOLING = 0.08;
const float T_RMS = 150.0;
const float AMBIENT_K = 293.15;
const float SPREAD = 0.12;
const float HEAT_KJ_G = 17.8;
const float SMOKE_YIELD = 0.015;
const float MASS_EXT = 8.7;
const float SSA = 0.9;
const float HG_G = 0.6;
const float PATCHY = 0.5;
const float SMOKE_TOP = 40.0;
const float MIN_RISE = 0.5;

int cover_class(vec2 xy) {
    ivec2 csz = textureSize(t_cover, 0);
    ivec2 cc = clamp(ivec2(floor((xy - cover_geo.xy) / cover_geo.z)), ivec2(0), csz - 1);
    return int(texelFetch(t_cover, cc, 0).r);
}

float lattice_value(int ix, int iy, uint seed) {
    // a 32-bit integer hash of the lattice point, uniform of unit variance (as the numpy path)
    uint h = uint(ix) * 0x9E3779B1u;
    h ^= uint(iy) * 0x85EBCA77u;
    h ^= seed * 0xC2B2AE3Du;
    h ^= h >> 16;
    h *= 0x7FEB352Du;
    h ^= h >> 15;
    h *= 0x846CA68Bu;
    h ^= h >> 16;
    return (float(h >> 8) * (2.0 / 16777216.0) - 1.0) * 1.7320508075688772;
}

float fade5(float t) {
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

float value_noise(vec2 q, uint seed) {
    vec2 q0 = floor(q);
    float sx = fade5(q.x - q0.x);
    float sy = fade5(q.y - q0.y);
    int ix = int(q0.x);
    int iy = int(q0.y);
    float a = lattice_value(ix, iy, seed);
    float b = lattice_value(ix + 1, iy, seed);
    float c = lattice_value(ix, iy + 1, seed);
    float e = lattice_value(ix + 1, iy + 1, seed);
    float top = a + (b - a) * sx;
    float bottom = c + (e - c) * sx;
    return (top + (bottom - top) * sy) / value_noise_std;
}

vec3 ground_albedo_at(vec3 p, float dist, vec3 n, vec3 d) {
    // the pyramid level of the pixel's footprint on the ground, levels blended linearly;
    // below the detail's base level, scale-invariant detail (scenes.radiance._ground_detail)
    float cos_i = max(abs(dot(n, d)), 0.05);
    float foot = dist / (K.x * sqrt(cos_i));
    float lod = clamp(log2(foot / ground_lod.x), 0.0, ground_lod.y);
    float sigma = detail_sigma[cover_class(p.xy)];
    bool detailed = sigma > 0.0 && detail_octaves > 0;
    if (detailed) lod = max(lod, float(detail_base));
    vec2 uv = vec2((p.x - ground_geo.x) / ground_geo.z, (ground_geo.y - p.y) / ground_geo.w);
    float l0 = floor(lod);
    float l1 = min(l0 + 1.0, ground_lod.y);
    vec3 a = textureLod(t_ground, uv, l0).rgb;
    vec3 b = textureLod(t_ground, uv, l1).rgb;
    vec3 albedo = a + (b - a) * (lod - l0);
    if (detailed) {
        float g = 0.0;
        float var = 0.0;
        for (int k = 1; k <= detail_octaves; ++k) {
            float spacing = detail_base_m / exp2(float(k));
            float w = clamp(log2(spacing / foot), 0.0, 1.0);
            if (w <= 0.0) break;
            g += w * sigma * value_noise(p.xy / spacing, uint(k));
            var += (w * sigma) * (w * sigma);
        }
        albedo *= exp(g - 0.5 * var);
    }
    return albedo;
}

vec3 ray_dir(int x, int y) {
    vec3 v = vec3((float(x) - K.z) / K.x, (float(y) - K.w) / K.y, 1.0);
    return normalize(R * v);
}

bool surface_point(int x, int y, out vec3 p) {
    float d = texelFetch(t_depth, ivec2(x, y), 0).r;
    int g = texelFetch(t_gid, ivec2(x, y), 0).r;
    vec3 v = vec3((float(x) - K.z) / K.x, (float(y) - K.w) / K.y, 1.0);
    p = C + d * (R * v);
    return g >= 0 && d < 1e29;
}

float far_of(int x, int y) {
    vec3 p;
    return surface_point(x, y, p) ? length(p - C) : 1e30;
}

vec3 sky_at(vec3 d, bool horizon) {
    float az = mod(degrees(atan(d.x, d.y)), 360.0);
    float el = horizon ? 0.0 : degrees(asin(clamp(d.z, 0.0, 1.0)));
    vec2 size = vec2(textureSize(t_sky, 0));
    return texture(t_sky, (vec2(az, el) / sky_step + 0.5) / size).rgb;
}

float fresnel(float c) {
    float n = 1.34;
    c = clamp(c, 1e-6, 1.0);
    float st2 = (1.0 - c * c) / (n * n);
    float ct = sqrt(max(1.0 - st2, 0.0));
    float rs = (c - n * ct) / (c + n * ct);
    float rp = (ct - n * c) / (ct + n * c);
    return 0.5 * (rs * rs + rp * rp);
}

float hg(float c) {
    return (1.0 - HG_G * HG_G) / (4.0 * PI * pow(1.0 + HG_G * HG_G - 2.0 * HG_G * c, 1.5));
}

vec2 box_hit(vec3 o, vec3 d, vec3 lo, vec3 hi, float far_limit) {
    vec3 inv = 1.0 / d;
    vec3 a = (lo - o) * inv;
    vec3 b = (hi - o) * inv;
    vec3 tmin = min(a, b);
    vec3 tmax = max(a, b);
    float t0 = max(max(max(tmin.x, tmin.y), tmin.z), 0.0);
    float t1 = min(min(min(tmax.x, tmax.y), tmax.z), far_limit);
    return vec2(t0, t1);
}

vec2 turb(sampler3D tex, int f, vec3 q) {
    // periodic in x, y by the sampler; in z by hand, within fire f's block of nz + 1 planes
    vec3 n = vec3(turb_shape);
    float z = mod(q.z, n.z) + float(f) * (n.z + 1.0);
    vec3 c = vec3((q.x + 0.5) / n.x, (q.y + 0.5) / n.y, (z + 0.5) / (float(n_fires) * (n.z + 1.0)));
    return texture(tex, c).rg;
}

vec3 blackbody(float t) {
    float n = float(textureSize(t_bb, 0));
    return texture(t_bb, (t - bb_geo.x + 0.5) / n).rgb;
}

// flame_a: height, lean.x, lean.y, base temperature
// flame_b: u_c, lambda_z, diameter, unused
// puff_geo: first sample index time (s), dt (s), samples, unused
void flames(int f, vec3 o, vec3 d, float far_limit, out vec3 em_out, out vec3 tau_out) {
    em_out = vec3(0.0);
    tau_out = vec3(1.0);
    vec2 t = box_hit(o, d, flame_lo[f], flame_hi[f], far_limit);
    if (t.y <= t.x) return;
    int k = flame_samples;
    float ds = (t.y - t.x) / float(k);
    float height = flame_a[f].x;
    vec2 lean = flame_a[f].yz;
    float t_base = flame_a[f].w;
    float u_c = flame_b[f].x;
    float lam_z = flame_b[f].y;
    float diam = flame_b[f].z;
    vec3 kappa = flame_kappa[f];
    vec3 tau = vec3(1.0);
    vec3 emitted = vec3(0.0);
    vec3 tsize = vec3(turb_shape);
    vec2 psize = vec2(textureSize(t_puff, 0));
    for (int i = 0; i < k; ++i) {
        vec3 p = o + d * (t.x + (float(i) + 0.5) * ds);
        int best = -1;
        float best_d = 1e30;
        for (int j = 0; j < n_tongues[f]; ++j) {
            vec4 tg = tongue[f * 16 + j];
            vec2 axis = tg.xy + (p.z - tg.z) * lean;
            vec2 dd = p.xy - axis;
            float dist = dot(dd, dd) / (tg.w * tg.w);
            if (dist < best_d) { best_d = dist; best = j; }
        }
        if (best < 0) continue;
        vec4 tg = tongue[f * 16 + best];
        vec3 rel = p - tg.xyz;
        float zeta = rel.z / max(height, 1e-6);
        vec2 ax = rel.xy - rel.z * lean;
        float env = tg.w * sqrt(clamp(1.0 - zeta / TOP_FRACTION, 0.0, 1.0));
        if (rel.z < 0.0 || dot(ax, ax) > env * env) continue;
        vec2 wxy = tg.xy + ax;
        vec3 q = vec3(wxy.x / diam * (tsize.x * 0.5), wxy.y / diam * (tsize.y * 0.5),
                      (rel.z - u_c * time_s) / lam_z * (tsize.z * 0.25));
        vec2 a = turb(t_turb, f, q);
        float lag = mod(7.31 * tg.x + 3.17 * tg.y, PUFF_OFFSET * 0.5);
        float shed = PUFF_OFFSET + lag + time_s - max(rel.z, 0.0) / u_c;
        float u = (max(shed, 0.0) - puff_geo[f].x) / puff_geo[f].y;
        float puff = texture(t_puff, vec2((u + 0.5) / psize.x, (float(f) + 0.5) / psize.y)).r;
        float g = PUFF_WEIGHT * puff + sqrt(1.0 - PUFF_WEIGHT * PUFF_WEIGHT) * a.r;
        if (!(g < (1.0 - zeta) / INTERMITTENCY_WIDTH)) continue;
        float temp = max(t_base * (1.0 - SOOT_COOLING * max(zeta, 0.0)) + T_RMS * a.g, AMBIENT_K);
        vec3 alpha = 1.0 - exp(-kappa * ds);
        emitted += tau * alpha * blackbody(temp);
        tau *= 1.0 - alpha;
    }
    em_out = emitted * flame_b[f].w;
    tau_out = tau;
}

// smoke_a: base xyz, base radius; smoke_b: flame height, Q kW, wind x, wind y
vec3 plume_offset(float z, int f, out float u) {
    float q = max(smoke_b[f].y, 1.0);
    float c = 1.1 * pow(q, 0.2) * pow(pow(q, 0.4), 1.0 / 3.0);
    float zz = max(z, 1e-3);
    u = max(c * pow(zz, -1.0 / 3.0), MIN_RISE);
    float t = 0.75 * pow(zz, 4.0 / 3.0) / c;
    return vec3(t * smoke_b[f].z, t * smoke_b[f].w, 0.0);
}

void smoke(int f, vec3 o, vec3 d, float far_limit, out vec3 em_out, out float tau_out) {
    em_out = vec3(0.0);
    tau_out = 1.0;
    vec2 t = box_hit(o, d, smoke_lo[f], smoke_hi[f], far_limit);
    if (t.y <= t.x) return;
    int k = smoke_samples;
    float ds = (t.y - t.x) / float(k);
    vec3 base = smoke_a[f].xyz;
    float b0 = smoke_a[f].w;
    float fh = smoke_b[f].x;
    float mass = SMOKE_YIELD * smoke_b[f].y / HEAT_KJ_G;
    vec3 tsize = vec3(turb_shape);
    vec3 amb = 0.5 * (sky_level + ground_albedo * (sun.z + sky_level));
    vec3 src = base + vec3(0.0, 0.0, 0.5 * fh);
    float tau = 1.0;
    vec3 acc = vec3(0.0);
    for (int i = 0; i < k; ++i) {
        vec3 p = o + d * (t.x + (float(i) + 0.5) * ds);
        float z = max(p.z - base.z - fh, 0.0);
        float u;
        vec3 off = plume_offset(z, f, u);
        float b = b0 + SPREAD * z;
        vec2 cxy = base.xy + off.xy;
        vec2 rxy = p.xy - cxy;
        float r2 = dot(rxy, rxy);
        float zr = p.z - base.z - fh;
        if (!(r2 < 9.0 * b * b) || zr < 0.0 || zr > SMOKE_TOP) continue;
        float conc = mass / (u * PI * b * b) * exp(-r2 / (b * b));
        float scale = 2.0 * b;
        vec3 q = vec3(rxy.x / scale * tsize.x * 0.5, rxy.y / scale * tsize.y * 0.5,
                      (z - u * time_s) / scale * tsize.z * 0.25);
        float a = turb(t_smoke_turb, f, q).r;
        float sig = MASS_EXT * conc * exp(PATCHY * a - 0.5 * PATCHY * PATCHY);
        float sun_term = PI * hg(dot(d, sun)) * exp(-sig * b);
        vec3 rel = p - src;
        float rr2 = max(dot(rel, rel), 0.25);
        float r = sqrt(rr2);
        float cos_f = -dot(rel, d) / r;
        vec3 fire = smoke_fire[f] * (hg(cos_f) * exp(-sig * min(r, b)) / rr2);
        vec3 source = SSA * (vec3(sun_term) + amb + fire);
        float step_ = sig * ds;
        acc += tau * (1.0 - exp(-step_)) * source;
        tau *= exp(-step_);
    }
    em_out = acc;
    tau_out = tau;
}

"""

_BASE = (
    _COMMON
    + """
layout(location = 0) out vec4 o_rad;

void main() {
    int x = int(gl_FragCoord.x);
    int y = H - 1 - int(gl_FragCoord.y);
    vec3 d = ray_dir(x, y);
    vec3 p;
    bool surf = surface_point(x, y, p);
    vec3 col;
    float far_limit = 1e30;
    if (!surf) {
        col = sky_at(d, false);
    } else {
        int g = texelFetch(t_gid, ivec2(x, y), 0).r;
        vec4 gi = texelFetch(t_geom, ivec2(g, 0), 0);
        bool terrain = int(gi.a + 0.5) == terrain_code;
        vec3 albedo = gi.rgb;
        vec3 n;
        if (!terrain) {
            // screen-space normal (one-sided at the image's edges; facing the camera if a
            // neighbour is sky); terrain takes the DEM's below
            vec3 pa, pb, pc, pd;
            int xl = x > 0 ? x - 1 : x;
            int xr = x < W - 1 ? x + 1 : x;
            int yu = y > 0 ? y - 1 : y;
            int yd = y < H - 1 ? y + 1 : y;
            bool ok = surface_point(xr, y, pa) && surface_point(xl, y, pb)
                   && surface_point(x, yd, pc) && surface_point(x, yu, pd);
            n = cross(pa - pb, pc - pd);
            if (!ok || length(n) < 1e-12) n = C - p;
            n = normalize(n);
            if (dot(n, C - p) < 0.0) n = -n;
        }
        float vis = 1.0;
        vec3 emit = vec3(0.0);
        if (terrain) {
            vec2 tsz = vec2(textureSize(t_terrain, 0));
            vec2 tc = ((p.xy - ter_geo.xy) / ter_geo.z) / tsz;
            vec4 tn = texture(t_terrain, tc);
            n = normalize(tn.xyz);
            albedo = ground_albedo_at(p, length(p - C), n, d);
            vec2 ssz = vec2(textureSize(t_shade, 0));
            vec2 sc = ((p.xy - shade_geo.xy) / shade_geo.z) / ssz;
            vis = tn.w * texture(t_shade, sc).r;
            bool burning = false;
            bool burnt = false;
            if (burn_geo.w > 0.5) {
                ivec2 bsz = textureSize(t_burn, 0);
                ivec2 cell = ivec2(floor((p.xy - burn_geo.xy) / burn_geo.z));
                if (all(greaterThanEqual(cell, ivec2(0))) && all(lessThan(cell, bsz))) {
                    uint s = texelFetch(t_burn, cell, 0).r;
                    burning = (s & 1u) != 0u;
                    burnt = (s & 2u) != 0u;
                }
            }
            for (int j = 0; j < n_disks; ++j) {
                if (burn_disk[j].w > 0.5 && length(p.xy - burn_disk[j].xy) <= burn_disk[j].z) {
                    burning = true;
                }
            }
            if (burning || burnt) albedo = vec3(char_albedo);
            if (burning) emit = ember;
        }
        float cos_s = max(dot(n, sun), 0.0) * vis;
        vec3 light = vec3(cos_s) + sky_level * (0.5 * (1.0 + n.z))
                   + ground_albedo * (sun.z + sky_level) * (0.5 * (1.0 - n.z));
        vec3 rad = max(inv_ccm * albedo, vec3(0.0)) * light + emit;
        if (terrain) {
            if (cover_class(p.xy) == water_code) {
                vec3 v = -d;
                float cos_v = clamp(v.z, 1e-3, 1.0);
                vec3 mirror = vec3(-v.x, -v.y, v.z);
                vec3 skyr = sky_at(mirror, false) * fresnel(cos_v);
                vec3 hh = normalize(v + sun);
                float cos_b = clamp(hh.z, 1e-3, 1.0);
                float tan2 = (1.0 - cos_b * cos_b) / (cos_b * cos_b);
                float pdf = exp(-tan2 / glint_var) / (PI * glint_var);
                float cos_w = clamp(dot(hh, sun), 0.0, 1.0);
                float glint = PI * fresnel(cos_w) * pdf / (4.0 * cos_v * pow(cos_b, 4.0)) * vis;
                rad += skyr + vec3(glint);
            }
        }
        float dist = length(p - C);
        float tau = exp(-beta * dist);
        col = rad * tau + sky_at(d, true) * (1.0 - tau);
        far_limit = dist;
    }
    o_rad = vec4(max(col, vec3(0.0)), 0.0);
}
"""
)

_FLAME = (
    _COMMON
    + """
uniform int fire_index;
layout(location = 0, index = 0) out vec4 o_src;
layout(location = 0, index = 1) out vec4 o_factor;

void main() {
    int x = int(gl_FragCoord.x);
    int y = H - 1 - int(gl_FragCoord.y);
    vec3 em;
    vec3 tau;
    flames(fire_index, C, ray_dir(x, y), far_of(x, y), em, tau);
    // blended as dst = src + dst * factor (dual-source), opacity by max
    o_src = vec4(em, 1.0 - (tau.r + tau.g + tau.b) / 3.0);
    o_factor = vec4(tau, 1.0);
}
"""
)

_COMPOSITE = """
#version 450
uniform int W;
uniform int H;
uniform int grid_step;
uniform sampler2D t_smoke_grid;  // em.rgb, transmittance in a; row 0 at the bottom
layout(location = 0, index = 0) out vec4 o_src;
layout(location = 0, index = 1) out vec4 o_factor;

void main() {
    // bilinear over the coarse pixels' centres, which stand at their blocks' centres
    int hc = (H + grid_step - 1) / grid_step;
    float x = gl_FragCoord.x - 0.5;
    float y_top = float(H - 1) - (gl_FragCoord.y - 0.5);
    float half_step = float(grid_step / 2);
    vec2 c = vec2((x - half_step) / float(grid_step), (y_top - half_step) / float(grid_step));
    vec2 size = vec2(textureSize(t_smoke_grid, 0));
    vec2 uv = vec2((c.x + 0.5) / size.x, 1.0 - (c.y + 0.5) / size.y);
    vec4 g = texture(t_smoke_grid, uv);
    o_src = vec4(g.rgb, 0.0);
    o_factor = vec4(g.a);  // the smoke's transmittance dims the flames' visible opacity too
}
"""

_SMOKE = (
    _COMMON
    + """
uniform int fire_index;
layout(location = 0, index = 0) out vec4 o_src;
layout(location = 0, index = 1) out vec4 o_factor;

uniform int grid_step;  // one coarse pixel stands for grid_step x grid_step image pixels

void main() {
    // the coarse pixel traces the ray of the image pixel at its block's centre
    int hc = (H + grid_step - 1) / grid_step;
    int xc = int(gl_FragCoord.x);
    int yc = hc - 1 - int(gl_FragCoord.y);
    int x = min(xc * grid_step + grid_step / 2, W - 1);
    int y = min(yc * grid_step + grid_step / 2, H - 1);
    vec3 em;
    float tau;
    smoke(fire_index, C, ray_dir(x, y), far_of(x, y), em, tau);
    // accumulated over the fires in the coarse buffer: rgb = em + rgb tau, a = a tau
    o_src = vec4(em, 0.0);
    o_factor = vec4(vec3(tau), tau);
}
"""
)


def _gl():
    from OpenGL import GL

    return GL


class GLRadianceShader:
    """Compiles the pass's shaders in their own offscreen context and runs them per frame.

    Three programs share one set of textures: the base pass (ground, objects, sky, air) over
    the whole image, then each fire's flames and each fire's smoke over their boxes' image
    rectangles only (scissored), composited by dual-source blending (``dst = src + dst *
    transmittance``; the flame opacity by ``max``), in the reference's order. Per-pixel cost
    follows the pixels a volume covers: the CPU rasteriser runs both sides of a branch, so a
    volume tested inside the base pass would cost every pixel.

    Args:
        width: image width, pixels.
        height: image height, pixels.
        backend: the GL backend (None: :func:`scenes.render.select_backend`).

    Raises:
        scenes.render.RenderingUnavailable: no GL context.
        RuntimeError: a shader does not compile or link (the log is in the message).
    """

    def __init__(self, width: int, height: int, backend: str | None = None) -> None:
        from scenes.render import open_gl_context

        self.width, self.height = int(width), int(height)
        self._ctx, self.backend = open_gl_context(8, 8, backend)
        gl = _gl()
        self._programs = {name: self._link(gl, src) for name, src in (
            ("base", _BASE), ("flame", _FLAME), ("smoke", _SMOKE),
            ("composite", _COMPOSITE))}  # fmt: skip
        self._current = "base"
        self._vao = gl.glGenVertexArrays(1)
        self._fbo = gl.glGenFramebuffers(1)
        self._color = gl.glGenTextures(1)
        gl.glBindTexture(gl.GL_TEXTURE_2D, self._color)
        gl.glTexImage2D(
            gl.GL_TEXTURE_2D, 0, gl.GL_RGBA32F, self.width, self.height, 0, gl.GL_RGBA,
            gl.GL_FLOAT, None,
        )  # fmt: skip
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self._fbo)
        gl.glFramebufferTexture2D(
            gl.GL_FRAMEBUFFER, gl.GL_COLOR_ATTACHMENT0, gl.GL_TEXTURE_2D, self._color, 0
        )
        if gl.glCheckFramebufferStatus(gl.GL_FRAMEBUFFER) != gl.GL_FRAMEBUFFER_COMPLETE:
            raise RuntimeError("radiance shader: the float framebuffer is incomplete")
        self._grid: tuple[int, int, int, int] | None = None  # (step, fbo, texture, unit)
        self._textures: dict[str, int] = {}
        self._units: dict[str, int] = {}
        self._samplers: dict[str, int] = {}
        self._static: set[str] = set()
        self._locations: dict[tuple[str, str], int] = {}

    # ----------------------------------------------------------------- GL plumbing
    @staticmethod
    def _link(gl, fragment: str) -> int:
        def compile_(kind, src):
            sh = gl.glCreateShader(kind)
            gl.glShaderSource(sh, src)
            gl.glCompileShader(sh)
            if not gl.glGetShaderiv(sh, gl.GL_COMPILE_STATUS):
                log = gl.glGetShaderInfoLog(sh).decode(errors="replace")
                raise RuntimeError(f"radiance shader: compile error:\n{log}")
            return sh

        prog = gl.glCreateProgram()
        gl.glAttachShader(prog, compile_(gl.GL_VERTEX_SHADER, _VERTEX))
        gl.glAttachShader(prog, compile_(gl.GL_FRAGMENT_SHADER, fragment))
        gl.glLinkProgram(prog)
        if not gl.glGetProgramiv(prog, gl.GL_LINK_STATUS):
            log = gl.glGetProgramInfoLog(prog).decode(errors="replace")
            raise RuntimeError(f"radiance shader: link error:\n{log}")
        return prog

    def _loc(self, name: str) -> int:
        key = (self._current, name)
        if key not in self._locations:
            self._locations[key] = _gl().glGetUniformLocation(self._programs[self._current], name)
        return self._locations[key]

    def use(self, program: str) -> None:
        """Make ``program`` (``"base"``, ``"flame"``, ``"smoke"``) current, its samplers set."""
        gl = _gl()
        self._current = program
        gl.glUseProgram(self._programs[program])
        for sampler, unit in self._samplers.items():
            loc = self._loc(sampler)
            if loc >= 0:
                gl.glUniform1i(loc, unit)

    def _texture(self, name: str, sampler: str, data, kind: str, *, static=False):
        """Upload ``data`` (its dtype and channels pick the format) and bind it to ``sampler``."""
        gl = _gl()
        if static and name in self._static:  # uploaded before: bind it again (data unused)
            unit = self._units[name]
            gl.glActiveTexture(gl.GL_TEXTURE0 + unit)
            gl.glBindTexture(self._target(kind), self._textures[name])
            self._samplers[sampler] = unit
            return
        if name not in self._textures:
            self._textures[name] = gl.glGenTextures(1)
            self._units[name] = len(self._units)
            if self._units[name] >= 16:
                raise RuntimeError("radiance shader: too many textures")
        unit = self._units[name]
        target = self._target(kind)
        gl.glActiveTexture(gl.GL_TEXTURE0 + unit)
        gl.glBindTexture(target, self._textures[name])
        if kind == "mip":  # a float32 (H, W, C) pyramid, level 0 first, filtered by hand
            self._upload_mip(target, data)
            self._samplers[sampler] = unit
            if static:
                self._static.add(name)
            return
        a = np.ascontiguousarray(data)
        chans = 1 if a.ndim == (1 if kind == "1d" else 2 if kind != "3d" else 3) else a.shape[-1]
        if a.dtype == np.float32:
            internal = {1: gl.GL_R32F, 2: gl.GL_RG32F, 3: gl.GL_RGB32F, 4: gl.GL_RGBA32F}[chans]
            fmt = {1: gl.GL_RED, 2: gl.GL_RG, 3: gl.GL_RGB, 4: gl.GL_RGBA}[chans]
            typ = gl.GL_FLOAT
        elif a.dtype == np.uint8:
            internal, fmt, typ = gl.GL_R8UI, gl.GL_RED_INTEGER, gl.GL_UNSIGNED_BYTE
        elif a.dtype == np.int32:
            internal, fmt, typ = gl.GL_R32I, gl.GL_RED_INTEGER, gl.GL_INT
        else:  # pragma: no cover - callers pass these types only
            raise TypeError(f"radiance shader: texture {name!r} of dtype {a.dtype}")
        gl.glPixelStorei(gl.GL_UNPACK_ALIGNMENT, 1)
        if kind == "1d":
            gl.glTexImage1D(
                target, 0, internal, a.shape[0], 0, fmt, typ, a.ctypes.data_as(ctypes.c_void_p)
            )
        elif kind == "3d":
            # numpy (nx, ny, nz, c) with x fastest in GL: pass the transposed layout
            nx, ny, nz = a.shape[:3]
            t = np.ascontiguousarray(np.transpose(a, (2, 1, 0, 3)))
            gl.glTexImage3D(
                target, 0, internal, nx, ny, nz, 0, fmt, typ, t.ctypes.data_as(ctypes.c_void_p)
            )
        else:
            gl.glTexImage2D(
                target, 0, internal, a.shape[1], a.shape[0], 0, fmt, typ,
                a.ctypes.data_as(ctypes.c_void_p),
            )  # fmt: skip
        filt = gl.GL_LINEAR if a.dtype == np.float32 and kind != "nearest" else gl.GL_NEAREST
        gl.glTexParameteri(target, gl.GL_TEXTURE_MIN_FILTER, filt)
        gl.glTexParameteri(target, gl.GL_TEXTURE_MAG_FILTER, filt)
        wrap = gl.GL_REPEAT if kind == "3d" else gl.GL_CLAMP_TO_EDGE
        for axis in (gl.GL_TEXTURE_WRAP_S, gl.GL_TEXTURE_WRAP_T, gl.GL_TEXTURE_WRAP_R):
            gl.glTexParameteri(target, axis, wrap)
        self._samplers[sampler] = unit
        if static:
            self._static.add(name)

    @staticmethod
    def _upload_mip(target: int, levels) -> None:
        """Upload an explicit RGB float pyramid; the shader picks and blends levels itself."""
        gl = _gl()
        gl.glPixelStorei(gl.GL_UNPACK_ALIGNMENT, 1)
        for i, level in enumerate(levels):
            a = np.ascontiguousarray(level, dtype=np.float32)
            gl.glTexImage2D(
                target, i, gl.GL_RGB32F, a.shape[1], a.shape[0], 0, gl.GL_RGB, gl.GL_FLOAT,
                a.ctypes.data_as(ctypes.c_void_p),
            )  # fmt: skip
        gl.glTexParameteri(target, gl.GL_TEXTURE_BASE_LEVEL, 0)
        gl.glTexParameteri(target, gl.GL_TEXTURE_MAX_LEVEL, len(levels) - 1)
        # within a level: bilinear (textureLod at an integer level reads that level alone)
        gl.glTexParameteri(target, gl.GL_TEXTURE_MIN_FILTER, gl.GL_LINEAR_MIPMAP_NEAREST)
        gl.glTexParameteri(target, gl.GL_TEXTURE_MAG_FILTER, gl.GL_LINEAR)
        for axis in (gl.GL_TEXTURE_WRAP_S, gl.GL_TEXTURE_WRAP_T):
            gl.glTexParameteri(target, axis, gl.GL_CLAMP_TO_EDGE)

    @staticmethod
    def _target(kind: str) -> int:
        gl = _gl()
        return {"1d": gl.GL_TEXTURE_1D, "3d": gl.GL_TEXTURE_3D}.get(kind, gl.GL_TEXTURE_2D)

    def set_uniforms(self, values: dict[str, object]) -> None:
        """Set scalars, vectors, matrices and arrays by their GLSL names (current program)."""
        gl = _gl()
        for name, v in values.items():
            loc = self._loc(name)
            if loc < 0 or v is None:
                continue  # not used by this program, or set by a typed setter
            if isinstance(v, int | np.integer) and not isinstance(v, bool):
                gl.glUniform1i(loc, int(v))
                continue
            a = np.asarray(v, dtype=np.float32)
            if a.ndim == 0:
                gl.glUniform1f(loc, float(a))
            elif a.shape == (3, 3):
                gl.glUniformMatrix3fv(loc, 1, gl.GL_TRUE, a)
            elif a.ndim == 1 and a.size in (2, 3, 4):
                {2: gl.glUniform2f, 3: gl.glUniform3f, 4: gl.glUniform4f}[a.size](loc, *a.tolist())
            elif a.ndim == 1 and a.size > 4:  # float[]
                gl.glUniform1fv(loc, a.size, a)
            elif a.ndim == 2 and a.shape[1] in (3, 4):
                fn = gl.glUniform3fv if a.shape[1] == 3 else gl.glUniform4fv
                fn(loc, a.shape[0], a.ravel())
            else:  # pragma: no cover - the pass passes these shapes only
                raise ValueError(f"radiance shader: uniform {name!r} of shape {a.shape}")

    def set_ivec3(self, name: str, values) -> None:
        """Set an ``ivec3`` uniform."""
        loc = self._loc(name)
        if loc >= 0:
            _gl().glUniform3i(loc, *(int(v) for v in values))

    def set_int_array(self, name: str, values) -> None:
        """Set an ``int[]`` uniform."""
        loc = self._loc(name)
        if loc >= 0:
            _gl().glUniform1iv(loc, len(values), np.asarray(values, dtype=np.int32))

    # ----------------------------------------------------------------- a frame
    def begin(self) -> None:
        """Make the context current (before textures and uniforms)."""
        self._ctx.make_current()

    def texture(self, name, sampler, data, kind="2d", *, static=False) -> None:
        """Upload (or, static, reuse) a texture for ``sampler`` (see :meth:`_texture`)."""
        self._texture(name, sampler, data, kind, static=static)

    def draw(self, rect: tuple[int, int, int, int] | None = None, *, blend: str | None = None):
        """Run the current program over the image, or only over ``rect`` = (r0, r1, c0, c1).

        ``blend``: composite the volume passes' dual-source output over what is there, the
        colour as ``src + dst * src1``; the alpha (the flames' visible opacity) as the larger
        of the two (``"max"``: a flame pass) or as ``dst * src1`` (``"multiply"``: the smoke
        in front dims it).
        """
        gl = _gl()
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self._fbo)
        gl.glViewport(0, 0, self.width, self.height)
        gl.glDisable(gl.GL_DEPTH_TEST)
        if rect is None:
            gl.glDisable(gl.GL_SCISSOR_TEST)
        else:
            r0, r1, c0, c1 = rect
            gl.glEnable(gl.GL_SCISSOR_TEST)
            gl.glScissor(c0, self.height - r1, c1 - c0, r1 - r0)  # GL rows run bottom-up
        if blend == "max":
            gl.glEnable(gl.GL_BLEND)
            gl.glBlendEquationSeparate(gl.GL_FUNC_ADD, gl.GL_MAX)
            gl.glBlendFuncSeparate(gl.GL_ONE, gl.GL_SRC1_COLOR, gl.GL_ONE, gl.GL_ONE)
        elif blend == "multiply":
            gl.glEnable(gl.GL_BLEND)
            gl.glBlendEquation(gl.GL_FUNC_ADD)
            gl.glBlendFuncSeparate(gl.GL_ONE, gl.GL_SRC1_COLOR, gl.GL_ZERO, gl.GL_SRC1_ALPHA)
        elif blend is not None:  # pragma: no cover - the pass passes these only
            raise ValueError(f"radiance shader: blend {blend!r}")
        else:
            gl.glDisable(gl.GL_BLEND)
        gl.glBindVertexArray(self._vao)
        gl.glDrawArrays(gl.GL_TRIANGLES, 0, 3)
        gl.glDisable(gl.GL_SCISSOR_TEST)
        gl.glDisable(gl.GL_BLEND)

    def smoke_grid(self, step: int, passes) -> None:
        """Trace the smoke on a grid of ``step``-pixel blocks, then composite it over the image.

        ``passes``: for each fire to draw, its image rectangle ``(r0, r1, c0, c1)`` and a
        callable that sets its uniforms (the smoke program is current). The coarse buffer
        starts at (0, 0, 0, 1) and accumulates the fires by dual-source blending, each over its
        rectangle's blocks only; the composite pass lays it over the image bilinearly.
        """
        gl = _gl()
        wc = -(-self.width // step)
        hc = -(-self.height // step)
        if self._grid is None or self._grid[0] != step:
            fbo = gl.glGenFramebuffers(1)
            tex = gl.glGenTextures(1)
            unit = len(self._units)
            self._units["_smoke_grid"] = unit
            gl.glActiveTexture(gl.GL_TEXTURE0 + unit)
            gl.glBindTexture(gl.GL_TEXTURE_2D, tex)
            gl.glTexImage2D(
                gl.GL_TEXTURE_2D, 0, gl.GL_RGBA32F, wc, hc, 0, gl.GL_RGBA, gl.GL_FLOAT, None
            )
            for par, val in (
                (gl.GL_TEXTURE_MIN_FILTER, gl.GL_LINEAR),
                (gl.GL_TEXTURE_MAG_FILTER, gl.GL_LINEAR),
                (gl.GL_TEXTURE_WRAP_S, gl.GL_CLAMP_TO_EDGE),
                (gl.GL_TEXTURE_WRAP_T, gl.GL_CLAMP_TO_EDGE),
            ):
                gl.glTexParameteri(gl.GL_TEXTURE_2D, par, val)
            gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, fbo)
            gl.glFramebufferTexture2D(
                gl.GL_FRAMEBUFFER, gl.GL_COLOR_ATTACHMENT0, gl.GL_TEXTURE_2D, tex, 0
            )
            self._grid = (step, fbo, tex, unit)
        _, fbo, tex, unit = self._grid
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, fbo)
        gl.glViewport(0, 0, wc, hc)
        gl.glClearColor(0.0, 0.0, 0.0, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT)
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendEquation(gl.GL_FUNC_ADD)
        gl.glBlendFuncSeparate(gl.GL_ONE, gl.GL_SRC1_COLOR, gl.GL_ZERO, gl.GL_SRC1_ALPHA)
        gl.glBindVertexArray(self._vao)
        gl.glEnable(gl.GL_SCISSOR_TEST)
        for (r0, r1, c0, c1), set_fire in passes:
            r0c, c0c = r0 // step, c0 // step
            r1c, c1c = -(-r1 // step), -(-c1 // step)
            gl.glScissor(c0c, hc - r1c, c1c - c0c, r1c - r0c)
            set_fire()
            gl.glDrawArrays(gl.GL_TRIANGLES, 0, 3)
        gl.glDisable(gl.GL_SCISSOR_TEST)
        gl.glDisable(gl.GL_BLEND)
        # composite over the full-resolution image
        self.use("composite")
        gl.glActiveTexture(gl.GL_TEXTURE0 + unit)
        gl.glBindTexture(gl.GL_TEXTURE_2D, tex)
        gl.glUniform1i(self._loc("t_smoke_grid"), unit)
        self.set_uniforms({"W": self.width, "H": self.height, "grid_step": step})
        self.draw(blend="multiply")

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """``(radiance (H, W, 3), opacity (H, W))`` float32, row 0 at the top (waits for GL)."""
        gl = _gl()
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self._fbo)
        out = np.empty((self.height, self.width, 4), np.float32)
        gl.glReadPixels(
            0, 0, self.width, self.height, gl.GL_RGBA, gl.GL_FLOAT,
            out.ctypes.data_as(ctypes.c_void_p),
        )  # fmt: skip
        out = np.flipud(out)
        return np.ascontiguousarray(out[..., :3]), np.ascontiguousarray(out[..., 3])

    def close(self) -> None:
        """Free the context."""
        if self._ctx is not None:
            self._ctx.free()
            self._ctx = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass
