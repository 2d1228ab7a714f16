// Windows (the WINDOW variant of pbr.glsl; rastergen.render.windows is the Python side):
// the room behind each pane by interior mapping (van Dongen 2008), and the block around
// the building mirrored in the glass from an environment map marched as a distance
// impostor.
//
// Interior mapping: a pane fragment knows its point (x, y) in the wall panel it sits in
// (metres along the facade and up: SceneMesh.room) and the panel's width and height. The
// room is the box behind the panel, [0, W] x [0, H] x [0, D], D reaching the next column
// line inward (the cell of the structural grid, SceneMesh.room);
// the view ray is followed from the glass (depth 0) to the first of a curtain or blind
// layer just behind the glass, a furniture card in the room, or the room's walls, floor
// or ceiling. The finishes (walls, floor) are drawn from the cell's id, what stands at
// the window (curtains, furniture, a door or picture) from the pane's instance id, with
// an integer hash, so a room looks the same through each of its windows, in every frame
// and every run, and the label pass never sees any of it (a pane keeps its labels).
//
// Environment: the block without the inspected building, rendered once per scene and sun
// into six 90-degree faces (rastergen.render.windows.ENV_FACES: each face's camera looks
// along forward with image rows along down), uploaded as cube maps: linear radiance,
// and in a cube map beside it the distance from the capture point of the surface each
// texel shows (the sky: ENV_SKY, far beyond any march). A mirrored ray is marched
// through it (Szirmay-Kalos et al. 2005, distance impostors): a point on the ray lies
// in front of the block while it is nearer the capture point than what the map shows
// in its direction; the first of ENV_MARCH_STEPS points (evenly spaced along the chord
// their directions draw on the map, out to ENV_MARCH_REACH times the glass's distance
// from the capture point) that lies beyond brackets the hit, and two secant steps
// refine it. So the facades across the street sit where they stand, and a ray over a
// roof sees the sky beyond it. What the capture point cannot see (the far side of a
// thin wall that the ray crosses near its top) the march can miss.

// the share of the daylight on the facade that lights a room's surfaces (set against
// the path tracer's rooms behind thin clear glass: tests/render/test_cycles.py), and a
// curtain or blind just behind the glass (GLASS_TRANSMISSION, CURTAIN_DEPTH and
// NET_COVER are #defines the loader generates from rastergen.constants)
const float ROOM_LIGHT = 0.05;
const float CURTAIN_LIGHT = 0.35;

// six faces, ENV_SIZE square each, as cube maps (rastergen.render.windows.cube_faces:
// a lookup along d sees what the capture saw along d; seamless): linear radiance
// (u_env), and the distance (metres) from the capture point of what each texel shows
// (u_env_distance). The GL's cube lookup selects the face and its texel itself: on
// llvmpipe cheaper than the face arithmetic written out in GLSL
uniform samplerCube u_env;
uniform samplerCube u_env_distance;
uniform vec3 u_env_centre;    // the capture point

vec3 env_face(vec3 d) { return textureLod(u_env, d, 0.0).rgb; }

// how far from the capture point lies what the map shows in direction x
float env_distance(vec3 x) { return textureLod(u_env_distance, x, 0.0).r; }

// how far beyond what the map shows in its direction the point c + x lies (< 0: in front)
float env_beyond(vec3 x) { return length(x) - env_distance(x); }

