// Direct3D 9 fixed-function lighting (docs/d3d9-lighting.md), in view space.
//
// One source serves both kinds of variant. A specialised variant gets its state as #defines from the
// variant key (app/plan/variants.py), so every `if` below on a state folds to a constant and the light list
// is unrolled into exactly the calls its lights need (the lights that reach the draw, by type). The uber
// variant (UBER 1) reads the same states from the Draw block and loops over all eight lights with
// runtime branches.
//
// Values come in two std140 uniform blocks, written by the renderer only when they change: Lights (the
// lights that reach the draw, in slot order) and Draw (transforms, material, D3DRS_AMBIENT and what is
// constant per draw, such as Ce + Ca·Ga). Their declarations, struct Light and LIGHT_SLOTS (8) come
// before this file, generated from the one table of their layout (app/gl/blocks.py). A specialised
// per-pixel fragment stage may read its lights' values from flat varyings instead (LIGHT0..LIGHT7,
// defined by app/gl/variants.py): the same values, passed through unchanged by the vertex stage.

#define LIGHT_DIRECTIONAL 0
#define LIGHT_POINT 1
#define LIGHT_SPOT 2
#define SOURCE_MATERIAL 0
#define SOURCE_COLOR1 1
#define SOURCE_COLOR2 2

#if UBER
#define STATE_LIGHTING (u_lighting != 0)
#define STATE_SPECULAR (u_specular != 0)
#define STATE_REFLECT (u_reflect != 0)
#define STATE_LOCALVIEWER (u_localviewer != 0)
#define STATE_NORMALIZE (u_normalizenormals != 0)
#define STATE_HAS_NORMAL (u_has_normal != 0)
#define SOURCES u_sources
#else
#define STATE_LIGHTING bool(LIGHTING)
#define STATE_SPECULAR bool(SPECULARENABLE)
#define STATE_REFLECT bool(SPECULAR_REFLECT)
#define STATE_LOCALVIEWER bool(LOCALVIEWER)
#define STATE_NORMALIZE bool(NORMALIZENORMALS)
#define STATE_HAS_NORMAL bool(FVF_NORMAL)
#define SOURCES ivec4(DIFFUSE_SOURCE, SPECULAR_SOURCE, AMBIENT_SOURCE, EMISSIVE_SOURCE)
#endif

// Where the values are read: the blocks, unless a per-pixel variant builds them from flat varyings and
// constants (app/gl/variants.py: per_pixel_values).
#ifndef MAT_DIFFUSE
#define MAT_DIFFUSE u_mat_diffuse
#endif
#ifndef MAT_SPECULAR
#define MAT_SPECULAR u_mat_specular
#endif
#ifndef MAT_AMBIENT
#define MAT_AMBIENT u_mat_ambient
#endif
#ifndef MAT_EMISSIVE
#define MAT_EMISSIVE u_mat_emissive
#endif
#ifndef GLOBAL_AMBIENT
#define GLOBAL_AMBIENT u_global_ambient
#endif
#ifndef BASE_COLOR
#define BASE_COLOR u_base_color
#endif
#ifndef MAT_POWER
#define MAT_POWER u_mat_power
#endif
#ifndef LIGHT0
#define LIGHT0 u_light[0]
#endif
#ifndef LIGHT1
#define LIGHT1 u_light[1]
#endif
#ifndef LIGHT2
#define LIGHT2 u_light[2]
#endif
#ifndef LIGHT3
#define LIGHT3 u_light[3]
#endif
#ifndef LIGHT4
#define LIGHT4 u_light[4]
#endif
#ifndef LIGHT5
#define LIGHT5 u_light[5]
#endif
#ifndef LIGHT6
#define LIGHT6 u_light[6]
#endif
#ifndef LIGHT7
#define LIGHT7 u_light[7]
#endif

struct Sums { vec3 ambient; vec3 diffuse; vec3 specular; };

