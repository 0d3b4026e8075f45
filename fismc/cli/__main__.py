"""``python -m fismc.cli``."""

import sys

from . import main

sys.exit(main())
