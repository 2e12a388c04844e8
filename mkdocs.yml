# The documentation: `pip install -e '.[docs]'`, then `mkdocs serve` (http://127.0.0.1:8000) or
# `mkdocs build --strict` (site/; CI builds it so, every warning an error: .ci/run).
site_name: codesign
site_description: Co-design the body of a tendon-driven neck with what it computes
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
  navigation_depth: 3
strict: false  # CI passes --strict; a local `mkdocs serve` keeps serving through a warning

# The measurement folders keep their outputs and scripts beside their pages. The JSON, TOML and
# HTML outputs stay in the site as files to open (report.html among them); the scripts, the
# compressed databases and archives and the raw run logs are left out.
exclude_docs: |
  *.py
  *.sh
  *.gz
  *.npz
  *.db
  *.jsonl
  __pycache__/
not_in_nav: |
  convergence_foam/tables.md

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            show_source: false
            show_if_no_docstring: true
            members_order: source
            docstring_style: google
            heading_level: 2
            # The docstrings' Sphinx roles (:func:`x`) as cross-references (run from the repository root)
            extensions:
              - docs/sphinx_roles.py:SphinxRoles

nav:
  - Home: index.md
  - User guide:
      - Commands: guide/commands.md
      - Studies and storages: guide/studies.md
      - Failure modes: guide/failures.md
      - Hardware: guide/hardware.md
      - Robot logs: guide/robot.md
      - Log format: logs.md
      - Reproducing the paper: guide/reproduction.md
      - The repository and its checks: guide/development.md
  - Model and scores:
      - The model: model/model.md
      - Readout and scores: model/scores.md
      - Equation index: equations.md
  - Measurements:
      - Overview: measurements/index.md
      - Paper reproduction: reproduction/README.md
      - Reproduction verdicts: reproduction/VERDICTS.md
      - Reproduction provenance: reproduction/PROVENANCE.md
      - Stored trials: reproduction/stored/README.md
      - Does the evaluation rank designs?: measurements/ranking.md
      - The noise grid: noise_grid/README.md
      - The noise grid on issue 24's model: noise_grid/issue24/README.md
      - Multi-fidelity search: measurements/pruning.md
      - Throughput: measurements/throughput.md
      - Time step and integrator: convergence.md
      - Readout strength: readout_strength/README.md
      - Samples per interval: interval_samples/README.md
      - The plate: plate.md
      - Rest posture: physical_model/rest_posture.md
      - Part space: part_space/README.md
      - Identifying the built body: identify/README.md
      - IPC against the task: ipc/README.md
  - API reference:
      - Overview: api/index.md
      - codesign.design: api/design.md
      - codesign.sim: api/sim.md
      - codesign.readout: api/readout.md
      - codesign.score: api/score.md
      - codesign.robot: api/robot.md
      - codesign.parts: api/parts.md
      - codesign.store: api/store.md
      - codesign.search: api/search.md
