"""``python -m stiffflop_sim.cli``: the ``stiffflop`` command."""

import sys

from stiffflop_sim.cli import main

sys.exit(main())
