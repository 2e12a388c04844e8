"""``python -m codesign``: the ``codesign`` command line (:func:`codesign.app.cli.main`)."""

from __future__ import annotations

from codesign.app.cli import main

__all__: list[str] = []  # the entry point: nothing here for other modules

if __name__ == "__main__":
    raise SystemExit(main())
