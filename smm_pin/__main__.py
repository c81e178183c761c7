"""``python -m smm_pin`` runs the ``smm`` command."""

import sys

from .cli.main import main

sys.exit(main())
