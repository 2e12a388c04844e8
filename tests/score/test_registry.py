"""The score registry (codesign.score.registry) is the one declaration every reader follows."""

from __future__ import annotations

from codesign.score import metrics
from codesign.score.evaluate import ANALYSES, SCORE_KEYS
from codesign.score.registry import (
    OBJECTIVES,
    SCORE_ANALYSES,
    SCORES,
    is_score_key,
    objective_analyses,
    objective_keys,
    score,
    stored_keys,
)
from codesign.search.analysis import SCORE_LABELS
from codesign.search.optimize import SUMMARY_SCORES, summary_scores
from codesign.search.study import IPC_OBJECTIVES, OBJECTIVE_KEYS, SCORE_NAMES
from codesign.store.record import EVALUATION_KEYS, TrialRecord


def test_every_score_is_stored_where_its_stored_name_says() -> None:
    # A score is one entry of the registry: the evaluation, the trial record and the JSON derive
    # its fields from it; only a score of the accuracy curve is a field of metrics.Scores.
    curve_fields = set(metrics.Scores._fields)
    for s in SCORES:
        keys = set(stored_keys(s))
        record = TrialRecord.from_attrs(dict.fromkeys(keys, 0.5))
        assert record.other == {} and all(getattr(record, k) == record.get(k) == 0.5 for k in keys), s
        assert set(record.attrs()) == keys and all(is_score_key(k) for k in keys), s
        if s.analysis is None:  # every evaluation computes it
            assert keys <= set(SCORE_KEYS) <= set(EVALUATION_KEYS), s
            assert s.compute is not None or keys <= curve_fields, s
        else:  # an analysis's, NaN in the evaluation without the analysis
            assert s.analysis in ANALYSES and not keys & set(SCORE_KEYS), s
            assert (s.analysis in SCORE_ANALYSES) == (s.compute is not None), s
    assert len({s.key for s in SCORES}) == len({s.short for s in SCORES}) == len(SCORES)
    assert not is_score_key("esp_index") and not is_score_key("ipc")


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
    assert objective_analyses("effective_rank") == ("rank",) and SCORE_ANALYSES == ("rank",)
    assert set(SCORE_LABELS) == {s.short for s in SCORES}
    assert SUMMARY_SCORES == {
        "learning_performance": "learning_performance", "haptic_memory": "haptic_memory",
        "lp_x_hm": "objective", "info_lp_x_hm": "information_objective",
    }  # fmt: skip
