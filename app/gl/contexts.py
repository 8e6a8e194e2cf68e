"""OpenGL contexts: headless EGL, headless OSMesa, and a glfw window.

All three end in a moderngl.Context of at least GL 3.3 core, so the renderer never knows which one it
got. EGL is glcontext's backend (surfaceless device platform, no display); OSMesa is a small ctypes loader
for Mesa builds that still ship libOSMesa. With several EGL devices (a GPU beside Mesa's software device)
`device="software"` picks llvmpipe so screenshots are reproducible.

The legacy path (app/gl/legacy_renderer.py) has a fourth kind, its own: an EGL context with the
compatibility profile (create_compat_context), made only when that path asks; create_context's stays core.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
from typing import Optional

import moderngl

GL_REQUIRE = 330
BACKENDS = ("auto", "egl", "osmesa")
PACKAGES = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}


class ContextError(RuntimeError):
    """No usable GL context: says what was tried and which package to install."""


# --- EGL ----------------------------------------------------------------------------------------------

EGL_EXTENSIONS = 0x3055


def _libegl():
    name = ctypes.util.find_library("EGL")
    if not name:
        raise ContextError("libEGL not found (install: " + PACKAGES["egl"] + ")")
    egl = ctypes.CDLL(name)
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    return egl


def _egl_device_handles(egl) -> list:
    """The EGLDeviceEXTs of EGL_EXT_device_enumeration, in glcontext's index order ([] without it)."""
    q = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    if not q:
        return []
    query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                             ctypes.POINTER(ctypes.c_int))(q)
    n = ctypes.c_int(0)
    if not query(0, None, ctypes.byref(n)) or n.value <= 0:
        return []
    devs = (ctypes.c_void_p * n.value)()
    query(n.value, devs, ctypes.byref(n))
    return list(devs[: n.value])


def egl_devices() -> list:
    """[(index, extension string)] of the EGL devices glcontext can open, via EGL_EXT_device_enumeration."""
    egl = _libegl()
    s = egl.eglGetProcAddress(b"eglQueryDeviceStringEXT")
    if not s:
        return []
    string = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(s)
    return [(i, (string(d, EGL_EXTENSIONS) or b"").decode()) for i, d in enumerate(_egl_device_handles(egl))]


def _egl_device_index(device: str) -> Optional[int]:
    if device in (None, "auto"):
        return None
    if device == "software":
        for i, ext in egl_devices():
            if "EGL_MESA_device_software" in ext:
                return i
        raise ContextError("--device software: no EGL device with EGL_MESA_device_software "
                           "(Mesa's llvmpipe; install: " + PACKAGES["egl"] + ")")
    try:
        index = int(device)
    except ValueError:
        raise ContextError(f"--device must be auto, software or a device index, got {device!r}") from None
    count = len(egl_devices())
    if not 0 <= index < count:
        raise ContextError(f"--device {index}: there are {count} EGL devices (indices 0..{count - 1})")
    return index


def create_egl_context(device: str = "auto") -> moderngl.Context:
    index = _egl_device_index(device)
    kwargs = {} if index is None else {"device_index": index}
    return moderngl.create_standalone_context(require=GL_REQUIRE, backend="egl", **kwargs)


# --- EGL, compatibility profile (the legacy path only) -----------------------------------------------

EGL_PLATFORM_DEVICE_EXT, EGL_OPENGL_API, EGL_NONE = 0x313F, 0x30A2, 0x3038
EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT = 0x3033, 0x0001, 0x3040, 0x0008
EGL_RED_SIZE, EGL_GREEN_SIZE, EGL_BLUE_SIZE, EGL_DEPTH_SIZE = 0x3024, 0x3023, 0x3022, 0x3025
EGL_CONTEXT_MAJOR_VERSION, EGL_CONTEXT_MINOR_VERSION = 0x3098, 0x30FB
EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_COMPATIBILITY_PROFILE_BIT = 0x30FD, 0x0002


