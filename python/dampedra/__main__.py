"""``python -m dampedra``: the command line (see :mod:`dampedra.cli`)."""

import sys

from .cli import main

sys.exit(main())
