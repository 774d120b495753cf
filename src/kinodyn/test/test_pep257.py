# SPDX-License-Identifier: Apache-2.0
"""ament_pep257 (pydocstyle with ament's convention) on the whole kinodyn package."""
from pathlib import Path

from ament_pep257.main import main
import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1]     # as in test_flake8.py


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    # The findings are printed to stderr (pytest shows them under "Captured stderr").
    assert main(argv=[str(PACKAGE_DIR)]) == 0, 'Found code style errors / warnings'
