"""``python -m codesign``: the ``codesign`` command line (:func:`codesign.app.cli.main`)."""

from __future__ import annotations

from codesign.app.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
