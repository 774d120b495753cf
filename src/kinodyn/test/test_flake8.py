# SPDX-License-Identifier: Apache-2.0
"""ament_flake8 with ament's own settings on the whole kinodyn package."""
from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

# This file is src/kinodyn/test/test_flake8.py; an explicit path checks the same files under
# `colcon test` (cwd src/kinodyn) and `make test` (cwd the workspace root).
PACKAGE_DIR = Path(__file__).resolve().parents[1]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    # ament_flake8 also turns the '.'- and '_'-names under the cwd into excludes: scope it.
    monkeypatch.chdir(PACKAGE_DIR)
    rc, errors = main_with_errors(argv=[str(PACKAGE_DIR)])
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
