# Earthquake-then-tsunami simulation of a real city (Fujita et al.): every conversion arrow of the
# Common City Data figure is one rule. See DESIGN notes in README.md and workflow/rules/*.smk.
import glob
import os

from scripts.configuration import validate_config

configfile: "config/config.yaml"
report: "workflow/report/workflow.rst"

# Validate once, fill defaults; the error names the offending key and the config file(s).
validate_config(config, source=", ".join(str(f) for f in workflow.configfiles) or "config")

RESULTS = os.path.join(config["results_dir"], config["scenario"])
CCD = os.path.join(RESULTS, "ccd")
FIGURES = os.path.join(RESULTS, "figures")
LOGS = os.path.join("logs", config["scenario"])
BENCH = os.path.join("benchmarks", "out", config["scenario"])
SHAPE_EXT = (".shp", ".shx", ".dbf", ".prj", ".cpg", ".provenance.json")


def source_files(sources):
    """Expand the `path` of each source (file, folder or glob) into a sorted list of files."""
    files = []
    for src in sources:
        p = src["path"]
        if os.path.isdir(p):
            found = sorted(f for f in glob.glob(os.path.join(p, "*")) if os.path.isfile(f))
        elif any(ch in p for ch in "*?["):
            found = sorted(glob.glob(p))
        else:
            found = [p]
        if not found:
            raise ValueError(f"{p}: no input files found (config source path) -- fix the path")
        files += found
    return files


include: "workflow/rules/city.smk"
include: "workflow/rules/seismic.smk"
include: "workflow/rules/tsunami.smk"
include: "workflow/rules/sph.smk"
include: "workflow/rules/products.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/validation.smk"


rule all:
    default_target: True
    input:
        rules.city.input,
        rules.seismic.input,
        rules.tsunami_setup.input,
        rules.products.input,
        rules.figures.input,