// No NaN can reach a pixel, by construction. D3D9 treats 0·x as 0 even for x = inf (its legacy
// multiply), where IEEE gives NaN; the same saturated result comes from keeping every value finite:
// every input is finite (the loader checks), every factor that can blow up (1/Atten, pow) and every
// product and sum of the light loop is bounded to ±FLT_MAX, and a product of two finite values is never
// NaN. Then 0·FLT_MAX = 0, and anything that large saturates as inf would.
#define D3D_FLT_MAX 3.402823466e+38
float finite_rcp(float x) { return x > 0.0 ? min(1.0 / x, D3D_FLT_MAX) : D3D_FLT_MAX; }
float finite_pow(float x, float y) { return min(pow(x, y), D3D_FLT_MAX); }
vec3 bounded3(vec3 v) { return clamp(v, vec3(-D3D_FLT_MAX), vec3(D3D_FLT_MAX)); }
#if GUARDS
float finite1(float v) { return clamp(v, -D3D_FLT_MAX, D3D_FLT_MAX); }
vec3 finite3(vec3 v) { return bounded3(v); }
#else
// GUARDS 0: the CPU proved for this draw and these values that no product or sum of the light loop can
// come near ±FLT_MAX (app/plan/variants.py, light_sums_bounded), so every clamp here would return its
// argument unchanged: the variant leaves them out, and the bits are the same.
float finite1(float v) { return v; }
vec3 finite3(vec3 v) { return v; }
#endif

vec4 material_color(int source, vec4 material, vec4 color1, vec4 color2)
{
    return source == SOURCE_COLOR1 ? color1 : (source == SOURCE_COLOR2 ? color2 : material);
}

// One light's contribution given its direction L (unit, towards the light) and Atten·Spot. E, the unit
// vector towards the eye, is the same for every light: d3d_lighting computes it once.
void add_light(Light l, vec3 N, vec3 E, vec3 L, float scale, inout Sums s)
{
    s.ambient = finite3(s.ambient + finite3(l.ambient.rgb * scale));
    if (!STATE_HAS_NORMAL) return;                 // N = 0: no diffuse, no specular
    float NdotL = finite1(dot(N, L));              // |N| > 1 is allowed (NORMALIZENORMALS off)
    s.diffuse = finite3(s.diffuse + finite3(l.diffuse.rgb * finite1(max(NdotL, 0.0) * scale)));
    if (!STATE_SPECULAR || !(NdotL > 0.0)) return;
    float factor;
    if (STATE_REFLECT) {                            // the lecture's Phong form: (E·R)^Power
        vec3 R = 2.0 * NdotL * N - L;
        float EdotR = dot(E, R);
        if (!(EdotR > 0.0)) return;
        factor = MAT_POWER == 0.0 ? 1.0 : finite_pow(EdotR, MAT_POWER);
    } else {                                        // D3D9: (N·H)^Power, H halfway between L and E
        vec3 H = L + E;
        float dH = length(H);
        if (!(dH > 0.0)) return;                    // light exactly opposite the eye: H undefined
        float NdotH = dot(N, H) / dH;
        if (!(NdotH > 0.0)) return;
        factor = MAT_POWER == 0.0 ? 1.0 : finite_pow(NdotH, MAT_POWER);
    }
    s.specular = finite3(s.specular + finite3(l.specular.rgb * finite1(factor * scale)));
}

void directional_light(Light l, vec3 P, vec3 N, vec3 E, inout Sums s)
{
    add_light(l, N, E, -l.direction.xyz, 1.0, s);
}

// Point and spot: direction and distance attenuation with Range as a hard cut.
float distance_attenuation(Light l, vec3 P, out vec3 L)
{
    vec3 delta = finite3(l.position.xyz - P);
    float d = length(delta);
    L = d > 0.0 ? delta * (1.0 / d) : vec3(0.0);   // a light exactly at the vertex lights no N·L
    if (d > l.position.w) return 0.0;               // beyond Range
    vec3 a = l.attenuation.xyz;
    return finite_rcp(a.x + a.y * d + a.z * d * d);  // a light on the vertex with a0 = 0: 1/0
}