class EGLCompatLoader:
    """moderngl's loader protocol over an EGL context with the compatibility profile.

    glcontext makes core contexts only, so this one is made here, the way glcontext makes its own: the
    device platform on the same EGL device (so `--device software` is llvmpipe on both paths), a
    pbuffer-capable RGB8 config, then surfaceless make-current (the renderer draws into its own
    framebuffer). The EGLDisplay is the one glcontext's contexts on that device share, so it is never
    terminated, only this context destroyed.
    """

    def __init__(self, device: str = "auto"):
        index = _egl_device_index(device) or 0
        egl = self.egl = _libegl()
        devices = _egl_device_handles(egl)
        if index >= len(devices):
            raise ContextError(f"EGL: {len(devices)} devices, so no device {index} to make a "
                               f"compatibility-profile context on (install: {PACKAGES['egl']})")
        get_display = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
        if not get_display:
            raise ContextError("EGL: eglGetPlatformDisplayEXT missing (EGL_EXT_platform_device)")
        get_display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p)(
            get_display)
        for f, res, args in (("eglInitialize", ctypes.c_uint, [ctypes.c_void_p] * 3),
                             ("eglChooseConfig", ctypes.c_uint, [ctypes.c_void_p, ctypes.c_void_p,
                                                                 ctypes.POINTER(ctypes.c_void_p), ctypes.c_int,
                                                                 ctypes.POINTER(ctypes.c_int)]),
                             ("eglBindAPI", ctypes.c_uint, [ctypes.c_uint]),
                             ("eglCreateContext", ctypes.c_void_p, [ctypes.c_void_p] * 4),
                             ("eglMakeCurrent", ctypes.c_uint, [ctypes.c_void_p] * 4),
                             ("eglDestroyContext", ctypes.c_uint, [ctypes.c_void_p] * 2),
                             ("eglGetCurrentContext", ctypes.c_void_p, []),
                             ("eglGetError", ctypes.c_int, [])):
            getattr(egl, f).restype, getattr(egl, f).argtypes = res, args
        self.dpy = get_display(EGL_PLATFORM_DEVICE_EXT, devices[index], None)
        if not self.dpy or not egl.eglInitialize(self.dpy, None, None):
            raise ContextError(f"EGL: cannot initialise device {index} (error {egl.eglGetError():#x})")
        config_attribs = (ctypes.c_int * 13)(EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RED_SIZE, 8, EGL_GREEN_SIZE,
                                              8, EGL_BLUE_SIZE, 8, EGL_DEPTH_SIZE, 8, EGL_RENDERABLE_TYPE,
                                              EGL_OPENGL_BIT, EGL_NONE)
        config, count = ctypes.c_void_p(), ctypes.c_int(0)
        if not egl.eglChooseConfig(self.dpy, config_attribs, ctypes.byref(config), 1, ctypes.byref(count)) \
                or count.value < 1:
            raise ContextError(f"EGL: device {index} has no OpenGL config (error {egl.eglGetError():#x})")
        if not egl.eglBindAPI(EGL_OPENGL_API):
            raise ContextError("EGL: eglBindAPI(EGL_OPENGL_API) failed: no desktop OpenGL here")
        context_attribs = (ctypes.c_int * 7)(EGL_CONTEXT_MAJOR_VERSION, GL_REQUIRE // 100,
                                             EGL_CONTEXT_MINOR_VERSION, GL_REQUIRE // 10 % 10,
                                             EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                             EGL_CONTEXT_OPENGL_COMPATIBILITY_PROFILE_BIT, EGL_NONE)
        self.ctx = egl.eglCreateContext(self.dpy, config, None, context_attribs)
        if not self.ctx:
            raise ContextError(f"EGL: this driver makes no OpenGL {GL_REQUIRE // 100}.{GL_REQUIRE // 10 % 10} "
                               f"compatibility-profile context (error {egl.eglGetError():#x}); the legacy "
                               f"path needs one (Mesa's llvmpipe has it)")
        self.__enter__()

    def load_opengl_function(self, name: str) -> int:
        return self.egl.eglGetProcAddress(name.encode()) or 0

    def __enter__(self):
        self.egl.eglBindAPI(EGL_OPENGL_API)
        if not self.egl.eglMakeCurrent(self.dpy, None, None, self.ctx):
            raise ContextError(f"EGL: eglMakeCurrent failed for the compatibility context "
                               f"(error {self.egl.eglGetError():#x})")

    def __exit__(self, *args):
        pass

    def release(self):
        if self.ctx:
            if self.egl.eglGetCurrentContext() == self.ctx:
                self.egl.eglMakeCurrent(self.dpy, None, None, None)
            self.egl.eglDestroyContext(self.dpy, self.ctx)
            self.ctx = None


