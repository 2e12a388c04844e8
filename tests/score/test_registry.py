"""The score registry (codesign.score.registry) is the one declaration every reader follows."""

from __future__ import annotations

import dataclasses

from codesign.score import metrics
from codesign.score.evaluate import ANALYSES, SCORE_KEYS, Evaluation
from codesign.score.registry import OBJECTIVES, SCORES, objective_analyses, objective_keys, score
from codesign.search.analysis import SCORE_LABELS
from codesign.search.optimize import SUMMARY_SCORES, summary_scores
from codesign.search.study import IPC_OBJECTIVES, OBJECTIVE_KEYS, SCORE_NAMES
from codesign.store.record import EVALUATION_KEYS, TrialRecord


def _names(cls: type) -> set[str]:
    if dataclasses.is_dataclass(cls):
        return {f.name for f in dataclasses.fields(cls)}
    return set(cls._fields)  # type: ignore[attr-defined]  # a NamedTuple


def test_every_score_is_stored_where_its_stored_name_says() -> None:
    record, evaluation, scores = _names(TrialRecord), _names(Evaluation), _names(metrics.Scores)
    for s in SCORES:
        keys = {s.key, f"{s.key}_se"} if s.has_se else {s.key}
        assert keys <= record, s  # a trial attribute, with its SE
        if s.analysis is None:  # every evaluation computes it: a field of the evaluation and the scores
            assert keys <= evaluation and keys <= scores, s
        else:  # an analysis's: read from its extras by a property, NaN without the analysis
            assert s.analysis in ANALYSES and isinstance(getattr(Evaluation, s.key), property), s
    assert len({s.key for s in SCORES}) == len({s.short for s in SCORES}) == len(SCORES)
    assert set(SCORE_KEYS) <= set(EVALUATION_KEYS)


def test_score_keys_keep_the_stored_order() -> None:
    # The order of evaluate --json and of the trial records written before the registry existed.
    assert SCORE_KEYS == (
        "learning_performance", "learning_performance_se", "haptic_memory", "haptic_memory_se",
        "objective", "objective_se", "learning_probability", "learning_probability_se",
        "haptic_probability", "haptic_probability_se", "learning_information_bits",
        "learning_information_bits_se", "haptic_information_bits", "haptic_information_bits_se",
        "information_objective", "information_objective_se",
    )  # fmt: skip


def test_objectives_and_their_readers_follow_the_registry() -> None:
    for objective, terms in OBJECTIVES.items():
        assert all(score(t).objective for t in terms) and 1 <= len(terms) <= 2
        assert OBJECTIVE_KEYS[objective] == objective_keys(objective) == tuple(SCORE_NAMES[t] for t in terms)
        assert set(summary_scores(objective).values()) >= set(objective_keys(objective))
    assert set(IPC_OBJECTIVES) == {"ipc", "memory_capacity", "ipc_pareto"}
    assert objective_analyses("ipc_pareto") == ("ipc",) and objective_analyses("pareto") == ()
    assert set(SCORE_LABELS) == {s.short for s in SCORES}
    assert SUMMARY_SCORES == {
        "learning_performance": "learning_performance", "haptic_memory": "haptic_memory",
        "lp_x_hm": "objective", "info_lp_x_hm": "information_objective",
    }  # fmt: skip
