"""D3D9 fixed-function lighting reproduced on OpenGL (moderngl), with a NumPy reference to check it."""
__version__ = "0.1.0"
