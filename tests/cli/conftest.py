"""`cli(*args)`: run `python -m app ARGS` in process through app.cli.main -> (exit code, stdout, stderr)."""
from __future__ import annotations

import pytest

from app.cli import main


@pytest.fixture
def cli(capsys):
    def run(*args):
        capsys.readouterr()                     # drop what earlier steps of the test printed
        try:
            rc = main([str(a) for a in args])
        except SystemExit as e:                 # argparse: --help, --version, usage errors
            rc = e.code
        out = capsys.readouterr()
        return rc, out.out, out.err
    return run
