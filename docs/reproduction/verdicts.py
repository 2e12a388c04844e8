"""Write the verdict table of the published reproduction (Markdown on stdout) from its
``claims.json``: per claim, the verdict and the reason in the paper's setting and in the realistic
one, as ``codesign report`` computed them (no number is typed here).

Usage: python docs/reproduction/verdicts.py docs/reproduction/claims.json > docs/reproduction/VERDICTS.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

SETTINGS = (("paper_setting", "the paper's setting (noise off, its contact)"), ("realistic", "realistic"))


def _cell(text: str) -> str:
    """``text`` in one Markdown table cell."""
    return " ".join(text.split()).replace("|", "/")


def verdicts(claims: list[dict[str, object]]) -> str:
    """The Markdown page: one table, a row per claim and setting."""
    lines = [
        "# The verdicts, by setting",
        "",
        "Generated from [`claims.json`](claims.json) by `python docs/reproduction/verdicts.py"
        " docs/reproduction/claims.json`; each reason is the report's own, computed from the"
        " stored studies ([the reproduction](README.md)).",
        "",
        "| claim | setting | verdict | reason |",
        "|---|---|---|---|",
    ]
    for c in claims:
        for key, name in SETTINGS:
            block = c[key]
            assert isinstance(block, dict)
            claim = f"{c['claim']} {_cell(str(c['title']))}"
            lines.append(f"| {claim} | {name} | {block['verdict']} | {_cell(str(block['reason']))} |")
    return "\n".join(lines) + "\n"


def main(path: str) -> None:
    sys.stdout.write(verdicts(json.loads(Path(path).read_text())))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python docs/reproduction/verdicts.py CLAIMS.json")
    main(sys.argv[1])
