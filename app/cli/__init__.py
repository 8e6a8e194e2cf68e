"""The command line: parser.py (the parser, exit codes), common.py (what commands share), and one thin
module per command (render, check, diff, explain, lab, bench)."""


def main(argv=None) -> int:
    """`python -m app` (imported on call, so that `import app.cli` stays cheap)."""
    from .parser import main as _main
    return _main(argv)
