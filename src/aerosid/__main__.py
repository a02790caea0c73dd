"""``python -m aerosid`` runs the command-line interface."""

import sys

from aerosid.cli import main

sys.exit(main())
