"""Tables of the report as self-contained HTML pages (the Snakemake report shows HTML inline, CSV only
as a download).

* ``table_3_1.html`` -- the study's Table 3.1 "Settings of tsunami simulation": fluid properties and
  solver settings (from the config, through the rule's params) and the particle counts of each case
  (from ``particle_counts.csv`` of scripts/build_particles.py: fluid, boundary by part, total), the
  study's own numbers beside them for scale.
* any CSV table (the seismic stage's building damage summary, the flow around each building) as an
  HTML table, numbers right-aligned, with its title and source file named.
"""

import csv
import html
import logging
from pathlib import Path

from ccd.atomic import atomic_path
from ccd.errors import CCDError
from scripts._common import read_csv_rows

log = logging.getLogger("build_report_tables")

COUNT_COLUMNS = ("case", "kind", "part", "count")
STUDY_COUNTS = "fluid 3,694,981; boundary 2,218,985 (case 1, intact) and 2,180,451 (case 2, damaged)"
STYLE = ("<style>body{font-family:sans-serif;font-size:13px;margin:12px}"
         "table{border-collapse:collapse;margin-bottom:14px}"
         "th,td{border:1px solid #bbb;padding:3px 8px}th{background:#eee;text-align:left}"
         "td.n{text-align:right;font-variant-numeric:tabular-nums}caption{font-weight:bold;"
         "text-align:left;padding:4px 0}p.note{color:#555}</style>")


def read_counts(path) -> dict[tuple[str, str], int]:
    """{(kind, part): count} of one case's particle_counts.csv; returns also the case name."""
    path = Path(path)
    rows = read_csv_rows(path, COUNT_COLUMNS, "the rule build_particles (scripts/build_particles.py)")
    out, cases = {}, set()
    for i, r in enumerate(rows):
        try:
            out[(r["kind"], r["part"])] = int(r["count"])
        except ValueError as exc:
            raise CCDError(path, f"count {r['count']!r} is not an integer", record=f"row {i + 2}") from exc
        cases.add(r["case"])
    if len(cases) != 1:
        raise CCDError(path, f"rows of several cases {sorted(cases)}", fix="one case per file")
    return out


def _page(title: str, body: str) -> str:
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"{STYLE}</head><body>{body}</body></html>\n")


def _write(path, text: str) -> Path:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return Path(path)


def _fmt_setting(v) -> str:
    if v is None:
        return "auto"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(_fmt_setting(x) for x in v) + ")"
    return str(v)


def particle_table(counts_paths: dict, settings: list, out_html, history: str = "") -> Path:
    """Table 3.1: ``settings`` is a list of (group, name, value, units); ``counts_paths`` maps each case
    to its particle_counts.csv."""
    counts = {c: read_counts(p) for c, p in counts_paths.items()}
    cases = list(counts)
    rows = []
    for group, name, value, units in settings:
        rows.append(f"<tr><th>{html.escape(group)}</th><td>{html.escape(name)}</td>"
                    f"<td class='n'>{html.escape(_fmt_setting(value))}</td><td>{html.escape(units)}</td></tr>")
    settings_html = ("<table><caption>Table 3.1 (a). Settings of the tsunami simulation</caption>"
                     "<tr><th></th><th>setting</th><th>value</th><th>units</th></tr>" + "".join(rows) +
                     "</table>")
    keys = []
    for c in cases:
        for k in counts[c]:
            if k not in keys:
                keys.append(k)
    # fluid first, then the boundary parts, the boundary total, the grand total
    order = {"fluid": 0, "boundary": 1, "all": 3}
    keys.sort(key=lambda k: (order.get(k[0], 2), k[1] == "all"))
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cases)
    body = []
    for kind, part in keys:
        label = {"all": "all particles"}.get(kind, kind) if part == "all" else f"{kind}: {part}"
        if kind == "boundary" and part == "all":
            label = "boundary: all"
        if kind == "fluid" and part == "all":
            label = "fluid"
        cells = "".join(f"<td class='n'>{counts[c].get((kind, part), 0):,}</td>" for c in cases)
        body.append(f"<tr><td>{html.escape(label)}</td>{cells}</tr>")
    counts_html = ("<table><caption>Table 3.1 (b). Number of particles</caption>"
                   f"<tr><th>particles</th>{head}</tr>" + "".join(body) + "</table>"
                   f"<p class='note'>The study (1 m particles, 1,000 m x 800 m): {STUDY_COUNTS}.</p>")
    note = f"<p class='note'>{html.escape(history)}</p>" if history else ""
    out = _write(out_html, _page("Table 3.1", settings_html + counts_html + note))
    log.info("wrote %s (%s)", out_html, ", ".join(cases))
    return out


