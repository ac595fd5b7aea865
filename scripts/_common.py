"""What every rule script shares: logging to the rule's log file and the provenance line."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from ccd.provenance import history_line

LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def setup_logging(log_path=None, level=logging.INFO) -> logging.Logger:
    """Log to ``log_path`` (if given) and to stderr; returns the root logger."""
    root = logging.getLogger()
    root.setLevel(level)
    for h in list(root.handlers):
        root.removeHandler(h)
    handlers = [logging.StreamHandler(sys.stderr)]
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    for h in handlers:
        h.setFormatter(logging.Formatter(LOG_FORMAT))
        root.addHandler(h)
    return root


def snakemake_history(smk) -> str:
    """The provenance line of a Snakemake job (rule, inputs, params)."""
    params = {k: v for k, v in smk.params.items()}
    return history_line(smk.rule, list(smk.input), params)


def snakemake_log(smk):
    """The job's first log file, or None."""
    return smk.log[0] if len(smk.log) else None
