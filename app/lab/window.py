"""The lab's window: glfw events into LabState, LabView's frames onto the screen, screenshots."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import numpy as np

from ..files import write_png
from ..gl.contexts import ContextError, GlfwError, create_window
from ..scene import Scene
from .state import LabState, key_help
from .view import LabView


def write_shot(path: Path, image: np.ndarray, scene_path, say=print) -> None:
    """Write a frame as `render` does (app.images.write_png, atomic) and say so in its words."""
    write_png(path, image)
    say(f"{scene_path} -> {path} ({image.shape[1]}x{image.shape[0]})")


def after_frame(state: LabState, view: LabView, scene_path, say=print) -> Optional[Path]:
    """What a key asked for once the frame is drawn: a screenshot of it, the key list."""
    path = None
    if state.want_screenshot:
        state.want_screenshot = False
        path = state.screenshot_path()
        write_shot(path, view.read(), scene_path, say)
        state.shots.append(path)
    if state.want_help:
        state.want_help = False
        say(key_help())
    return path


def run(scene: Scene, scene_path, width: int, height: int, *, frames: Optional[int] = None,
        shot: Optional[Path] = None, shot_dir: Path = Path("."), hidden: bool = False, say=print) -> int:
    """The window loop of `python -m app lab`: `frames` frames (None: until closed), the last one saved
    to `shot` if given, P/F12 screenshots into `shot_dir`; `say` prints a line of news."""
    state = LabState(scene, shot_dir=shot_dir)
    say(key_help())

    import glfw
    try:
        window, ctx = create_window(width, height, state.title(), visible=not hidden)
    except GlfwError as e:
        raise ContextError(f"no window: {e}") from None
    except Exception as e:   # moderngl.create_context reports failures as plain Exceptions
        glfw.terminate()
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ContextError(f"no GL 3.3 context in the window: {first}") from None
    view = None
    try:
        def on_key(win, key, scancode, action, mods):
            msg = state.on_key(key, action, mods)
            if msg:
                say(msg)
        glfw.set_key_callback(window, on_key)
        glfw.set_mouse_button_callback(window, lambda win, b, a, m: state.on_mouse_button(b, a, m))
        glfw.set_cursor_pos_callback(window, lambda win, x, y: state.on_cursor(x, y))
        glfw.set_scroll_callback(window, lambda win, x, y: state.on_scroll(x, y))
        view = LabView(ctx)
        say(f"window {width}x{height}, framebuffer {'x'.join(map(str, glfw.get_framebuffer_size(window)))}, "
            f"{ctx.info.get('GL_RENDERER', '?')} ({ctx.info.get('GL_VERSION', '?')})")

        drawn = 0
        start = last = last_title = time.perf_counter()
        window_frames, title, fps = 0, None, None
        while not glfw.window_should_close(window) and not state.want_quit:
            if frames is not None and drawn >= frames:
                break
            glfw.poll_events()
            now = time.perf_counter()
            state.update(now - last)
            last = now
            fw, fh = glfw.get_framebuffer_size(window)
            if fw <= 0 or fh <= 0:           # minimised
                glfw.wait_events_timeout(0.1)
                continue
            view.draw(state, fw, fh)
            view.present(fw, fh)
            glfw.swap_buffers(window)
            drawn += 1
            window_frames += 1
            after_frame(state, view, scene_path, say)
            now = time.perf_counter()
            if now - last_title >= 0.5:
                fps, last_title, window_frames = window_frames / (now - last_title), now, 0
            t = state.title(fps)
            if t != title:                  # the state or the fps changed
                glfw.set_window_title(window, t)
                title = t
        elapsed = time.perf_counter() - start
        if drawn:
            say(f"{drawn} frames in {elapsed:.2f} s ({drawn / elapsed:.1f} fps)" if elapsed > 0 else
                f"{drawn} frames")
        if shot is not None and view.fbo is not None:
            write_shot(shot, view.read(), scene_path, say)
    except GlfwError as e:
        raise ContextError(str(e)) from None
    finally:
        if view is not None:
            view.release()
        glfw.destroy_window(window)
        glfw.terminate()
    return 0
