"""The OpenGL side: headless and window contexts, shader variants (GLSL in ../../shaders), the renderer.

Importing this package imports no GL library; its modules do.
"""
