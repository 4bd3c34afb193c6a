"""``python -m graspopt``: the same as the ``graspopt`` command."""

import sys

from .cli import main

sys.exit(main())
