// Fragment stage: D3D9's output merge of colour0 and colour1, or, for PERPIXEL, the same lighting
// equation evaluated per fragment from interpolated view-space position and normal.
// Prepended by app/gl/variants.py: #version, the variant's #defines, then d3d9_lighting.glsl.

#if SHADE_FLAT
#define SHADE_QUALIFIER flat
#else
#define SHADE_QUALIFIER smooth
#endif

#if SHADE_PERPIXEL
in vec3 v_view_position;
#if FVF_NORMAL
in vec3 v_view_normal;
#else
#define v_view_normal vec3(0.0)
#endif
#if USES_COLOR1
in vec4 v_diffuse;
#else
#define v_diffuse vec4(1.0)        // not read: no colour source takes the vertex diffuse
#endif
#if USES_COLOR2
in vec4 v_specular;
#else
#define v_specular vec4(0.0)
#endif
#elif CONSTANT_ALPHA
SHADE_QUALIFIER in vec3 v_color;          // colour0.rgb + colour1.rgb (under SPECULARENABLE)
#else
SHADE_QUALIFIER in vec4 v_color;          // colour0.rgb + colour1.rgb (under SPECULARENABLE), colour0.a
#endif

out vec4 frag_color;

void main()
{
#if SHADE_PERPIXEL
    vec4 color0, color1;
    d3d_lighting(v_view_position, v_view_normal, v_diffuse, v_specular, color0, color1);
    // Specular is added after the diffuse, rgb only; alpha is colour0's.
    vec4 color = vec4(color0.rgb + (STATE_SPECULAR ? color1.rgb : vec3(0.0)), color0.a);
#elif CONSTANT_ALPHA
    vec4 color = vec4(v_color, ALPHA_VALUE);   // the same sum, formed per vertex; alpha the same everywhere
#else
    vec4 color = v_color;                 // the same sum, formed per vertex (d3d9.vert)
#endif
#if TARGET_CLAMPS
    frag_color = color;                   // a fixed-point colour buffer saturates what it stores (GL)
#else
    frag_color = vec4(clamp(color.rgb, 0.0, 1.0), color.a);
#endif
}
