// Direct3D 9 fixed-function lighting (../shared/spec/d3d9-lighting.md), in view space.
//
// One source serves both kinds of variant. A specialised variant gets its state as #defines from the
// variant key (app/variants.py), so every `if` below on a state folds to a constant and the light list
// is unrolled into exactly the calls its lights need. The uber variant (UBER 1) reads the same states
// from uniforms and loops over all eight lights with runtime branches.

#define LIGHT_DIRECTIONAL 0
#define LIGHT_POINT 1
#define LIGHT_SPOT 2
#define SOURCE_MATERIAL 0
#define SOURCE_COLOR1 1
#define SOURCE_COLOR2 2

// D3DMATERIAL9 and D3DRS_AMBIENT (as a colour).
uniform vec4 u_mat_diffuse;
uniform vec4 u_mat_ambient;
uniform vec4 u_mat_specular;
uniform vec4 u_mat_emissive;
uniform float u_mat_power;
uniform vec4 u_global_ambient;

// The enabled D3DLIGHT9s in index order, moved to view space on the CPU (float64, then float32).
uniform vec4 u_light_diffuse[8];
uniform vec4 u_light_specular[8];
uniform vec4 u_light_ambient[8];
uniform vec3 u_light_position[8];    // view space
uniform vec3 u_light_direction[8];   // view space, unit length: where the light points
uniform float u_light_range[8];
uniform vec3 u_light_attenuation[8]; // attenuation0, 1, 2
uniform vec3 u_light_spot[8];        // cos(theta/2), cos(phi/2), falloff

#if UBER
uniform int u_light_count;
uniform int u_light_type[8];
uniform bool u_lighting;
uniform bool u_specular;
uniform bool u_reflect;
uniform bool u_localviewer;
uniform bool u_normalizenormals;
uniform bool u_has_normal;
uniform ivec4 u_sources;             // diffuse, specular, ambient, emissive material sources
#define STATE_LIGHTING u_lighting
#define STATE_SPECULAR u_specular
#define STATE_REFLECT u_reflect
#define STATE_LOCALVIEWER u_localviewer
#define STATE_NORMALIZE u_normalizenormals
#define STATE_HAS_NORMAL u_has_normal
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

struct Sums { vec3 ambient; vec3 diffuse; vec3 specular; };

// No NaN can reach a pixel, by construction. D3D9 treats 0·x as 0 even for x = inf (its legacy
// multiply), where IEEE gives NaN; the same saturated result comes from keeping every value finite:
// every input is finite (the loader checks), every factor that can blow up (1/Atten, pow) and every
// product and sum of the light loop is bounded to ±FLT_MAX, and a product of two finite values is never
// NaN. Then 0·FLT_MAX = 0, and anything that large saturates as inf would.
#define D3D_FLT_MAX 3.402823466e+38
float finite_rcp(float x) { return x > 0.0 ? min(1.0 / x, D3D_FLT_MAX) : D3D_FLT_MAX; }
float finite_pow(float x, float y) { return min(pow(x, y), D3D_FLT_MAX); }
float finite1(float v) { return clamp(v, -D3D_FLT_MAX, D3D_FLT_MAX); }
vec3 finite3(vec3 v) { return clamp(v, vec3(-D3D_FLT_MAX), vec3(D3D_FLT_MAX)); }

vec4 material_color(int source, vec4 material, vec4 color1, vec4 color2)
{
    return source == SOURCE_COLOR1 ? color1 : (source == SOURCE_COLOR2 ? color2 : material);
}

