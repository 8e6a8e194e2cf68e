"""How a frame is drawn, as one value: the renderers' `options` keyword, the bench's configurations and
the lab's terrain all pass a DrawOptions, never loose `upload=` and `uber=` flags."""
from __future__ import annotations

import dataclasses

UPLOADS = ("up", "static")


@dataclasses.dataclass(frozen=True)
class DrawOptions:
    """How a frame is drawn, one value through the renderer: `upload` "up" (per-draw upload, as
    DrawIndexedPrimitiveUP: the vertices copied from user memory at every draw) or "static" (buffers made
    once per draw), and `uber` (the uber shader for every draw instead of the specialised variants)."""
    upload: str = "up"
    uber: bool = False

    def __post_init__(self):
        if self.upload not in UPLOADS:
            raise ValueError(f"upload must be one of {UPLOADS}, got {self.upload!r}")
        if not isinstance(self.uber, bool):
            raise ValueError(f"uber must be True or False, got {self.uber!r}")


def drawing(options) -> DrawOptions:
    """`options` itself, or a TypeError for what a caller of the old keywords would pass (a string)."""
    if not isinstance(options, DrawOptions):
        raise TypeError(f"options must be a DrawOptions (upload=..., uber=...), got {type(options).__name__}")
    return options
