"""`bench`: speed against error on this machine (app.bench), written as a plot, Markdown and JSON."""
from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

from ..bench.configs import DEFAULT_OUTPUT, FULL, GROUPS, QUICK
from .common import add_context_args, make_output_dir, open_context, positive_int


def _status(args, msg: str) -> None:
    if not getattr(args, "quiet", False):
        print(f"bench: {msg}", file=sys.stderr, flush=True)


def cmd_bench(args) -> int:
    out_dir = Path(args.output)
    make_output_dir(out_dir)
    settings = QUICK if args.quick else FULL
    changes = {}
    if args.width or args.height:
        changes.update(width=args.width or settings.width, height=args.height or settings.height)
    if args.frames:
        changes.update(rounds=1 if args.frames < settings.frames else args.frames // settings.frames,
                       frames=min(args.frames, settings.frames))
    if args.only:
        changes.update(only=tuple(args.only))
    settings = replace(settings, **changes)
    ctx = open_context(args)
    from ..bench.report import markdown, write_outputs
    from ..bench.run import run_bench

    report = run_bench(ctx, settings, log=lambda m: _status(args, m), backend=args.backend, device=args.device)
    report = write_outputs(report, out_dir)
    if args.json:
        sys.stdout.write(json.dumps(report, allow_nan=False) + "\n")
    else:
        sys.stdout.write(markdown(report))
        print(f"plot: {report['files']['png']}\ntable: {report['files']['md']}\njson: {report['files']['json']}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench", help="frame time against lighting error on this machine",
        description="Time grid densities, shader variants, upload paths, the NumPy reference, GL's own "
                    "fixed-function lighting (the legacy glLight port, where a compatibility-profile context "
                    "can be made), the terrain under eight lights at 1280x720 beside a straightforward moderngl "
                    "program (the peer), and the CPU submission of an unchanged frame against "
                    "a clear-and-fill floor, measure each one's error against a float64 per-pixel ground "
                    "truth, and write a plot (bench.png), a Markdown table (bench.md) and JSON (bench.json).")
    p.add_argument("--quick", action="store_true", help="320x240 and few frames (well under a minute)")
    p.add_argument("--json", action="store_true", help="stdout is exactly one JSON object")
    p.add_argument("-o", "--output", default=str(DEFAULT_OUTPUT), help="output folder (default out/bench)")
    p.add_argument("--width", type=positive_int, help="target width (default 640, quick 320)")
    p.add_argument("--height", type=positive_int, help="target height (default 480, quick 240)")
    p.add_argument("--frames", type=positive_int, help="timed frames per configuration")
    p.add_argument("--only", action="append", choices=GROUPS, metavar="GROUP",
                   help=f"run only this group (repeatable; the floor always runs): {', '.join(GROUPS)}")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    add_context_args(p)
    p.set_defaults(func=cmd_bench)
