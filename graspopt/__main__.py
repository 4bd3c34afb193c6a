"""``python -m graspopt``: the same as the ``graspopt`` command."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the package imports
    sys.stderr.write("graspopt: interrupted\n")
    sys.exit(130)

sys.exit(main())
