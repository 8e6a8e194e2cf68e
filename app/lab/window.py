"""The lab's window: glfw's key codes, buttons and cursor into LabState's key names and drags, LabView's
frames onto the screen, screenshots.

Two kinds of output: `say` answers what the user asked for (the key list on H, the state line on I,
where a screenshot went) and always prints; `news` is the change log and the diagnostics, which -q
silences. A screenshot that cannot be written is one line on stderr, and the lab goes on.
"""
from __future__ import annotations

import functools
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..files import count, write_image
from ..gl.contexts import ContextError, GlfwError, create_window, destroy_window
from ..scene import Scene
from .keys import key_help
from .state import LabState
from .view import LabView


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


@functools.lru_cache(maxsize=None)
def _key_names() -> dict:
    """glfw key code -> key name (keys.py): glfw's KEY_ constants, letters, digits and F keys as printed
    ("M", "1", "F5"), the rest lower case ("page_up", "kp_1"); both Shift keys are "shift"."""
    import glfw
    names = {}
    for attr in dir(glfw):
        if attr.startswith("KEY_") and attr not in ("KEY_UNKNOWN", "KEY_LAST"):
            n = attr[4:]
            names[getattr(glfw, attr)] = n if len(n) == 1 or re.fullmatch(r"F\d+", n) else n.lower()
    names[glfw.KEY_LEFT_SHIFT] = names[glfw.KEY_RIGHT_SHIFT] = "shift"
    return names


def key_name(key: int, mods: int = 0) -> Optional[str]:
    """The lab's name for a glfw key code with its modifiers: "M", "shift+M", "kp_1" (None: unknown)."""
    import glfw
    name = _key_names().get(key)
    if name is None:
        return None
    return f"shift+{name}" if mods & glfw.MOD_SHIFT and name != "shift" else name


def key_action(action: int) -> Optional[str]:
    """glfw's PRESS / REPEAT / RELEASE as LabState.on_key's "press" / "repeat" / "release"."""
    import glfw
    return {glfw.PRESS: "press", glfw.REPEAT: "repeat", glfw.RELEASE: "release"}.get(action)


def button_name(button: int) -> Optional[str]:
    """The mouse buttons that drag: "left" and "right" (None: another button)."""
    import glfw
    return {glfw.MOUSE_BUTTON_LEFT: "left", glfw.MOUSE_BUTTON_RIGHT: "right"}.get(button)


class Drag:
    """Button presses and cursor positions as LabState.on_drag(button, dx, dy): the button pressed last
    drags, until it is released."""

    def __init__(self, state: LabState):
        self.state = state
        self.button: Optional[str] = None
        self.at = (0.0, 0.0)

    def press(self, button: str, x: float, y: float) -> None:
        self.button, self.at = button, (float(x), float(y))

    def release(self, button: str) -> None:
        if button == self.button:
            self.button = None

    def move(self, x: float, y: float) -> None:
        if self.button is None:
            return
        dx, dy = x - self.at[0], y - self.at[1]
        self.at = (float(x), float(y))
        self.state.on_drag(self.button, dx, dy)


def write_shot(path: Path, image: np.ndarray, scene_path, say=print) -> None:
    """Write a frame as `render` does (app.files, atomic) in the format `path` names and say so.

    An OSError names `path` itself, not the temporary file beside it."""
    try:
        write_image(path, image)
    except OSError as e:
        raise OSError(e.errno, e.strerror or str(e), str(path)) from None
    say(f"{scene_path} -> {path} ({image.shape[1]}x{image.shape[0]})")


def after_frame(state: LabState, view: LabView, scene_path, say=print, err=_stderr) -> Optional[Path]:
    """What the keys asked for once the frame is drawn: a screenshot of it (returns its path; a failure
    is one line on `err` and the lab goes on), the key list, the state line."""
    path = None
    if "screenshot" in state.requests:
        state.requests.discard("screenshot")
        target = state.screenshot_path()
        try:
            write_shot(target, view.read(), scene_path, say)
        except OSError as e:
            err(f"screenshot not saved: {e.filename}: {e.strerror}")
        else:
            state.shots.append(target)
            path = target
    if "help" in state.requests:
        state.requests.discard("help")
        say(key_help())
    if "state" in state.requests:
        state.requests.discard("state")
        say(state.status())
    return path


