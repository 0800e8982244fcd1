"""``python -m app`` runs the ``planarlines`` command."""

import sys

from app.cli import main

sys.exit(main())
