"""The IOOS compliance checker's CF-1.8 suite on one file, for the tests (a test extra)."""

from pathlib import Path


def cf_check(path) -> tuple[bool, str]:
    """(passed, report) of the IOOS compliance checker's cf:1.8 suite on one file."""
    import contextlib
    import io
    import tempfile

    from compliance_checker.runner import CheckSuite, ComplianceChecker

    CheckSuite.load_all_available_checkers()
    with tempfile.TemporaryDirectory() as d:
        report = Path(d) / "report.txt"
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            passed, _ = ComplianceChecker.run_checker(str(path), ["cf:1.8"], 0, "normal",
                                                      output_filename=str(report),
                                                      output_format="text")
        return passed, report.read_text()
