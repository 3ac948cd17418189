"""``python -m dmfb`` runs the command line."""

import sys

from dmfb.cli import main

sys.exit(main())
