"""The study's numbers are kept: every study cell on a tiny budget gives the recorded bytes.

The fixture (``tests/golden/study_hashes.json``) was recorded before the Runner redesign of
issue #13 and is regenerated only for an intended change of numbers (see
``tests/golden/study_hashes.py``); the REINFORCE single runs were last regenerated when they
moved onto the group's compiled kernels (issue #14), the grouped seeds when those came.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
import study_hashes

RECORDED = json.loads(study_hashes.FIXTURE.read_text(encoding="utf-8"))


# The SAC cells take about a minute each: they run with the slow tests (CI runs both), each
# on its own; the others run as one sweep (one interpreter start-up for all of them).
SLOW = [c for c in study_hashes.CELLS if "sac" in c]
FAST = [c for c in study_hashes.CELLS if c not in SLOW]


@pytest.fixture(scope="module")
def fast_cells(tmp_path_factory):
    return study_hashes.run_cells(FAST, tmp_path_factory.mktemp("cells") / "sweep")


@pytest.fixture(scope="module")
def grouped_cells(tmp_path_factory):
    return study_hashes.run_groups(list(study_hashes.GROUPED), tmp_path_factory.mktemp("groups"))


@pytest.mark.parametrize("cell", FAST)
def test_study_cell_gives_the_recorded_csv_bytes(cell, fast_cells):
    assert fast_cells[cell] == RECORDED[cell]


@pytest.mark.slow
@pytest.mark.parametrize("cell", SLOW)
def test_slow_study_cell_gives_the_recorded_csv_bytes(cell, tmp_path):
    if cell.endswith("sbx") and importlib.util.find_spec("sbx") is None:
        pytest.skip("sbx (the jax extra) is not installed")
    assert study_hashes.run_cell(cell, tmp_path / cell) == RECORDED[cell]


@pytest.mark.parametrize("grouped", study_hashes.GROUPED)
def test_study_cell_trained_as_a_group_gives_the_recorded_csv_bytes(grouped, grouped_cells):
    """How ``make reproduce`` trains REINFORCE (hydra/launcher=vectorized): docs/results' bytes."""
    assert grouped_cells[grouped] == RECORDED[grouped]


@pytest.mark.parametrize("grouped", study_hashes.GROUPED)
def test_a_single_run_is_recorded_with_its_seeds_grouped_bytes(grouped):
    """A single REINFORCE run trains as a group of one (the compiled backend) and a seed's
    numbers do not depend on its group, so the fixture's single run of seed 0 (checked by
    the test above) and seed 0 in a group of three must be the same bytes."""
    cell = grouped.removesuffix("@vectorized")
    seed0 = {k.removeprefix("seed=0/"): v for k, v in RECORDED[grouped].items() if "seed=0/" in k}
    assert RECORDED[cell] == seed0
