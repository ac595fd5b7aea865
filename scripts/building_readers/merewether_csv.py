"""Merewether house CSVs (ANUGA validation case): one footprint per file, one ``x,y`` vertex per row.

No header (one non-numeric first row such as ``x,y`` is tolerated), no CRS in the file (give the
source's ``crs``; the Merewether data are UTM zone 56 S, EPSG:32756), no attributes: the file stem
is the ``src_id``. Blank lines are skipped; any other row that is not two numbers is an error
naming the line.
"""

from __future__ import annotations

import csv
import logging

from ccd.errors import CCDError

from . import register_reader
from ._base import FootprintBuilder, source_crs

log = logging.getLogger(__name__)


@register_reader("merewether_csv", extensions=(".csv",))
def read_merewether_csv(path, *, crs=None):
    """Read one polygon from ``path``."""
    pts = []
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            for lineno, row in enumerate(csv.reader(f), start=1):
                cells = [c.strip() for c in row if c.strip()]
                if not cells:
                    continue
                try:
                    if len(cells) != 2:
                        raise ValueError(f"{len(cells)} values")
                    pts.append((float(cells[0]), float(cells[1])))
                except ValueError as exc:
                    if lineno == 1 and not pts and len(cells) == 2:
                        continue  # a header row
                    raise CCDError(path, f"row {row!r} is not 'x,y' ({exc})",
                                   record=f"line {lineno}",
                                   fix="each row must be two numbers: x,y") from exc
    except UnicodeDecodeError as exc:
        raise CCDError(path, f"not a text file ({exc})", fix="expected x,y rows") from exc
    b = FootprintBuilder(path)
    src_id = path.stem
    if not pts:
        b.reject("record 0", src_id, "no vertices")
    else:
        b.add([[pts]], src_id, "record 0")
    return b.finish(source_crs(path, None, crs, log))
