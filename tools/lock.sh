#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Regenerate constraints.txt: install requirements*.txt (requirements-nodeps.txt without
# dependencies) into a scratch venv and record every
# distribution pip installed there. (The ROS wheels also carry inner egg-info entries such as
# rclpy==7.1.5 that are no PyPI distributions; they have no INSTALLER record and are skipped.)
set -euo pipefail
cd "$(dirname "$0")/.."
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
"${PYTHON:-python3}" -m venv "$scratch/venv"
"$scratch/venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r requirements.txt -r requirements-test.txt
"$scratch/venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
    -r requirements-nodeps.txt
{
  echo '# Full lock of .venv/ (pip constraints): every transitive dependency at the version tested.'
  echo '# Regenerate with tools/lock.sh after changing requirements*.txt.'
  _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 "$scratch/venv/bin/python" - <<'PY'
from importlib import metadata
pins = set()
for dist in metadata.distributions():
    if (dist.read_text('INSTALLER') or '').strip() == 'pip' and dist.metadata['Name'] != 'pip':
        pins.add(f"{dist.metadata['Name']}=={dist.version}")
print('\n'.join(sorted(pins, key=str.lower)))
PY
} > constraints.txt
echo "constraints.txt: $(grep -vc '^#' constraints.txt) pins"
