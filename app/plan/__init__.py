"""The planning stage: every decision about how a frame is drawn that needs no GL, below both the GL
renderers (app/gl, which turn a plan into GL calls) and the diagnostics (which print the same decisions):
each draw's shader variant (variants.py: its key, which lights reach it, what a per-pixel light may leave
out, when the light loop needs no clamps) and how D3D9's lighting states map onto GL's fixed function
(legacy.py)."""
