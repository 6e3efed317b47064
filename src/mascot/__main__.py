"""``python -m mascot``: the same as the ``mascot`` command."""

import sys

from .cli import main

sys.exit(main())
