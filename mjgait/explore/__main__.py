"""``python -m mjgait.explore``: serve the interactive explorer."""

import sys

from . import main

sys.exit(main())
