// Vertex stage: D3D9's transform and, except in PERPIXEL, its lighting.
// Prepended by app/variants.py: #version, the variant's #defines, then d3d9_lighting.glsl.

in vec3 in_position;
#if FVF_NORMAL
in vec3 in_normal;
#endif
#if FVF_DIFFUSE
in vec4 in_diffuse;     // the D3DCOLOR's bytes as stored: b, g, r, a
#endif
#if FVF_SPECULAR
in vec4 in_specular;
#endif

uniform mat4 u_world_view;    // uploaded transposed, so `v * M` reads as D3D's row-vector v·M
uniform mat3 u_normal_matrix; // inverse-transpose of World·View (3x3)
uniform mat4 u_projection;
uniform vec2 u_pixel_offset;  // (1/width, 1/height): D3D pixel centres sit on integers, GL's on +0.5

#if SHADE_FLAT
#define SHADE_QUALIFIER flat
#else
#define SHADE_QUALIFIER smooth
#endif

#if SHADE_PERPIXEL
out vec3 v_view_position;
out vec3 v_view_normal;
out vec4 v_diffuse;
out vec4 v_specular;
#else
SHADE_QUALIFIER out vec4 v_color0;
SHADE_QUALIFIER out vec4 v_color1;
// What the output merge adds to colour0: colour1.rgb under SPECULARENABLE, else 0. Decided here, per
// vertex, so that the fragment stage is the same code in the specialised and the uber variant (a
// runtime select there lets a compiler fuse the interpolation differently: 1 LSB apart on Mesa 25).
SHADE_QUALIFIER out vec3 v_specular_add;
#endif

void main()
{
    vec3 P = (vec4(in_position, 1.0) * u_world_view).xyz;
#if FVF_NORMAL
    vec3 N = in_normal * u_normal_matrix;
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
    v_view_normal = N;
    v_diffuse = vdiffuse;
    v_specular = vspecular;
#else
    d3d_lighting(P, N, vdiffuse, vspecular, v_color0, v_color1);
    v_specular_add = STATE_SPECULAR ? v_color1.rgb : vec3(0.0);
#endif

    // D3D clip space to GL: x shifted half a pixel, y mirrored so that GL's window row 0 is D3D's top
    // row (and the framebuffer reads back top row first), z from 0..w to -w..w.
    vec4 clip = vec4(P, 1.0) * u_projection;
    gl_Position = vec4(clip.x + clip.w * u_pixel_offset.x,
                       -clip.y + clip.w * u_pixel_offset.y,
                       2.0 * clip.z - clip.w,
                       clip.w);
}
