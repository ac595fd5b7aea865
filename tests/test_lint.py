"""`snakemake --lint` on the workflow: every lint fails the test except one, deliberately accepted.

Accepted: "Specify a conda environment or container for each rule". The project is one pip-installed
package (pyproject.toml pins every dependency's lower bound) whose rules all run in that one
environment; per-rule conda environments would duplicate it, multiply the numba compile caches and
need a conda that clusters running the mpich/srun stack often do not have.
"""

import re
import subprocess
import sys

ACCEPTED = {"Specify a conda environment or container for each rule."}


def test_snakemake_lint_has_only_the_accepted_lint(root):
    res = subprocess.run([sys.executable, "-m", "snakemake", "--lint", "--snakefile",
                          str(root / "Snakefile"), "--directory", str(root)],
                         capture_output=True, text=True, timeout=300, cwd=root)
    text = res.stdout + res.stderr
    titles = set(re.findall(r"^\s+\* (.+?):\s*$", text, flags=re.M))
    assert titles, text[-2000:]  # the accepted lint is always there: the parse works
    assert titles <= ACCEPTED, sorted(titles - ACCEPTED)
