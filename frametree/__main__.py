"""``python -m frametree``: the same as the ``frametree`` command."""

import sys

from ._cli import main

sys.exit(main())
