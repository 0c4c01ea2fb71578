"""``python -m mjgait``: the ``mjgait`` command."""

import sys

from mjgait.cli import main

sys.exit(main())
