"""``python -m quad_vtol.cli``: the ``quad-vtol`` command."""

import sys

from quad_vtol.cli.main import main

sys.exit(main())
