"""Drive a windowed command with key presses, without an X input tool: the tests' one glfw key driver.

    python tests/tools/glfw_keys.py STEPS [--count-frames] MODULE ARGS...

runs `python -m MODULE ARGS...` with glfw.swap_buffers wrapped: right after frame N is shown, the steps
STEPS["N"] (JSON, [[op, arg], ...]) are done. ("key", "KEY_P" or "shift+KEY_M") sends a press and a
release to the window's key callback, as glfw would; ("rename", [a, b]) and ("mkdir", path) change the
file system between frames. --count-frames prints "N frames shown" when the process ends.
"""
import atexit
import json
import os
import runpy
import sys

import glfw

steps = json.loads(sys.argv[1])
count = sys.argv[2] == "--count-frames"
real_set_key, real_swap, hooks, shown = glfw.set_key_callback, glfw.swap_buffers, {}, [0]


def set_key_callback(window, callback):
    hooks["key"] = callback
    return real_set_key(window, callback)


def swap_buffers(window):
    real_swap(window)
    shown[0] += 1
    for op, arg in steps.get(str(shown[0]), []):
        if op == "key":
            mods = glfw.MOD_SHIFT if arg.startswith("shift+") else 0
            code = getattr(glfw, arg.rpartition("+")[2])
            for action in (glfw.PRESS, glfw.RELEASE):
                hooks["key"](window, code, 0, action, mods)
        elif op == "rename":
            os.rename(*arg)
        elif op == "mkdir":
            os.mkdir(arg)
        else:
            raise ValueError(f"unknown step {op!r}")


glfw.set_key_callback, glfw.swap_buffers = set_key_callback, swap_buffers
if count:
    atexit.register(lambda: print(f"{shown[0]} frames shown"))
sys.argv = sys.argv[2 + count:]
runpy.run_module(sys.argv[0], run_name="__main__", alter_sys=True)
