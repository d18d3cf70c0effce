"""``python -m uqmob`` is the ``uqmob`` command."""

import sys

from uqmob.cli import main

if __name__ == "__main__":
    sys.exit(main())
