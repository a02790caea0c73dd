"""``python -m aerosid`` runs the command-line interface.

The working directory that ``python -m`` puts first on ``sys.path`` has
already been removed by ``aerosid/__init__.py`` (which runs first), so nothing
in the working directory is imported in place of a module.
"""

import sys

from aerosid.cli import main

sys.exit(main())
