"""``python -m rastergen`` runs the command line."""

import sys

from rastergen.cli import main

sys.exit(main())
