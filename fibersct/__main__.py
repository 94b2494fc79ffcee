"""``python -m fibersct``: the same command line as the ``fibersct`` script."""

import sys

from fibersct.cli import main

if __name__ == "__main__":
    sys.exit(main())
