"""``python -m bench``: see ``bench.cli.main``."""

import sys

from bench.cli.main import main

# guarded: Dask's worker processes (spawned) import this module as ``__mp_main__``
if __name__ == "__main__":
    sys.exit(main())
