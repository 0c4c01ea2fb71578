"""``python -m mjgait.explore``: serve the interactive explorer."""

import sys

from mjgait.explore import main

sys.exit(main())