def create_compat_context(device: str = "auto") -> moderngl.Context:
    """A headless GL compatibility-profile context (glLight and friends work) on an EGL device.

    Only the legacy path asks for one; every other path keeps create_context's core profile. PyOpenGL,
    which issues the legacy path's calls, is told to find them on EGL (PYOPENGL_PLATFORM, unless the
    user chose otherwise; read when OpenGL is first imported, after this).
    """
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    loader = EGLCompatLoader(device)
    try:
        ctx = moderngl.create_context(require=GL_REQUIRE, context=loader)
    except Exception as e:  # moderngl reports a too-old context as a plain Exception
        loader.release()
        raise ContextError(f"EGL compatibility context: {str(e).strip() or type(e).__name__}") from None
    ctx.extra = {"egl_compat": loader, "get_proc_address": loader.load_opengl_function}
    return ctx


# --- OSMesa -------------------------------------------------------------------------------------------

OSMESA_FORMAT, OSMESA_DEPTH_BITS, OSMESA_PROFILE, OSMESA_CORE_PROFILE = 0x22, 0x30, 0x33, 0x34
OSMESA_CONTEXT_MAJOR_VERSION, OSMESA_CONTEXT_MINOR_VERSION = 0x36, 0x37
GL_RGBA, GL_UNSIGNED_BYTE = 0x1908, 0x1401


class OSMesaLoader:
    """The loader protocol moderngl wants (load_opengl_function, enter/exit, release) over libOSMesa.

    OSMesa renders into a buffer in our memory; the renderer draws into its own framebuffer object, so
    the buffer only needs to exist, 1x1 is enough.
    """

    def __init__(self):
        name = ctypes.util.find_library("OSMesa")
        if not name:
            raise ContextError("libOSMesa not found (install: " + PACKAGES["osmesa"] + ")")
        lib = self.lib = ctypes.CDLL(name)
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
                                          ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
        attribs = (ctypes.c_int * 13)(OSMESA_FORMAT, GL_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_PROFILE,
                                      OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
                                      OSMESA_CONTEXT_MINOR_VERSION, 3, 0, 0, 0)
        self.ctx = lib.OSMesaCreateContextAttribs(attribs, None)
        if not self.ctx:
            raise ContextError("OSMesaCreateContextAttribs failed for a GL 3.3 core context")
        self.buffer = (ctypes.c_ubyte * 4)()
        self.__enter__()

    def load_opengl_function(self, name: str) -> int:
        return self.lib.OSMesaGetProcAddress(name.encode()) or 0

    def __enter__(self):
        if not self.lib.OSMesaMakeCurrent(self.ctx, self.buffer, GL_UNSIGNED_BYTE, 1, 1):
            raise ContextError("OSMesaMakeCurrent failed")

    def __exit__(self, *args):
        pass

    def release(self):
        if self.ctx:
            self.lib.OSMesaDestroyContext(self.ctx)
            self.ctx = None


def create_osmesa_context() -> moderngl.Context:
    loader = OSMesaLoader()
    ctx = moderngl.create_context(require=GL_REQUIRE, context=loader)
    # keep the loader (and its buffer) alive with the context
    ctx.extra = {"osmesa": loader, "get_proc_address": loader.load_opengl_function}
    return ctx


# --- GL entry points moderngl does not wrap ----------------------------------------------------------

def gl_proc_address(ctx: moderngl.Context, name: str) -> int:
    """The address of a GL function for `ctx`'s kind of context (0 when unknown).

    moderngl wraps no glPolygonMode(GL_POINT), which D3DFILL_POINT needs. A context made here records
    how to look functions up in ctx.extra["get_proc_address"]; EGL's eglGetProcAddress (Mesa answers it
    for core functions too) is the fallback.
    """
    extra = ctx.extra if isinstance(ctx.extra, dict) else {}
    getter = extra.get("get_proc_address")
    if getter is not None:
        return int(getter(name) or 0)
    lib = ctypes.util.find_library("EGL")
    if not lib:
        return 0
    egl = ctypes.CDLL(lib)
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    return int(egl.eglGetProcAddress(name.encode()) or 0)


# --- choosing -----------------------------------------------------------------------------------------

