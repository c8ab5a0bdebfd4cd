"""``python -m quetzal.cli``: the ``quetzal`` command without the installed script (the tests use it)."""

import sys

from quetzal.cli import main

sys.exit(main())
