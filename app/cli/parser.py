"""`python -m app COMMAND`: the parser and the one place where errors become exit codes.

Exit codes: 0 success; 1 a check or comparison failed (or, for shots, some scene failed); 2 bad input
(scene file, arguments, output path); 3 no usable OpenGL context. Errors are one line on stderr, never a
traceback. Each command lives in its own module here and adds itself with register(subparsers).
"""
from __future__ import annotations

import argparse
import os
import sys

from .. import __version__
from ..args import Parser
from . import bench, check, diff, explain, glsl, lab, process, render, web
from .common import UsageError

COMMANDS = (render, check, process, glsl, web, diff, explain, lab, bench)   # the order of --help


def build_parser() -> argparse.ArgumentParser:
    # The console script `d3d9gl` and `python -m app` are the same program; say the name it was run by.
    prog = "d3d9gl" if os.path.basename(sys.argv[0] or "") == "d3d9gl" else "python -m app"
    p = Parser(prog=prog,
               description="Direct3D 9 fixed-function lighting on OpenGL: render scene files, check them "
                           "against a NumPy reference, diff images.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    for module in COMMANDS:
        module.register(sub)
    return p


def main(argv=None) -> int:
    from ..files import PathError, shown
    from ..gl.contexts import ContextError
    from ..scene import SceneError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (SceneError, UsageError, PathError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ContextError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    except BrokenPipeError:             # `... | head` closed our stdout: nothing more to say
        sys.stdout = open(os.devnull, "w")
        return 141
    except OSError as e:
        print(f"error: {shown(e.filename or '')}: {e.strerror or e}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"error: {args.command}: out of memory (try a smaller --width/--height)", file=sys.stderr)
        return 2
    except Exception as e:
        moderngl = sys.modules.get("moderngl")
        if moderngl is None or not isinstance(e, moderngl.Error):
            raise                       # a bug: let it show
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        print(f"error: OpenGL: {first}", file=sys.stderr)
        return 3
