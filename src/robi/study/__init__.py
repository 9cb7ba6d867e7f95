"""Studies over the models.

The thesis' study (``thesis``), sweeps on a Dask cluster (``sweep``), the simplified-model fits
(``fit``), the control study (``control``), ROBI beside the Whipple bicycle (``compare``) and the
rider-effect study, rigid against leaning (``rider``).
"""

from robi.study.thesis import StudyOptions, run_study, write_report

__all__ = ["StudyOptions", "run_study", "write_report"]
