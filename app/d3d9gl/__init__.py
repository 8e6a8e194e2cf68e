"""d3d9gl: the name a student's own script imports once the project is installed (`pip install .`):

    import d3d9gl.device as d3d9          # or: from d3d9gl.device import *

The repository keeps app/ as its top level; pyproject.toml installs this folder as the top-level
package d3d9gl, and every d3d9gl.X is the module app.X itself (the same module object, so the same
classes: d3d9gl.device.D3DError is app.device.D3DError), made by the finder below, first on
sys.meta_path so that no second copy of an app module is ever loaded under the other name.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys

from app import __version__  # noqa: F401  (the project's version)

REAL = "app"


class AliasFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds d3d9gl.X as app.X and loads it by importing app.X (create_module returns it as it is)."""

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith(__name__ + "."):
            return None
        real = REAL + fullname[len(__name__):]
        spec = importlib.util.find_spec(real)
        if spec is None:
            return None
        return importlib.util.spec_from_loader(fullname, self,
                                               is_package=spec.submodule_search_locations is not None)

    def __init__(self):
        self._specs: dict = {}            # alias name -> app.X's own __spec__

    def create_module(self, spec):
        module = importlib.import_module(REAL + spec.name[len(__name__):])
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module):
        # Already executed as app.X; the import system has just set its __spec__ to the alias's: put
        # its own back, so that app.X stays exactly what it was.
        module.__spec__ = self._specs.pop(module.__spec__.name)


if not any(isinstance(f, AliasFinder) for f in sys.meta_path):
    sys.meta_path.insert(0, AliasFinder())


def __getattr__(name: str):
    """d3d9gl.device without importing it first, as app's own subpackages."""
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
