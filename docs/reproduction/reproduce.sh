#!/usr/bin/env bash
# Regenerate the published paper reproduction in docs/reproduction/: every study of
# studies/paper/ (the realistic setting, with its checks), of studies/paper/ideal/ (the same
# studies in the paper's setting: morphologies/paper_setting.toml) and the noise model's checks,
# then the report (each claim in both settings, side by side), then the provenance (commit,
# commands, wall time per study). Studies resume: a finished study evaluates nothing, so with the
# studies already stored under runs/ this only regenerates the report.
# From scratch: about 4 h on 2 cores with two grid points at once (this machine, issue 24's model:
# 483 min of trial time summed, 205 realistic at 4 substeps, 265 in the paper's setting at 8, 13
# for the checks; PROVENANCE.md has each study's). CODESIGN names the codesign command (default
# .venv's), N_JOBS the grid points in parallel (default 2).
set -euo pipefail
cd "$(dirname "$0")/../.."
CODESIGN=${CODESIGN:-.venv/bin/codesign}
PYTHON=${PYTHON:-.venv/bin/python}
N_JOBS=${N_JOBS:-2}
STUDIES=(
    studies/paper/*.toml             # realistic: the robot's sensors and disturbances
    studies/paper/ideal/*.toml       # the paper's setting: idealized sensors (and contact)
    studies/paper/checks/*.toml
    studies/noise/*_sensitivity.toml
)
# The trials published in docs/reproduction/stored/ first, where runs/ lacks a study: the sweeps
# then resume them (python docs/reproduction/stored.py pack ... stores a partial run, too).
"$PYTHON" docs/reproduction/stored.py restore "${STUDIES[@]}"
for f in "${STUDIES[@]}"; do
    "$CODESIGN" sweep "$f" --n-jobs "$N_JOBS"
done
"$PYTHON" docs/reproduction/stored.py pack "${STUDIES[@]}"
# The report is written where the README's recipe writes it, then copied here.
"$CODESIGN" report "${STUDIES[@]}" --out runs/paper_report
"$PYTHON" docs/reproduction/provenance.py "${STUDIES[@]}" > runs/paper_report/PROVENANCE.md
cp runs/paper_report/claims.json runs/paper_report/report.html runs/paper_report/PROVENANCE.md docs/reproduction/
"$PYTHON" docs/reproduction/verdicts.py docs/reproduction/claims.json > docs/reproduction/VERDICTS.md
echo "docs/reproduction/: claims.json, report.html, PROVENANCE.md, VERDICTS.md"
