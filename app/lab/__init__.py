"""The lecture's lab in a window: camera (camera.py), the key table (keys.py), what the keys change
(state.py), the GL view (view.py) and the glfw loop (window.py), all drawn by the same Renderer as
`render`."""
