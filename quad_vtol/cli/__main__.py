"""``python -m quad_vtol.cli``: the ``quad-vtol`` command, through the console script's entry
point (:mod:`quad_vtol.console`), so that it handles signals in start-up and its pool and Dask
workers ignore Ctrl-C as the installed script's do (a Ctrl-C to a Dask sweep started this way
printed every worker's KeyboardInterrupt traceback)."""

import sys

from quad_vtol.console import main

sys.exit(main())
