"""The paper report: measure the paper's eight claims on stored studies and write HTML + JSON.

``results`` reads stored studies into rows, ``claims`` measures each claim (pure functions),
``investigation`` states where the model disagrees, ``figures`` draws, ``html`` writes.
"""

from codesign.app.report.claims import CLAIMS, Claim, evaluate_claims
from codesign.app.report.html import write_report
from codesign.app.report.results import ROLES, StudyResults, load_study_results

__all__ = [
    "CLAIMS",
    "ROLES",
    "Claim",
    "StudyResults",
    "evaluate_claims",
    "load_study_results",
    "write_report",
]
