"""What every rule script shares: logging to the rule's log file and the provenance line."""

from __future__ import annotations

import csv
import glob
import logging
import os
import sys
from pathlib import Path

from ccd.errors import CCDError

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


def expand_source_path(path: str) -> tuple[list[str], bool]:
    """A config source ``path`` as files: a folder's files, a glob's matches, or the file itself.

    Returns (sorted files, whether the path named one file explicitly). The Snakefile's rule inputs
    and the scripts' readers both use this, so a rule reads exactly the files it depends on.
    """
    if os.path.isdir(path):
        found, explicit = sorted(f for f in glob.glob(os.path.join(path, "*")) if os.path.isfile(f)), False
    elif any(ch in path for ch in "*?["):
        found, explicit = sorted(glob.glob(path)), False
    else:
        found, explicit = [path], True
    if not found:
        raise CCDError(path, "no input files found", fix="check the source path in the config")
    return found, explicit


def read_csv_rows(path, columns: tuple, writer: str) -> list[dict]:
    """Rows (dicts of strings) of a CSV written by ``writer`` (a rule / script named in the fix),
    whose header must be exactly ``columns``."""
    path = Path(path)
    if not path.exists():
        raise CCDError(path, "file does not exist", fix=f"run {writer}")
    with open(path, newline="") as f:
        rd = csv.DictReader(f)
        if tuple(rd.fieldnames or ()) != tuple(columns):
            raise CCDError(path, f"columns {rd.fieldnames} are not {list(columns)}",
                           fix=f"write it with {writer}")
        return list(rd)
