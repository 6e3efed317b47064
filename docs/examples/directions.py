"""Every control direction of Case 1.

The 256 sign patterns of (a_i1, a_i2) with the paper's magnitudes and Scheme 1 with its gains,
30 s each, in worker processes. For the docs build it runs at rtol 1e-6 without the repetition
at tighter tolerances; `mascot sweep directions-case1` (part of `mascot reproduce`) runs the same
study at rtol 1e-8 and verifies every run at 1e-10, which moves a few runs between classes.
"""

from pathlib import Path

from mascot.analysis.studies import outcomes
from mascot.studies import loads_sweep, read_table, run_sweep, write_report

SWEEP = """
name = "directions-case1-docs"
base = "case1"
directions = "all"
chunk_size = 4
rtol = 1e-6
atol = 1e-9
verify = "none"
"""

if __name__ == "__main__":  # worker processes import this script
    outcome = run_sweep(loads_sweep(SWEEP, source="directions.toml"), "study", workers=2, progress=False)
    table = read_table("study")
    print(outcomes(table).value_counts().to_string())
    write_report(table, Path("report"))
    print(Path("report/study.md").read_text().split("\n## ", 2)[1])
