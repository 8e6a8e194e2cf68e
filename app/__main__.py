"""`python -m app`: see app/cli."""
import sys

try:
    from .cli import main
except KeyboardInterrupt:       # Ctrl+C before the command line could even be imported
    print("error: interrupted (Ctrl+C)", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