// radiance mirrored along the unit ray r from the point p
vec3 environment(vec3 p, vec3 r) {
    vec3 q = p - u_env_centre;
    float near = max(length(q), 0.5);
    // the point whose direction from the capture point is the chord's share s of the
    // way from q's to r's lies t = |q| s / (1 - s) along the ray: even steps in s visit
    // the map's texels along the chord evenly (Szirmay-Kalos et al.'s linear search)
    float s_far = ENV_MARCH_REACH / (1.0 + ENV_MARCH_REACH);
    float d0 = env_distance(q);  // what the map shows at the march's last point
    float t0 = 0.0, f0 = length(q) - d0;
    float t1 = 0.0, f1 = f0;
    for (int i = 1; i <= ENV_MARCH_STEPS; ++i) {
        float s = s_far * float(i) / float(ENV_MARCH_STEPS);
        t1 = near * s / (1.0 - s);
        vec3 x1 = q + t1 * r;
        float d1 = env_distance(x1);
        f1 = length(x1) - d1;
        if (f1 > 0.0) break;
        // what the map shows jumped away between the two points (they passed a
        // silhouette): the ray may have gone through the near surface between them,
        // its points behind it hidden from the capture point by little; one more point,
        // just beyond that surface's distance (a sphere around the capture point)
        if (d1 > 1.3 * d0) {
            float b = dot(q, r), reach = 1.02 * d0 + 0.3;
            float tx = -b + sqrt(max(b * b - dot(q, q) + reach * reach, 0.0));
            float fx = env_beyond(q + tx * r);
            if (tx > t0 && tx < t1 && fx > 0.0) {
                t1 = tx;
                f1 = fx;
                break;
            }
        }
        t0 = t1;
        f0 = f1;
        d0 = d1;
    }
    if (f1 <= 0.0) {
        // nothing crossed within reach: what the map shows along r if it lies farther
        // (its parallax is small there), else the sky above (the ray passed over what
        // stands nearer) and the map's far ground below
        return r.z > 0.0 && env_distance(r) < t1 ? sky_radiance(r) : env_face(r);
    }
    if (f0 > 0.0) return env_face(q + t1 * r);  // behind something at once
    for (int j = 0; j < 2; ++j) {  // secant steps: the crossing stays bracketed
        float t = t0 + (t1 - t0) * f0 / (f0 - f1);
        float f = env_beyond(q + t * r);
        if (f > 0.0) {
            t1 = t;
            f1 = f;
        } else {
            t0 = t;
            f0 = f;
        }
    }
    return env_face(q + (t0 + (t1 - t0) * f0 / (f0 - f1)) * r);
}

