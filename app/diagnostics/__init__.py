"""The lecture's caveats as diagnostics (caveats.diagnose) and `explain`'s account of what the renderer
will do for a scene (explain.explain). Both read the scene model only: no GL."""
from .caveats import diagnose
from .explain import explain

__all__ = ["diagnose", "explain"]
