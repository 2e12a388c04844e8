"""Write the paper report: ``report.html`` (figures embedded, opens with no server),
``claims.json`` and the figures as PNG beside them (``figures/claim_<n>_<setting>.png``).
Everything is written to a staging folder first and moved into place
(:func:`codesign.app.staging.staged`), so a failed or killed report leaves nothing half-written.

Each claim is measured twice, in the paper's setting (``studies/paper/ideal/``) and in the
realistic one (``studies/paper/``), and shown side by side. ``claims.json`` holds one entry per
claim (:func:`claim_entries`)::

    {"claim": 1, "title": ..., "text": ...,
     "verdict_paper_setting": "reproduced", "verdict_realistic": "partly",
     "paper_setting": {"setting": "paper_setting", "verdict": ..., "reason": ..., "evidence": {...},
                       "studies": [...], "stale_trials": 0},
     "realistic": {...the same keys...}}

There is no top-level ``verdict`` or ``evidence`` (the file before both settings had one, for the
realistic studies): a reader of the old layout fails on the missing key instead of reading one
setting's verdict as the claim's.
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from codesign.app.report.claims import ESP_HOLDS_RAD, MARGIN, Claim, evaluate_claims
from codesign.app.report.investigation import findings
from codesign.app.report.results import SETTING_FOLDERS, SETTING_TITLES, SETTINGS, StudyResults
from codesign.app.staging import staged
from codesign.store.storage import redact_url

__all__ = ["claim_entries", "write_report"]

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1400px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
td, th { border: 1px solid #bbb; padding: 3px 8px; text-align: left; vertical-align: top; }
th { overflow-wrap: anywhere; }  /* long snake_case headers wrap instead of widening the page */
table.sides { table-layout: fixed; width: 100%; }
table.sides > tbody > tr > td { width: 50%; }
.reproduced { background: #cfc; } .partly { background: #ffd; }
.not-reproduced { background: #fcc; } .not-evaluated { background: #ddd; }
pre { background: #f6f6f6; padding: 0.6em; overflow-x: auto; font-size: 0.8em; }
img { max-width: 100%; }
"""


def _png(fig: Any) -> bytes:
    from codesign.app.plotting import pyplot

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    pyplot().close(fig)
    return buf.getvalue()


def stale_trials(c: Claim, results: Sequence[StudyResults]) -> int | None:
    """How many stored results of the studies claim ``c`` measured this code would not give
    (:attr:`StudyResults.n_stale`, summed); None where none of them could be checked."""
    counts = [r.n_stale for r in results if r.name in c.studies and r.n_stale is not None]
    return sum(counts) if counts else None


def claim_entries(
    by_setting: Mapping[str, Sequence[Claim]], results: Sequence[StudyResults]
) -> list[dict[str, Any]]:
    """The entries of ``claims.json`` (and of ``codesign report --json``): one per claim, its
    verdict in each setting named by the key (``verdict_paper_setting``, ``verdict_realistic``)
    and each setting's measurement under the setting's name (see the module docstring)."""
    numbers = sorted({c.number for claims in by_setting.values() for c in claims})
    out = []
    for n in numbers:
        per = {s: next(c for c in by_setting[s] if c.number == n) for s in by_setting}
        first = next(iter(per.values()))
        entry: dict[str, Any] = {"claim": n, "title": first.title, "text": first.text}
        entry.update({f"verdict_{s}": c.verdict for s, c in per.items()})
        for s, c in per.items():
            entry[s] = {
                "setting": s,
                "verdict": c.verdict,
                "reason": c.reason,
                "evidence": c.evidence,
                "studies": list(c.studies),
                "stale_trials": stale_trials(c, results),
            }
        out.append(entry)
    return out


def _describe_setting(setting: str, results: Sequence[StudyResults]) -> str:
    """What a setting's studies ran with, read from them: the noise their trials recorded and
    their base's contact model (the one sentence per setting the report shows)."""
    mine = [r for r in results if r.setting == setting]
    if not mine:
        return f"no study of this setting was given ({SETTING_FOLDERS.get(setting, '')})"
    noise = sorted(
        {bool(v) for r in mine for row in r.rows if (v := row.attrs.get("noise_enabled")) is not None}
    )
    said = {True: "noise on (the robot's sensors and disturbances)", False: "noise off (idealized sensors)"}
    env = [(r.base or {}).get("environment", {}) for r in mine]
    contacts = sorted({str(x.get("contact_model", "MuJoCo soft contact, the only one")) for x in env})
    noise_text = " and ".join(said[x] for x in noise) or "noise not recorded"
    studies = ", ".join(r.name for r in mine)
    return f"{noise_text}; contact model: {', '.join(contacts)}; studies: {studies}"


