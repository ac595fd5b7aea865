"""One module per conversion arrow of the CCD figure; each is what its Snakemake rule runs.

The functions in these modules are what the tests import; the ``if "snakemake" in globals()`` block
at the bottom of each module is the rule's entry point.
"""