def csv_table(csv_path, out_html, title: str, max_rows: int = 2000, history: str = "") -> Path:
    """Any CSV table as an HTML table (at most ``max_rows`` rows shown; the CSV holds them all)."""
    csv_path = Path(csv_path)
    if not csv_path.exists():
        raise CCDError(csv_path, "file does not exist", fix="run the rule that writes it")
    with open(csv_path, newline="") as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    rows = list(csv.reader(lines))
    if not rows:
        raise CCDError(csv_path, "the table is empty (no header)", fix="rerun the rule that writes it")
    header, data = rows[0], [r for r in rows[1:] if r]

    def cell(v):
        try:
            float(v)
            return f"<td class='n'>{html.escape(v)}</td>"
        except ValueError:
            return f"<td>{html.escape(v)}</td>"

    body = "".join("<tr>" + "".join(cell(v) for v in r) + "</tr>" for r in data[:max_rows])
    more = (f"<p class='note'>{len(data) - max_rows} more rows in {html.escape(csv_path.name)}.</p>"
            if len(data) > max_rows else "")
    table = (f"<table><caption>{html.escape(title)}</caption><tr>" +
             "".join(f"<th>{html.escape(h)}</th>" for h in header) + f"</tr>{body}</table>{more}"
             f"<p class='note'>{len(data)} rows; source: {html.escape(csv_path.name)}</p>")
    note = f"<p class='note'>{html.escape(history)}</p>" if history else ""
    out = _write(out_html, _page(title, table + note))
    log.info("wrote %s (%d rows)", out_html, len(data))
    return out


def table_settings(tsunami: dict, sph: dict) -> list[tuple[str, str, object, str]]:
    """The rows of Table 3.1 (a) from the config sections ``tsunami`` and ``sph``."""
    s = float(tsunami["particle_spacing"])
    return [
        ("fluid properties", "density rho0", tsunami["rho0"], "kg m-3"),
        ("fluid properties", "kinematic viscosity nu", sph["nu"], "m2 s-1"),
        ("particles", "spacing dx", s, "m"),
        ("particles", "smoothing length h", s * float(tsunami["smoothing_length_factor"]), "m"),
        ("particles", "reference speed of sound c0 (auto: 10 x expected max speed)", tsunami["c0"], "m s-1"),
        ("input tsunami", "water surface level", tsunami.get("water", {}).get("level"), "m"),
        ("input tsunami", "initial velocity (vx, vy, vz)", tsunami.get("initial_velocity"), "m s-1"),
        ("time integration", "time step (auto: CFL)", sph["dt"], "s"),
        ("time integration", "CFL number", sph["cfl"], "1"),
        ("time integration", "simulated time", sph["end_time"], "s"),
        ("time integration", "frame interval", sph["frame_interval"], "s"),
        ("stabilisation", "XSPH epsilon", sph["xsph_eps"], "1"),
        ("stabilisation", "artificial viscosity alpha", sph["alpha"], "1"),
        ("stabilisation", "density diffusion", sph["density_diffusion"], ""),
    ]


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    hist = snakemake_history(smk)
    if smk.params.what == "particles":
        particle_table({"intact": smk.input.intact, "damaged": smk.input.damaged},
                       table_settings(smk.params.tsunami, smk.params.sph), smk.output[0], history=hist)
    elif smk.params.what == "csv":
        csv_table(smk.input[0], smk.output[0], smk.params.title, history=hist)
    else:
        raise ValueError(f"build_report_tables: unknown params.what {smk.params.what!r}")
