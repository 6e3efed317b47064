"""Every control direction of Case 1.

The 256 sign patterns of (a_i1, a_i2) with the paper's magnitudes and Scheme 1 with its gains,
30 s each, in worker processes, with the shipped study's integrator (DOP853 at rtol 1e-8, each
follower solved on its own and shared between the runs that agree upstream of it). For the docs
build it leaves out the repetition at tighter tolerances; `mascot sweep directions-case1` (part of
`mascot reproduce`) runs the same study and verifies every run at rtol 1e-10, where all 256 keep
their class.
"""

from pathlib import Path

from mascot.analysis.studies import outcomes
from mascot.studies import loads_sweep, read_table, run_sweep, write_report

SWEEP = """
name = "directions-case1-docs"
base = "case1"
directions = "all"
chunk_size = 4
method = "DOP853"
rtol = 1e-8
atol = 1e-11
solve = "by_follower"
verify = "none"
"""

if __name__ == "__main__":  # worker processes import this script
    outcome = run_sweep(loads_sweep(SWEEP, source="directions.toml"), "study", workers=2, progress=False)
    table = read_table("study")
    print(outcomes(table).value_counts().to_string())
    write_report(table, Path("report"))
    print(Path("report/study.md").read_text().split("\n## ", 2)[1])