def write_report(
    results: Sequence[StudyResults],
    out: str | Path,
    command: str = "",
    progress: Callable[[str], None] | None = None,
) -> dict[str, list[Claim]]:
    """Measure every claim in each setting on ``results`` and write the report into ``out``;
    returns the claims by setting (:data:`codesign.app.report.results.SETTINGS`). ``command``
    (how to regenerate it) is written with any URL's password masked; ``progress``, when given,
    is called with the name of each stage as it starts (the claims, each figure)."""
    from codesign.app.report.figures import draw

    command = " ".join(redact_url(word) if "://" in word else word for word in command.split(" "))

    stage = progress or (lambda name: None)
    stage("measure the claims")
    by_setting = {s: evaluate_claims(results, s) for s in SETTINGS}
    notes = findings(results)
    out = Path(out)
    with staged(out) as tmp:
        (tmp / "figures").mkdir()
        images: dict[tuple[str, int], str] = {}
        for s, claims in by_setting.items():
            for c in claims:
                stage(f"figure of claim {c.number}, {SETTING_TITLES[s]}")
                fig = draw(c)
                if fig is None:
                    continue
                data = _png(fig)
                (tmp / "figures" / f"claim_{c.number}_{s}.png").write_bytes(data)
                images[s, c.number] = base64.b64encode(data).decode()
        entries = claim_entries(by_setting, results)
        (tmp / "claims.json").write_text(json.dumps(entries, indent=1, allow_nan=False))
        (tmp / "report.html").write_text(_html(by_setting, images, results, notes, command))
    return by_setting


def _verdict_cell(c: Claim) -> str:
    e = html.escape
    return f"<td class='{c.verdict.replace(' ', '-')}'><b>{e(c.verdict)}</b>: {e(c.reason)}</td>"


def _html(
    by_setting: Mapping[str, Sequence[Claim]],
    images: Mapping[tuple[str, int], str],
    results: Sequence[StudyResults],
    notes: list[dict[str, Any]],
    command: str,
) -> str:
    """The report page: how the claims are measured, the verdicts, the studies, each claim in
    each setting with its figure (``images``: base64 PNG by setting and claim) and evidence, and
    the ``notes`` where the model disagrees."""
    e = html.escape
    settings = list(by_setting)
    claim = {(s, c.number): c for s, cs in by_setting.items() for c in cs}
    numbers = sorted({n for _, n in claim})
    parts = [
        *_introduction(settings, results),
        *_summary(settings, numbers, claim),
        *_studies(settings, results),
    ]
    if command:
        parts.append(f"<p>Regenerate with: <code>{e(command)}</code></p>")
    for n in numbers:
        parts += _claim_section(settings, n, claim, images)
    parts.append("<h2>The model, where it disagrees</h2>")
    for note in notes:
        parts += _note(note)
    parts.append("</body></html>")
    return "\n".join(parts)


def _headings(settings: Sequence[str]) -> str:
    return "".join(f"<th>{html.escape(SETTING_TITLES[s])}</th>" for s in settings)


def _introduction(settings: Sequence[str], results: Sequence[StudyResults]) -> list[str]:
    """The page's head, how the claims are measured and what each setting is."""
    e = html.escape
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>codesign: the paper's claims</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Reproducing Nakano et al. (2025): the paper's eight claims</h1>",
        "<p>Each claim is measured on the stored studies below with a rule fixed in "
        f"<code>codesign/app/report/claims.py</code> (thresholds: a score differs at {MARGIN:g}; the ESP "
        f"holds below {ESP_HOLDS_RAD:g} rad). Verdicts follow from the numbers. Every claim is measured "
        "twice, on the studies of each setting alone, and shown side by side:</p><ul>",
    ]
    for s in settings:
        parts.append(f"<li><b>{e(SETTING_TITLES[s])}</b>: {e(_describe_setting(s, results))}</li>")
    return parts


