"""Coordinate reference systems through pyproj.

A CRS is given in the config as anything pyproj understands (``"EPSG:6678"``, a WKT string, a PROJ
string). CCD layers must be in a *projected* CRS whose axis unit is the metre.
"""

from __future__ import annotations

from pyproj import CRS, Transformer

from ccd.errors import CCDError


def resolve_crs(spec, *, source: str = "config", require_projected: bool = False) -> CRS:
    """Parse ``spec`` into a :class:`pyproj.CRS`; with ``require_projected`` insist on metres."""
    if isinstance(spec, CRS):
        crs = spec
    else:
        try:
            crs = CRS.from_user_input(spec)
        except Exception as exc:  # pyproj raises CRSError with a terse message
            raise CCDError(source, f"cannot parse the CRS {spec!r} ({exc})",
                           fix="give an EPSG code such as 'EPSG:6678' or a WKT string") from exc
    if require_projected:
        if not crs.is_projected:
            raise CCDError(source, f"CRS {crs.name!r} is not projected",
                           fix="CCD layers need a projected CRS in metres, e.g. a UTM zone or "
                               "JGD2011 plane rectangular (EPSG:6669-6687)")
        units = {ax.unit_name for ax in crs.axis_info[:2]}
        if not units <= {"metre", "meter"}:
            raise CCDError(source, f"CRS {crs.name!r} has axis units {sorted(units)}, not metres",
                           fix="choose a projected CRS in metres")
    return crs


def transformer(src, dst) -> Transformer:
    """A transformer with traditional GIS axis order (x = easting/longitude, y = northing/latitude)."""
    return Transformer.from_crs(resolve_crs(src), resolve_crs(dst), always_xy=True)
