"""``python -m uavtrack``: the command line."""

import sys

from uavtrack.cli import main

sys.exit(main())