def _summary(
    settings: Sequence[str], numbers: Sequence[int], claim: Mapping[tuple[str, int], Claim]
) -> list[str]:
    """The table of every claim's verdict in each setting."""
    parts = [f"</ul><h2>Summary</h2><table><tr><th>#</th><th>claim</th>{_headings(settings)}</tr>"]
    for n in numbers:
        cells = "".join(_verdict_cell(claim[s, n]) for s in settings)
        parts.append(f"<tr><td>{n}</td><td>{html.escape(claim[settings[0], n].title)}</td>{cells}</tr>")
    return parts


def _studies(settings: Sequence[str], results: Sequence[StudyResults]) -> list[str]:
    """The table of the studies, their compute, and warnings of studies in neither setting and
    of stale trials."""
    e = html.escape
    parts = [
        "</table><h2>Studies</h2><table><tr><th>study</th><th>role</th><th>setting</th><th>fidelity</th>"
        "<th>complete trials</th><th>failed</th><th>stale</th><th>compute [s]</th></tr>"
    ]
    total = 0.0
    for r in results:
        total += r.seconds
        stale = "not checked" if r.n_stale is None else str(r.n_stale)
        parts.append(
            f"<tr><td>{e(r.name)}</td><td>{e(r.role)}</td>"
            f"<td>{e(SETTING_TITLES.get(r.setting, r.setting))}</td><td>{e(r.fidelity)}</td>"
            f"<td>{len(r.rows)}</td><td>{r.n_failed}</td><td>{stale}</td><td>{r.seconds:.0f}</td></tr>"
        )
    parts.append(f"</table><p>Total compute (sum of trial wall times): {total:.0f} s.</p>")
    unused = [r.name for r in results if r.setting not in settings and not r.role.startswith("check_")]
    if unused:
        parts.append(
            f"<p class='not-reproduced'><b>{len(unused)} claim studies ran in neither setting</b> and "
            f"measure no claim: {e(', '.join(unused))} (noise on in some trials and off in others, or "
            "the noise and the contact model of different settings; see "
            "<code>codesign.app.report.results.setting_of</code>).</p>"
        )
    n_stale = sum(r.n_stale or 0 for r in results)
    if n_stale:
        parts.append(
            f"<p class='not-reproduced'><b>{n_stale} stored trials are stale</b>: their parameters give "
            "another evaluation under this code and study file than the one they were evaluated under "
            "(another default, study file, evaluation version, MuJoCo or NumPy), or they were stored "
            "before trials recorded their evaluation key. Their numbers are shown as stored; run the "
            "study on a new storage (<code>--storage</code>) to evaluate them again.</p>"
        )
    return parts


def _claim_section(
    settings: Sequence[str],
    n: int,
    claim: Mapping[tuple[str, int], Claim],
    images: Mapping[tuple[str, int], str],
) -> list[str]:
    """Claim ``n``: its text, and side by side per setting its verdict, figure and evidence."""
    e = html.escape
    first = claim[settings[0], n]
    parts = [
        f"<h2>Claim {n}: {e(first.title)}</h2><p><i>{e(first.text)}</i></p>",
        f"<table class='sides'><tr>{_headings(settings)}</tr><tr>",
    ]
    for s in settings:
        c = claim[s, n]
        cls = c.verdict.replace(" ", "-")
        parts.append(f"<td><p class='{cls}'><b>{e(c.verdict)}</b>: {e(c.reason)}</p>")
        if (s, n) in images:
            parts.append(
                f"<img alt='claim {n}, {e(SETTING_TITLES[s])}' src='data:image/png;base64,{images[s, n]}'>"
            )
        parts.append(
            "<details><summary>evidence</summary>"
            f"<pre>{e(json.dumps(c.evidence, indent=1))}</pre></details></td>"
        )
    parts.append("</tr></table>")
    return parts


def _note(note: Mapping[str, Any]) -> list[str]:
    """A finding where the model disagrees: its title, text and table (if any)."""
    e = html.escape
    parts = [f"<h3>{e(note['title'])}</h3><p>{e(note['text'])}</p>"]
    if note.get("table"):
        rows = note["table"]
        keys = list(rows[0])
        # A header may break after each "_" (<wbr>): many columns still fit the page.
        ths = "".join(f"<th>{e(k).replace('_', '_<wbr>')}</th>" for k in keys)
        parts.append(f"<table><tr>{ths}</tr>")
        for row in rows:
            parts.append("<tr>" + "".join(f"<td>{e(str(row.get(k)))}</td>" for k in keys) + "</tr>")
        parts.append("</table>")
    return parts
