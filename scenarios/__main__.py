"""``python -m scenarios`` = the ``wheelchair-testbed`` command."""

import sys

from scenarios.cli import main

sys.exit(main())
