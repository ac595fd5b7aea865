# Earthquake-then-tsunami simulation of a real city (Fujita et al.): every conversion arrow of the
# Common City Data figure is one rule. See README.md and workflow/rules/*.smk.
import os

from scripts.configuration import validate_config

configfile: "config/config.yaml"
report: "workflow/report/workflow.rst"

# Validate once, fill defaults; the error names the offending key and the file and line holding it.
validate_config(config, source=", ".join(str(f) for f in workflow.configfiles) or "config",
                # lowest precedence first: the configfile: directive, then --configfile in order
                files=sorted(workflow.configfiles, key=lambda f: str(f) != "config/config.yaml"))

RESULTS = os.path.join(config["results_dir"], config["scenario"])
CCD = os.path.join(RESULTS, "ccd")
FIGURES = os.path.join(RESULTS, "figures")
LOGS = os.path.join("logs", config["scenario"])
BENCH = os.path.join("benchmarks", "out", config["scenario"])
SHAPE_EXT = (".shp", ".shx", ".dbf", ".prj", ".cpg", ".provenance.json", ".gpkg")
# The tsunami cases, here only: the city as built, and after the seismic stage's arrow (iv)
CASES = ("intact", "damaged")


wildcard_constraints:
    case="|".join(CASES),


include: "workflow/rules/common.smk"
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