def create_context(backend: str = "auto", device: str = "auto") -> moderngl.Context:
    """A headless GL 3.3+ context: EGL, OSMesa, or (auto) the first of those that works."""
    if backend not in BACKENDS:
        raise ContextError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend != "auto":
        order = [backend]
    elif device in (None, "auto"):
        order = ["egl", "osmesa"]
    else:
        order = ["egl"]   # --device names an EGL device: no quiet fall-back to OSMesa
    tried = []
    for b in order:
        try:
            return create_egl_context(device) if b == "egl" else create_osmesa_context()
        except ContextError as e:   # our own message (e.g. no such device) says it all
            if len(order) == 1:
                raise
            tried.append(f"{b}: {e}")
        except Exception as e:  # the GL libraries report failures as plain Exceptions
            msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            tried.append(f"{b}: {msg}")
    pkgs = " ".join(PACKAGES[b] for b in order)
    raise ContextError("no headless OpenGL 3.3 context: tried " + "; ".join(tried) +
                       f". Install the Debian packages: {pkgs}")


def make_current(ctx: moderngl.Context) -> None:
    """Make `ctx` current and leave it so: the one convention for the current context here.

    Several contexts (EGL, OSMesa, a window) may live in one process and GL calls go to whichever is
    current. moderngl's `with ctx:` is not used: its exit leaves no context current, whatever was
    current before, and GL state set next (a provoking vertex) is then lost and glFinish times nothing.
    A window's context (create_window) is one moderngl only found current, so glfw makes it current.
    """
    window = ctx.extra.get("window") if isinstance(ctx.extra, dict) else None
    if window is not None:
        import glfw
        glfw.make_context_current(window)
    ctx.__enter__()


def renderer_name(ctx: moderngl.Context) -> str:
    info = ctx.info
    return f"{info.get('GL_RENDERER', '?')} ({info.get('GL_VERSION', '?')})"


# --- glfw window --------------------------------------------------------------------------------------

class GlfwError(RuntimeError):
    """A glfw error, raised instead of glfw's default warning."""


def _unbind_egl() -> None:
    """Leave no EGL context current on this thread. With one current (a headless context made before),
    glvnd refuses the GLX make-current inside glfw.create_window (X error BadAccess, and the process
    exits); once the window exists, switching between the two with make_current works."""
    name = ctypes.util.find_library("EGL")
    if not name:
        return
    egl = ctypes.CDLL(name)
    egl.eglGetCurrentDisplay.restype = ctypes.c_void_p
    egl.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
    display = egl.eglGetCurrentDisplay()
    if display:
        egl.eglMakeCurrent(display, None, None, None)


# glfw is process-wide: initialised while any window of create_window is open, terminated after the last
# one (destroy_window). Its one owner is here; the lab and the device only open and destroy windows.
_windows_open = 0


def create_window(width: int, height: int, title: str, visible: bool = True):
    """A resizable glfw window with a GL 3.3 core context; returns (window, moderngl.Context). Give it
    back with destroy_window. On failure nothing is left open (and glfw is terminated if no other window
    of ours needs it)."""
    global _windows_open
    import glfw
    _unbind_egl()

    def on_error(code, description):
        raise GlfwError(f"glfw error {code:#x}: {description.decode(errors='replace') if isinstance(description, bytes) else description}")

    try:
        glfw.ERROR_REPORTING = "raise"
        glfw.set_error_callback(on_error)
        if not glfw.init():
            raise GlfwError("glfw.init() failed (no display? set DISPLAY or run under Xvfb)")
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.RESIZABLE, True)
        glfw.window_hint(glfw.VISIBLE, visible)
        glfw.window_hint(glfw.DEPTH_BITS, 24)
        window = glfw.create_window(int(width), int(height), title, None, None)
        if not window:
            raise GlfwError("glfw.create_window failed")
    except BaseException:
        if _windows_open == 0:
            glfw.terminate()
        raise
    _windows_open += 1
    try:
        glfw.make_context_current(window)
        glfw.swap_interval(0)
        ctx = moderngl.create_context(require=GL_REQUIRE)
    except BaseException:
        destroy_window(window)
        raise
    ctx.extra = {"get_proc_address": lambda name: glfw.get_proc_address(name), "window": window}
    return window, ctx


def destroy_window(window) -> None:
    """Destroy a window of create_window; glfw is terminated with the last one."""
    global _windows_open
    import glfw
    glfw.destroy_window(window)
    _windows_open -= 1
    if _windows_open == 0:
        glfw.terminate()
