"""``python -m dem`` is the ``tabletdem`` console script."""

import sys

from .cli import main

sys.exit(main())
