// Vertex stage: D3D9's transform and, except in PERPIXEL, its lighting.
// Prepended by app/gl/variants.py: #version, the variant's #defines, then d3d9_lighting.glsl.

#if FVF_XYZRHW
in vec4 in_position;    // D3DFVF_XYZRHW: x, y in back-buffer pixels (D3D pixel centres on integers), z, rhw
#else
in vec3 in_position;
#endif
#if FVF_NORMAL
in vec3 in_normal;
#endif
#if FVF_DIFFUSE
in vec4 in_diffuse;     // the D3DCOLOR's bytes as stored: b, g, r, a
#endif
#if FVF_SPECULAR
in vec4 in_specular;
#endif

#if SHADE_FLAT
#define SHADE_QUALIFIER flat
#else
#define SHADE_QUALIFIER smooth
#endif

#if SHADE_PERPIXEL
// Only what the fragment stage reads: N only with a normal, the vertex colours only where a colour
// source takes them (USES_COLOR1/2), and, in a specialised variant, its lights' values as flat varyings
// (v_light[], declared and copied by LIGHT_COPIES from app/gl/variants.py).
out vec3 v_view_position;
#if FVF_NORMAL
out vec3 v_view_normal;
#endif
#if USES_COLOR1
out vec4 v_diffuse;
#endif
#if USES_COLOR2
out vec4 v_specular;
#endif
#elif FEEDBACK
out vec4 v_color0;            // ProcessVertices (`process`): colour0, colour1 (specular) and D3D's clip
out vec4 v_color1;            // position, read back with transform feedback
out vec4 v_clip;
#else
// The output merge's sum, colour0.rgb + (SPECULARENABLE ? colour1.rgb : 0), and colour0.a, formed per
// vertex: one varying instead of two, and interpolating the sum is interpolating the two and adding
// them (per pixel the sum is saturated, as D3D9 saturates it). Decided here, so that the fragment stage
// is the same code in the specialised and the uber variant. CONSTANT_ALPHA: colour0.a is ALPHA_VALUE
// (0 or 1) at every vertex (app/plan/variants.py, constant_alpha), so only rgb is passed.
#if CONSTANT_ALPHA
SHADE_QUALIFIER out vec3 v_color;
#else
SHADE_QUALIFIER out vec4 v_color;
#endif
#endif

void main()
{
#if FVF_XYZRHW
    // Pre-transformed: back to D3D clip space with w = 1/rhw, so that depth, clipping and
    // perspective-correct interpolation take the same GL path as transformed vertices. Never lit.
    float w = 1.0 / in_position.w;
    vec4 clip = vec4((in_position.x * 2.0 * u_pixel_offset.x - 1.0) * w,
                     (1.0 - in_position.y * 2.0 * u_pixel_offset.y) * w, in_position.z * w, w);
    vec3 P = vec3(0.0);
#else
    // D3D9 transforms the whole 4-vector: clip = P4·Projection, and lighting uses P4.xyz / P4.w (the same
    // as P4.xyz, exactly, when World·View is affine and w is 1). A w of 0 keeps P finite (±FLT_MAX).
    vec4 P4 = vec4(in_position, 1.0) * u_world_view;
    vec3 P = P4.w != 0.0 ? bounded3(P4.xyz / P4.w) : sign(P4.xyz) * D3D_FLT_MAX;
    vec4 clip = P4 * u_projection;
#endif
#if FVF_NORMAL
    vec3 N = in_normal * u_normal_matrix;   // upper-left 3x3 of the 4x4 inverse-transpose (CPU)
#else
    vec3 N = vec3(0.0);
#endif
#if FVF_DIFFUSE
    vec4 vdiffuse = in_diffuse.bgra;   // BGRA bytes to RGBA: the swizzle D3DCOLOR needs
#else
    vec4 vdiffuse = vec4(1.0);         // no diffuse in the format: white (LIGHTING FALSE shows it)
#endif
#if FVF_SPECULAR
    vec4 vspecular = in_specular.bgra;
#else
    vec4 vspecular = vec4(0.0);
#endif

#if SHADE_PERPIXEL
    v_view_position = P;
#if FVF_NORMAL
    v_view_normal = N;
#endif
#if USES_COLOR1
    v_diffuse = vdiffuse;
#endif
#if USES_COLOR2
    v_specular = vspecular;
#endif
#ifdef LIGHT_COPIES
    LIGHT_COPIES
#endif
#else
    vec4 color0, color1;
    d3d_lighting(P, N, vdiffuse, vspecular, color0, color1);
#if FEEDBACK
    v_color0 = color0;
    v_color1 = color1;
    v_clip = clip;
#else
    vec4 color = vec4(color0.rgb + (STATE_SPECULAR ? color1.rgb : vec3(0.0)), color0.a);
#if CONSTANT_ALPHA
    v_color = color.rgb;
#else
    v_color = color;
#endif
#endif
#endif
    // D3D clip space to GL: x shifted half a pixel, y mirrored so that GL's window row 0 is D3D's top
    // row (and the framebuffer reads back top row first), z from 0..w to -w..w.
    gl_Position = vec4(clip.x + clip.w * u_pixel_offset.x,
                       -clip.y + clip.w * u_pixel_offset.y,
                       2.0 * clip.z - clip.w,
                       clip.w);
}
