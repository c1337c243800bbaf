"""``python -m evolution.methods``: see `evolution.methods.cli`."""

import sys

from evolution.methods.cli import main

if __name__ == "__main__":
    sys.exit(main())
