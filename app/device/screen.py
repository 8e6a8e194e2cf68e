"""The device's presenting half: its GL context (headless, or a glfw window), the back buffer a frame is
drawn into by the same Renderer as `render`, the read-back Present() returns, and the window it is shown
in. device.py records and validates; it hands each frame to a Screen.
"""
from __future__ import annotations

import ctypes
import signal
import sys
import threading
from typing import Optional

import numpy as np

from ..gl.contexts import (ContextError, GlfwError, create_context, create_window, destroy_window, gl_proc_address,
                           make_current)
from ..gl.raster import offscreen_framebuffer, read_frame, release_framebuffer
from ..gl.renderer import Renderer
from ..scene import Scene

GL_READ_FRAMEBUFFER, GL_COLOR_BUFFER_BIT, GL_NEAREST, GL_LINEAR = 0x8CA8, 0x4000, 0x2600, 0x2601

_windows_open = 0                  # device windows open: Ctrl+C is the device's while any is (glfw's own
                                   # lifetime is app/gl/contexts.py's)
_program_sigint = None             # the SIGINT handler the windows replaced, given back when the last closes
INTERRUPTED = "error: interrupted (Ctrl+C)"  # what Ctrl+C prints while a window is open, as the CLI does


def _on_sigint(signum, frame):
    """Ctrl+C while a window device is open: one line and exit 130, as `python -m app` ends, instead of
    a traceback from wherever the program was (`with Device(...)` and every `finally` still run)."""
    print(INTERRUPTED, file=sys.stderr, flush=True)
    raise SystemExit(130)


def _take_sigint() -> None:
    """With the first window: Ctrl+C is _on_sigint, unless the program has a SIGINT handler of its own."""
    global _program_sigint
    if threading.current_thread() is threading.main_thread() \
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        _program_sigint = signal.signal(signal.SIGINT, _on_sigint)


def _give_back_sigint() -> None:
    """With the last window: the handler _take_sigint replaced, if ours is still the one installed."""
    global _program_sigint
    if _program_sigint is not None and signal.getsignal(signal.SIGINT) is _on_sigint:
        signal.signal(signal.SIGINT, _program_sigint)
    _program_sigint = None


class Screen:
    """A width x height back buffer (RGBA8, 24-bit depth) on its own context, or on a glfw window's
    (`window`: shown there, Esc closes it, Ctrl+C ends the program with one line while it is open)."""

    def __init__(self, width: int, height: int, *, window: bool, backend: str, device: str, title: str):
        self.width, self.height = width, height
        self.window = None                           # the glfw window, for key and mouse callbacks
        self.window_closed = False
        if window:
            self.window, self.ctx = self._open_window(title)
        else:
            self.ctx = create_context(backend, device)
        self.renderer: Optional[Renderer] = Renderer(self.ctx)
        make_current(self.ctx)
        self._back = offscreen_framebuffer(self.ctx, (width, height))

    def _open_window(self, title: str):
        global _windows_open
        import glfw
        try:
            window, ctx = create_window(self.width, self.height, title)
        except GlfwError as e:
            raise ContextError(f"no window: {e}") from None
        _windows_open += 1
        if _windows_open == 1:
            _take_sigint()

        def on_key(win, key, scancode, action, mods):      # Esc closes it, as it quits the lab
            if key == glfw.KEY_ESCAPE and action == glfw.PRESS:
                glfw.set_window_should_close(win, True)
        glfw.set_key_callback(window, on_key)
        self._bind_framebuffer = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint)(
            gl_proc_address(ctx, "glBindFramebuffer"))
        self._blit_framebuffer = ctypes.CFUNCTYPE(None, *[ctypes.c_int] * 8, ctypes.c_uint, ctypes.c_uint)(
            gl_proc_address(ctx, "glBlitFramebuffer"))
        return window, ctx

    def present(self, scene: Scene) -> np.ndarray:
        """`scene` (its items, in order) drawn into the back buffer: (H, W, 4) uint8 RGBA, top row first;
        with a window, shown there too, and the window's events handled (window_closed)."""
        self.renderer.draw_frame(scene, draws=list(scene.items), fbo=self._back)
        make_current(self.ctx)
        image = read_frame(self._back, (self.width, self.height))
        if self.window is not None:
            self._show()
        return image

    def _show(self) -> None:
        """The back buffer onto the window, stretched to its framebuffer and the right way up (GL memory
        holds D3D's top row first), then the window's events."""
        import glfw
        fw, fh = glfw.get_framebuffer_size(self.window)
        if fw > 0 and fh > 0:                        # not minimised
            self.ctx.screen.use()
            self._bind_framebuffer(GL_READ_FRAMEBUFFER, self._back.glo)
            same = (fw, fh) == (self.width, self.height)
            self._blit_framebuffer(0, 0, self.width, self.height, 0, fh, fw, 0, GL_COLOR_BUFFER_BIT,
                                   GL_NEAREST if same else GL_LINEAR)
            self.ctx.screen.use()
            glfw.swap_buffers(self.window)
        glfw.poll_events()
        if glfw.window_should_close(self.window):
            self.window_closed = True

    def close(self) -> None:
        global _windows_open
        if self.renderer is None:
            return
        self.renderer.release()
        make_current(self.ctx)
        release_framebuffer(self._back)
        self.renderer = None
        if self.window is not None:
            destroy_window(self.window)
            self.window = None
            _windows_open -= 1
            if _windows_open == 0:
                _give_back_sigint()
        else:
            self.ctx.release()
