"""The command line: parser.py (the parser, exit codes), common.py (what commands share), and one thin
module per command (render, check, diff, explain, lab, bench)."""
import signal
import sys


class Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that every `finally` and cleanup on the way runs."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main(argv=None) -> int:
    """`python -m app`. Signals are handled before the heavy imports (NumPy, GL), so that Ctrl+C or
    SIGTERM at any moment ends with one line, exit 130 or 143, and no temporary file left behind."""
    signal.signal(signal.SIGTERM, _on_sigterm)
    for stream in (sys.stdout, sys.stderr):   # a file name that is not UTF-8 must never crash a print
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    try:
        from .parser import main as _main
        return _main(argv)
    except KeyboardInterrupt:
        return _interrupted("interrupted (Ctrl+C)", 130)
    except Terminated:
        return _interrupted("terminated (SIGTERM)", 143)


def _interrupted(what: str, code: int) -> int:
    files = sys.modules.get("app.files")
    if files is not None:
        files.remove_temporaries()
    print(f"error: {what}", file=sys.stderr, flush=True)
    return code