def connect(window, state: LabState, news=print) -> None:
    """glfw's key, mouse button, cursor and wheel events of `window`, as names, into `state`; what a key
    changes is said through `news`. The lab and the device API's exercises share it."""
    import glfw
    drag = Drag(state)

    def on_key(win, key, scancode, action, mods):
        name, how = key_name(key, mods), key_action(action)
        if name is not None and how is not None:
            msg = state.on_key(name, how)
            if msg:
                news(msg)

    def on_button(win, button, action, mods):
        name = button_name(button)
        if name is not None and action == glfw.PRESS:
            drag.press(name, *glfw.get_cursor_pos(win))
        elif name is not None and action == glfw.RELEASE:
            drag.release(name)

    glfw.set_key_callback(window, on_key)
    glfw.set_mouse_button_callback(window, on_button)
    glfw.set_cursor_pos_callback(window, lambda win, x, y: drag.move(x, y))
    glfw.set_scroll_callback(window, lambda win, x, y: state.on_scroll(y))


class TitleClock:
    """The window title as the lab shows it: the state's summary and the frames per second, measured
    over half-second spans (the lab and the device API's exercises share it)."""

    def __init__(self, window):
        self.window, self.title, self.fps = window, None, None
        self.frames, self.since = 0, time.perf_counter()

    def frame_done(self, state: LabState) -> None:
        import glfw
        self.frames += 1
        now = time.perf_counter()
        if now - self.since >= 0.5:
            self.fps, self.since, self.frames = self.frames / (now - self.since), now, 0
        title = state.title(self.fps)
        if title != self.title:             # the state or the fps changed
            glfw.set_window_title(self.window, title)
            self.title = title


@dataclass(frozen=True)
class LabOptions:
    """How `python -m app lab` runs its window: `width` x `height`, `frames` frames (None: until closed),
    the last one saved to `shot` if given, P/F12 screenshots into `shot_dir`; `say` answers the user's
    requests, `news` prints the change log and diagnostics (module doc)."""
    width: int
    height: int
    frames: Optional[int] = None
    shot: Optional[Path] = None
    shot_dir: Path = Path(".")
    hidden: bool = False
    say: Callable[[str], None] = print
    news: Callable[[str], None] = print


def run(scene: Scene, scene_path, options: LabOptions) -> int:
    """The window loop of `python -m app lab` on `scene` (read from `scene_path`)."""
    width, height, frames, shot, say, news = (options.width, options.height, options.frames, options.shot,
                                              options.say, options.news)
    state = LabState(scene, shot_dir=options.shot_dir)

    import glfw
    try:
        window, ctx = create_window(width, height, state.title(), visible=not options.hidden)
    except GlfwError as e:
        raise ContextError(f"no window: {e}") from None
    except Exception as e:   # moderngl.create_context reports failures as plain Exceptions
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ContextError(f"no GL 3.3 context in the window: {first}") from None
    view = None
    try:
        news(key_help())                     # once there is a window for the keys (not before an error)
        connect(window, state, news)
        view = LabView(ctx)
        news(f"window {width}x{height}, framebuffer {'x'.join(map(str, glfw.get_framebuffer_size(window)))}, "
             f"{ctx.info.get('GL_RENDERER', '?')} ({ctx.info.get('GL_VERSION', '?')})")

        drawn = 0
        start = last = time.perf_counter()
        clock = TitleClock(window)
        while not glfw.window_should_close(window) and "quit" not in state.requests:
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
            after_frame(state, view, scene_path, say)
            clock.frame_done(state)
        elapsed = time.perf_counter() - start
        if drawn:
            news(f"{count(drawn, 'frame')} in {elapsed:.2f} s ({drawn / elapsed:.1f} fps)" if elapsed > 0 else
                 count(drawn, "frame"))
        if shot is not None and view.fbo is not None:
            write_shot(shot, view.read(), scene_path, say)
    except GlfwError as e:
        raise ContextError(str(e)) from None
    finally:
        if view is not None:
            view.release()
        destroy_window(window)
    return 0
