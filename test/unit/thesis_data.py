"""The thesis' reference data for the cross-check tests: the folder is named by TT_THESIS_DATA.

The data is not shipped with the repository; a test that needs it skips, saying why, when the
variable is unset or the file is missing (``make test`` sets it when the data lies beside the
checkout).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

THESIS_DATA_ENV = "TT_THESIS_DATA"
"""Environment variable naming the folder of the thesis' data (not shipped with the repository)."""


def thesis_file(name: str) -> Path:
    """A file of the thesis' data, or skip the test (with why) when it is not available."""
    folder = os.environ.get(THESIS_DATA_ENV)
    if not folder:
        pytest.skip(f"thesis data not configured: set {THESIS_DATA_ENV} to the folder of the thesis' data")
    path = Path(folder) / name
    if not path.is_file():
        pytest.skip(f"thesis data not available: {path} ({THESIS_DATA_ENV} = {folder})")
    return path
