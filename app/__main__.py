"""``python -m app`` runs the ``planarlines`` command."""

import sys

from app.main import main

sys.exit(main())
