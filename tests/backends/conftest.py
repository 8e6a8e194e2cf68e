"""The case tables beside the tests (cases.py, lighting_cases.py, raster_cases.py, hard_cases.py) are
plain modules the tests import by name: put this folder on sys.path, whatever pytest's import mode."""
import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
