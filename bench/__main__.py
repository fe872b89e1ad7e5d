"""``python -m bench``: see ``bench.cli``."""

import sys

from bench.cli import main

# guarded: Dask's worker processes (spawned) import this module as ``__mp_main__``
if __name__ == "__main__":
    sys.exit(main())
