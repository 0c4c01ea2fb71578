"""``python -m mjgait``: the ``mjgait`` command (:mod:`mjgait.cli`).

Ctrl-C while the command is still being imported is one line and exit 130, not a traceback.
"""

import sys

try:
    from mjgait.cli import main
except KeyboardInterrupt:
    print("python -m mjgait: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main(prog="python -m mjgait"))
