"""chromium.py (the browser driver beside the tests) is a plain module the tests import by name: put
this folder on sys.path, whatever pytest's import mode."""
import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
