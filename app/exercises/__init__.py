"""The lecture's two lab exercises written with the device API, the way its C++ is written:
blocks.py (grid blocks of 8x8 to 64x64 cells with DrawIndexedPrimitiveUP) and terrain.py (four 32x32
blocks made at run time into one terrain). run.py is what they share around their D3D9 code: the
command line, the headless frame and the window with the lab's keys and camera.

    python -m app.exercises.blocks [-o OUT.png] [--window] [--shade flat|gouraud|perpixel]
    python -m app.exercises.terrain [-o OUT.png] [--window] [--shade flat|gouraud|perpixel]
"""
