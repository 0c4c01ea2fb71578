"""``python -m mjgait.bench``: the same command as ``mjgait bench`` (:mod:`mjgait.cli.bench`), kept as a short form."""

import sys

from mjgait.cli.bench import main

if __name__ == "__main__":
    sys.exit(main())
