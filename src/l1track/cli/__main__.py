"""``python -m l1track.cli``: the ``l1track`` console script."""

import sys

from l1track.cli import main

sys.exit(main())