// integer hash (Wellons' lowbias32): the same bits on every GL
uint window_hash(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

// the k-th uniform number in [0, 1) of a window
float window_random(uint seed, uint k) {
    return float(window_hash(seed * 0x9E3779B9u + k * 0x85EBCA6Bu + 0x165667B1u) >> 8)
        / 16777216.0;
}

vec3 pick3(float r, vec3 a, vec3 b, vec3 c) { return r < 0.333 ? a : (r < 0.667 ? b : c); }

// darker towards the room's edges and corners (the light a corner does not get)
float room_corner(vec2 e) {
    return mix(0.55, 1.0, smoothstep(0.0, 0.45, min(e.x, e.y)));
}

// linear radiance seen through the glass: room.xy the point in the panel, room.zw the
// panel's size, cell its depth and cell id; n the pane's outward normal, d the view ray (unit), light the radiance
// scale of the daylight entering (sky and sun irradiance on the facade / pi)
vec3 interior(vec4 room, vec2 cell, vec3 n, vec3 d, uint seed, vec3 light) {
    vec3 along = normalize(cross(vec3(0.0, 0.0, 1.0), n));
    vec3 dl = vec3(dot(d, along), d.z, -dot(d, n));  // along, up, inward
    if (dl.z < 1e-3) return vec3(0.0);
    float W = room.z, H = room.w;
    float D = cell.x;
    uint room_seed = uint(cell.y + 0.5) * 0x632BE5ABu;  // the cell's finishes
    vec3 p = vec3(clamp(room.xy, vec2(0.0), vec2(W, H)), 0.0);
    vec3 dir = vec3(
        abs(dl.x) > 1e-5 ? dl.x : 1e-5, abs(dl.y) > 1e-5 ? dl.y : 1e-5, dl.z);
    vec3 t3 = (vec3(dir.x > 0.0 ? W : 0.0, dir.y > 0.0 ? H : 0.0, D) - p) / dir;
    float t = min(min(t3.x, t3.y), t3.z);
    vec3 h = p + t * dir;

    // the room's finishes
    vec3 wall = pick3(window_random(room_seed, 1u), vec3(0.62, 0.58, 0.50),
        vec3(0.50, 0.52, 0.52), vec3(0.56, 0.45, 0.34));
    float fr = window_random(room_seed, 2u);
    vec3 floor_c = pick3(fr, vec3(0.26, 0.14, 0.07), vec3(0.32, 0.31, 0.29),
        vec3(0.20, 0.16, 0.15));
    vec3 albedo;
    float shade;
    if (t == t3.z) {  // the back wall, with a door or a picture on it
        albedo = wall;
        shade = 0.55;
        float dx = window_random(seed, 3u) * max(W - 1.0, 0.0);
        float kind = window_random(seed, 4u);
        if (kind < 0.35 && h.x > dx && h.x < dx + 0.9 && h.y < 2.05)
            albedo = vec3(0.22, 0.13, 0.07);
        else if (kind > 0.6 && h.x > dx && h.x < dx + 0.8 && h.y > 1.2 && h.y < 1.75)
            albedo = vec3(0.15 + 0.5 * window_random(seed, 5u), 0.2, 0.3);
        albedo *= room_corner(vec2(min(h.x, W - h.x), min(h.y, H - h.y)));
    } else if (t == t3.y && dir.y < 0.0) {  // the floor: planks, tiles or carpet
        float grain = fr < 0.333 ? 0.85 + 0.3 * window_random(
            window_hash(room_seed + uint(floor(h.x / 0.14))), 6u)
            : (fr < 0.667 ? (min(fract(h.x / 0.6), fract(h.z / 0.6)) < 0.02 ? 0.6 : 1.0)
                : 1.0);
        albedo = floor_c * grain * room_corner(vec2(min(h.x, W - h.x), D - h.z));
        shade = 1.0 / (1.0 + 0.35 * h.z);
    } else if (t == t3.y) {  // the ceiling
        albedo = vec3(0.70) * room_corner(vec2(min(h.x, W - h.x), D - h.z));
        shade = 0.45 / (1.0 + 0.25 * h.z);
    } else {  // a side wall, with its skirting board
        albedo = (h.y < 0.08 ? vec3(0.35) : wall)
            * room_corner(vec2(min(h.y, H - h.y), D - h.z));
        shade = 0.75 / (1.0 + 0.3 * h.z);
    }

    // a furniture card across part of the room: a low piece (sofa, desk) or a tall one
    // (wardrobe, shelves)
    float zf = D * mix(0.5, 0.8, window_random(seed, 7u));
    float tf = zf / dir.z;
    if (tf < t && window_random(seed, 8u) < 0.75) {
        vec3 f = p + tf * dir;
        float f0 = window_random(seed, 9u) * W * 0.6;
        float f1 = f0 + W * mix(0.25, 0.5, window_random(seed, 10u));
        bool tall = window_random(seed, 11u) < 0.4;
        float fh = tall ? mix(1.7, 2.1, window_random(seed, 12u))
            : mix(0.7, 0.95, window_random(seed, 12u));
        if (f.x > f0 && f.x < f1 && f.y < fh) {
            vec3 wood = pick3(window_random(seed, 13u), vec3(0.18, 0.10, 0.05),
                vec3(0.45, 0.40, 0.33), vec3(0.12, 0.14, 0.18));
            float line = tall && fract(f.y / 0.38) < 0.05 ? 0.5 : 1.0;
            albedo = wood * line * (f.y > fh - 0.03 ? 1.3 : 1.0);
            shade = 0.8 / (1.0 + 0.35 * zf);
            t = tf;
        }
    }
    vec3 radiance = albedo * shade * light * ROOM_LIGHT;

    // a layer just behind the glass: side curtains, a blind let down, a net curtain
    float tc = CURTAIN_DEPTH / dir.z;
    vec3 c = p + tc * dir;
    float kind = window_random(seed, 14u);
    vec3 cloth = pick3(window_random(seed, 15u), vec3(0.55, 0.50, 0.42),
        vec3(0.40, 0.12, 0.10), vec3(0.25, 0.30, 0.42));
    float folds = 0.8 + 0.2 * sin(c.x * 52.0);
    if (kind < 0.35) {
        float cl = W * mix(0.08, 0.3, window_random(seed, 16u));
        float cr = W * mix(0.08, 0.3, window_random(seed, 17u));
        if (c.x < cl || c.x > W - cr) radiance = cloth * folds * light * CURTAIN_LIGHT;
    } else if (kind < 0.6) {
        float bottom = H * mix(0.35, 1.0, window_random(seed, 18u));
        if (c.y > bottom)
            radiance = vec3(0.62, 0.60, 0.55) * (fract(c.y / 0.05) < 0.12 ? 0.55 : 1.0)
                * light * CURTAIN_LIGHT;
    } else if (kind < 0.75) {
        radiance = mix(radiance, vec3(0.75) * folds * light * CURTAIN_LIGHT, NET_COVER);
    }
    return radiance;
}
