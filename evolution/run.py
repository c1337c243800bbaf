"""``python -m evolution.run``: see `evolution.cli` (the library call is `evolution.evolve`)."""

import sys

from evolution.cli import main

if __name__ == "__main__":
    sys.exit(main())
