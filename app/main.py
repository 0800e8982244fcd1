"""The ``planarlines`` program: the headless commands of :mod:`app.cli` and the window's ``gui``.

This is the one module that joins the two sides: :mod:`app.cli` never imports Qt, and the
window's command (:mod:`app.gui.command`) imports Qt only when it runs, so ``planarlines
--help`` and the headless commands start without loading Qt.  With no command, ``gui`` runs.
"""

from __future__ import annotations

import sys

from app.cli import COMMANDS, Command
from app.cli import main as cli_main
from app.gui import command as gui_command

__all__ = ["PROGRAM_COMMANDS", "main"]

PROGRAM_COMMANDS: dict[str, Command] = {
    **COMMANDS,
    "gui": Command(gui_command.add_parser, gui_command.run),
}


def main(argv=None) -> int:
    """The entry point of ``planarlines`` (and ``python -m app``)."""
    return cli_main(argv, commands=PROGRAM_COMMANDS, default="gui")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