void point_light(Light l, vec3 P, vec3 N, vec3 E, inout Sums s)
{
    vec3 L;
    float atten = distance_attenuation(l, P, L);
    if (atten > 0.0) add_light(l, N, E, L, atten, s);
}

void spot_light(Light l, vec3 P, vec3 N, vec3 E, inout Sums s)
{
    vec3 L;
    float atten = distance_attenuation(l, P, L);
    if (!(atten > 0.0)) return;
    float rho = dot(-L, l.direction.xyz);
    vec2 cone = l.cone.xy;                          // cos(theta/2) >= cos(phi/2)
    float falloff = l.direction.w;
    float spot;
    if (rho > cone.x) spot = 1.0;
    else if (rho <= cone.y) spot = 0.0;             // also theta == phi: a hard edge, no 0/0
    else if (falloff == 0.0) spot = 1.0;            // x^0 = 1, also at x = 0 (GLSL's pow(0, 0) is undefined)
    else spot = finite_pow((rho - cone.y) / (cone.x - cone.y), falloff);
    if (spot > 0.0) add_light(l, N, E, L, atten * spot, s);
}

// colour0 and colour1 of one vertex (or fragment, for perpixel) as D3D9 computes them, saturated.
void d3d_lighting(vec3 P, vec3 N, vec4 vdiffuse, vec4 vspecular, out vec4 color0, out vec4 color1)
{
    if (!STATE_LIGHTING) {
        color0 = vdiffuse;
        color1 = vspecular;
        return;
    }
    N = finite3(N);                                 // normal·M can overflow for a huge normal
    if (STATE_NORMALIZE) {
        float len = length(N);
        N = len > 0.0 ? N / len : vec3(0.0);        // normalize(vec3(0)) would be NaN; len = inf gives 0
    }
    // Towards the eye: the eye sits at the view-space origin (LOCALVIEWER) or infinitely far down -z.
    vec3 E = vec3(0.0, 0.0, -1.0);
    if (STATE_SPECULAR && STATE_LOCALVIEWER) {
        float dP = length(P);
        E = dP > 0.0 ? -P / dP : vec3(0.0);
    }
    Sums s = Sums(vec3(0.0), vec3(0.0), vec3(0.0));
#if UBER
    for (int i = 0; i < LIGHT_SLOTS; ++i) {
        if (i >= u_light_count) break;
        int type = u_light_type[i / 4][i % 4];
        if (type == LIGHT_DIRECTIONAL) directional_light(u_light[i], P, N, E, s);
        else if (type == LIGHT_POINT) point_light(u_light[i], P, N, E, s);
        else spot_light(u_light[i], P, N, E, s);
    }
#else
    LIGHT_CALLS
#endif
    ivec4 src = SOURCES;
    vec4 Cd = material_color(src.x, MAT_DIFFUSE, vdiffuse, vspecular);
    vec4 Cs = material_color(src.y, MAT_SPECULAR, vdiffuse, vspecular);
    vec4 Ca = material_color(src.z, MAT_AMBIENT, vdiffuse, vspecular);
    // Ce + Ca·Ga is constant per draw when both come from the material: folded on the CPU.
    vec3 base = src.z == SOURCE_MATERIAL && src.w == SOURCE_MATERIAL ? BASE_COLOR.rgb
              : material_color(src.w, MAT_EMISSIVE, vdiffuse, vspecular).rgb + Ca.rgb * GLOBAL_AMBIENT.rgb;
    vec3 rgb = finite3(base + finite3(Ca.rgb * s.ambient) + finite3(Cd.rgb * s.diffuse));
    color0 = clamp(vec4(rgb, Cd.a), 0.0, 1.0);
    // colour1.a is the specular source's own alpha: the lights' Specular.a plays no part.
    color1 = STATE_SPECULAR ? clamp(vec4(finite3(Cs.rgb * s.specular), Cs.a), 0.0, 1.0) : vspecular;
}