// One light's contribution given its direction L (unit, towards the light) and Atten·Spot.
void add_light(int i, vec3 P, vec3 N, vec3 L, float scale, inout Sums s)
{
    s.ambient = finite3(s.ambient + finite3(u_light_ambient[i].rgb * scale));
    if (!STATE_HAS_NORMAL) return;                 // N = 0: no diffuse, no specular
    float NdotL = finite1(dot(N, L));              // |N| > 1 is allowed (NORMALIZENORMALS off)
    s.diffuse = finite3(s.diffuse + finite3(u_light_diffuse[i].rgb * finite1(max(NdotL, 0.0) * scale)));
    if (!STATE_SPECULAR || !(NdotL > 0.0)) return;
    // Towards the eye: the eye sits at the view-space origin (LOCALVIEWER) or infinitely far down -z.
    vec3 E = vec3(0.0, 0.0, -1.0);
    if (STATE_LOCALVIEWER) {
        float dP = length(P);
        E = dP > 0.0 ? -P / dP : vec3(0.0);
    }
    float factor;
    if (STATE_REFLECT) {                            // the lecture's Phong form: (E·R)^Power
        vec3 R = 2.0 * NdotL * N - L;
        float EdotR = dot(E, R);
        if (!(EdotR > 0.0)) return;
        factor = u_mat_power == 0.0 ? 1.0 : finite_pow(EdotR, u_mat_power);
    } else {                                        // D3D9: (N·H)^Power, H halfway between L and E
        vec3 H = L + E;
        float dH = length(H);
        if (!(dH > 0.0)) return;                    // light exactly opposite the eye: H undefined
        float NdotH = dot(N, H / dH);
        if (!(NdotH > 0.0)) return;
        factor = u_mat_power == 0.0 ? 1.0 : finite_pow(NdotH, u_mat_power);
    }
    s.specular = finite3(s.specular + finite3(u_light_specular[i].rgb * finite1(factor * scale)));
}

void directional_light(int i, vec3 P, vec3 N, inout Sums s)
{
    add_light(i, P, N, -u_light_direction[i], 1.0, s);
}

// Point and spot: direction and distance attenuation with Range as a hard cut.
float distance_attenuation(int i, vec3 P, out vec3 L)
{
    vec3 delta = finite3(u_light_position[i] - P);
    float d = length(delta);
    L = d > 0.0 ? delta / d : vec3(0.0);           // a light exactly at the vertex lights no N·L
    if (d > u_light_range[i]) return 0.0;
    vec3 a = u_light_attenuation[i];
    return finite_rcp(a.x + a.y * d + a.z * d * d);  // a light on the vertex with a0 = 0: 1/0
}

void point_light(int i, vec3 P, vec3 N, inout Sums s)
{
    vec3 L;
    float atten = distance_attenuation(i, P, L);
    if (atten > 0.0) add_light(i, P, N, L, atten, s);
}

void spot_light(int i, vec3 P, vec3 N, inout Sums s)
{
    vec3 L;
    float atten = distance_attenuation(i, P, L);
    if (!(atten > 0.0)) return;
    float rho = dot(-L, u_light_direction[i]);
    vec3 cone = u_light_spot[i];                    // cos(theta/2) >= cos(phi/2)
    float spot;
    if (rho > cone.x) spot = 1.0;
    else if (rho <= cone.y) spot = 0.0;             // also theta == phi: a hard edge, no 0/0
    else if (cone.z == 0.0) spot = 1.0;             // x^0 = 1, also at x = 0 (GLSL's pow(0, 0) is undefined)
    else spot = finite_pow((rho - cone.y) / (cone.x - cone.y), cone.z);
    if (spot > 0.0) add_light(i, P, N, L, atten * spot, s);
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
    Sums s = Sums(vec3(0.0), vec3(0.0), vec3(0.0));
#if UBER
    for (int i = 0; i < 8; ++i) {
        if (i >= u_light_count) break;
        if (u_light_type[i] == LIGHT_DIRECTIONAL) directional_light(i, P, N, s);
        else if (u_light_type[i] == LIGHT_POINT) point_light(i, P, N, s);
        else spot_light(i, P, N, s);
    }
#else
    LIGHT_CALLS
#endif
    ivec4 src = SOURCES;
    vec4 Cd = material_color(src.x, u_mat_diffuse, vdiffuse, vspecular);
    vec4 Cs = material_color(src.y, u_mat_specular, vdiffuse, vspecular);
    vec4 Ca = material_color(src.z, u_mat_ambient, vdiffuse, vspecular);
    vec4 Ce = material_color(src.w, u_mat_emissive, vdiffuse, vspecular);
    vec3 rgb = finite3(Ce.rgb + Ca.rgb * u_global_ambient.rgb + finite3(Ca.rgb * s.ambient)
                       + finite3(Cd.rgb * s.diffuse));
    color0 = clamp(vec4(rgb, Cd.a), 0.0, 1.0);
    // colour1.a is the specular source's own alpha: the lights' Specular.a plays no part.
    color1 = STATE_SPECULAR ? clamp(vec4(finite3(Cs.rgb * s.specular), Cs.a), 0.0, 1.0) : vspecular;
}
