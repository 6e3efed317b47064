"""Walk the table of entry point x solver x implementation in docs/guide/solvers.md: every row
that says it runs reaches the end of its horizon, every row that says it is refused is refused
with the words it quotes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import mascot

TABLE = Path(__file__).resolve().parents[1] / "docs" / "guide" / "solvers.md"


def _rows() -> list[tuple[str, str, str, str]]:
    rows = []
    for line in TABLE.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and cells[0].startswith("`simulate"):
            rows.append((cells[0].strip("`"), cells[1].strip("`"), cells[2].strip("`"), cells[3]))
    return rows


ROWS = _rows()


def test_the_table_covers_every_entry_point_and_both_outcomes():
    assert {r[0] for r in ROWS} == {"simulate", "simulate_batch", "simulate_by_follower"}
    assert sum(r[3] == "runs" for r in ROWS) >= 10 and sum(r[3].startswith("refused") for r in ROWS) >= 3


def _keywords(text: str) -> dict:
    return eval(f"dict({text})", {})  # the table's own cells: keyword arguments written out


@pytest.mark.parametrize("entry, solver, implementation, outcome", ROWS, ids=[" ".join(r[:3]) for r in ROWS])
def test_each_combination_runs_or_is_refused_as_the_table_says(entry, solver, implementation, outcome):
    problem = mascot.case1()
    sampled = implementation != "continuous"
    # The digital runs use the filtered alpha-dot (what a sampled controller can compute).
    controller = mascot.Scheme1(alpha_dot="filtered") if sampled else mascot.paper_controller()
    impl = mascot.Implementation(**_keywords(implementation)) if sampled else None

    def call():
        options = mascot.SolverOptions(**_keywords(solver))
        if entry == "simulate":
            return [mascot.simulate(problem, controller, t1=0.02, solver=options, implementation=impl)]
        function = getattr(mascot, entry)
        batch = function(problem, controller, [{}], t1=0.02, solver=options, implementation=impl, keep_results=True)
        return batch.results

    if outcome == "runs":
        for result in call():
            assert result.success, result.message
            assert result.attrs["solver_method"] == mascot.SolverOptions(**_keywords(solver)).method
    else:
        words = re.fullmatch(r'refused: "(.+)"', outcome)
        assert words is not None, outcome
        with pytest.raises(ValueError, match=re.escape(words.group(1))):
            call()
