"""``python -m pdm2learn.cli``: the same as the ``pdm2`` console script."""

import sys

from pdm2learn.cli import main

sys.exit(main())
