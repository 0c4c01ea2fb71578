"""``python -m mjgait.run``: the same command as ``mjgait run`` (:mod:`mjgait.cli.run`), kept as a short form."""

import sys

from mjgait.cli.run import main

if __name__ == "__main__":
    sys.exit(main())
