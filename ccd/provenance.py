"""Provenance: what every CCD output carries in its metadata (inputs, config values, version)."""

from __future__ import annotations

import datetime as _dt
import json

__version__ = "0.1.0"


def history_line(rule: str, inputs=(), params: dict | None = None) -> str:
    """One CF ``history`` line: ``<UTC time> tsunamicity <version> rule=<rule> inputs=[..] params={..}``."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    inputs = [str(i) for i in (inputs if isinstance(inputs, (list, tuple)) else [inputs])]
    text = f"{stamp} tsunamicity {__version__} rule={rule} inputs={json.dumps(inputs)}"
    if params:
        text += f" params={json.dumps(params, sort_keys=True, default=str)}"
    return text
