"""``python -m motorbase`` and the ``motorbase`` console script.

Imports the command line (:mod:`motorbase.cli`, extra ``motorbase[cli]``) only when run, so a
core-only install (numpy + scipy, no typer/rich) gets one line naming the extra to install and
exit code 2 instead of a traceback.
"""

from __future__ import annotations

import sys

from .errors import MissingExtraError

EXIT_ERROR = 2


def main() -> None:
    """Run the command line; without the ``cli`` extra print one line and exit with code 2."""
    try:
        from .cli import main as cli_main
    except MissingExtraError as exc:
        sys.stderr.write(f"error: {exc}\n")
        raise SystemExit(EXIT_ERROR) from None
    cli_main()


if __name__ == "__main__":  # pragma: no cover
    main()
