#!/usr/bin/env bash
# Regenerate constraints.txt from the packages installed in .venv/.
# pip freeze also lists the ROS wheels' inner egg-info names (rclpy==7.1.5, std_msgs==...),
# which are not installable distributions: keep only names that PyPI serves.
set -euo pipefail
cd "$(dirname "$0")/.."
{
  echo '# Full lock of .venv/ (pip constraints): every transitive dependency at the version tested.'
  echo '# Regenerate with tools/lock.sh after changing requirements*.txt.'
  .venv/bin/python -m pip freeze --all --exclude-editable \
    | grep -vE '^(pip|[a-z0-9]+(_[a-z0-9]+)+|rclpy|rcutils)==' \
    | sort -f
} > constraints.txt
echo "constraints.txt: $(grep -vc '^#' constraints.txt) pins"
