"""scripts/mutation.py's bookkeeping: mutant names, diffs, and the survivors' reasons."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mutation():
    spec = importlib.util.spec_from_file_location("mutation", ROOT / "scripts" / "mutation.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["mutation"] = module  # its dataclass looks itself up there
    spec.loader.exec_module(module)
    yield module
    del sys.modules["mutation"]


def test_mutant_names_become_functions_and_methods(mutation):
    assert (
        mutation._function("retarget_lib.cost.x_check_weights__mutmut_6", "cost") == "check_weights"
    )
    name = "retarget_lib.rnn.batched.xǁStackedLSTMǁexport__mutmut_12"
    assert mutation._function(name, "rnn/batched") == "StackedLSTM.export"


def test_a_diff_gives_its_removed_and_added_text_squeezed(mutation):
    diff = "--- a\n+++ b\n@@ -1 +1 @@\n     x = 1\n-    y  =  f(x,  2)\n+    y = f(x, 3)\n"
    assert mutation._changed(diff) == ("y = f(x, 2)", "y = f(x, 3)")
    assert mutation._changed("-    names=MARKERS,\n") == ("names=MARKERS,", "")


def test_a_reason_matches_by_module_function_and_text_and_may_cover_several(mutation):
    entry = {"module": "rig", "function": "face_size", "was": "a  = 1", "now": ["a = 2", "a = 3"],
             "why": "Equivalent: because."}  # fmt: skip
    hit = mutation.Mutant("n", "survived", "face_size", "a = 1", "a = 3")
    assert mutation._reason(hit, "rig", [entry]) == "Equivalent: because."
    assert mutation._reason(hit, "cost", [entry]) is None
    assert (
        mutation._reason(
            mutation.Mutant("n", "survived", "face_size", "a = 1", "a = 4"), "rig", [entry]
        )
        is None
    )
    assert mutation._is_equivalent("Equivalent: because.") and not mutation._is_equivalent(
        "Harmless: x"
    )


def test_every_reason_in_the_repository_is_complete_and_names_a_core_module(mutation):
    reasons = mutation._reasons()  # exits naming the entry that lacks a field
    assert reasons
    assert {r["module"] for r in reasons} <= set(mutation.TESTS)
    kinds = ("Equivalent", "Harmless", "Not judged by mutmut", "Not judged on a CPU-only machine")
    assert all(r["why"].startswith(kinds) for r in reasons)
    for tests in mutation.TESTS.values():
        assert all((ROOT / "tests" / t).is_file() for t in tests)
