# SPDX-License-Identifier: Apache-2.0
"""
kinodyn's Fast DDS profile (share/kinodyn/config/fastdds_profile.xml) for the IK nodes.

A solve_ik_batch answer of megabytes passes through the node's shared-memory segment and can
overwrite a small solve_ik answer that its client has not read yet. Fast DDS repairs the loss
when the client learns of it, at the node's next heartbeat: every 3 s by default, so a solve_ik
call made beside a batch of 10^5 poses could wait seconds (BENCHMARKS.md, section 3). The profile
makes the node's writers send their heartbeat every 20 ms.

:func:`use_kinodyn_profile` points Fast DDS at the profile, in the node's own process, before
rclpy.init, unless something else configures Fast DDS already: a profiles file named by
``FASTRTPS_DEFAULT_PROFILES_FILE`` or a ``DEFAULT_FASTRTPS_PROFILES.xml`` in the working
directory, the files Fast DDS 2.14 reads (the user's choice wins), or another rmw.
"""
import os
from pathlib import Path
from typing import MutableMapping

from ament_index_python.packages import get_package_share_directory

PROFILE_FILE = 'fastdds_profile.xml'
# What Fast DDS 2.14 (Jazzy) reads besides the code: the file this variable names, then the file
# of this name in the working directory unless SKIP_DEFAULT_XML_FILE is 1.
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
WORKING_DIRECTORY_FILE = 'DEFAULT_FASTRTPS_PROFILES.xml'
SKIP_VARIABLE = 'SKIP_DEFAULT_XML_FILE'
FAST_DDS_RMWS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')   # '': the default


def profile_path() -> str:
    """Return the installed profile's path."""
    return str(Path(get_package_share_directory('kinodyn')) / 'config' / PROFILE_FILE)


def use_kinodyn_profile(environ: MutableMapping[str, str] = os.environ,
                        working_directory: str = '.') -> str:
    """
    Point Fast DDS at kinodyn's profile unless it is configured already; return what was done.

    Sets ``FASTRTPS_DEFAULT_PROFILES_FILE`` in ``environ`` (the process's environment: call it
    before rclpy.init). Returns one sentence for the node's log.
    """
    rmw = environ.get('RMW_IMPLEMENTATION', '')
    if rmw not in FAST_DDS_RMWS:
        return f"middleware {rmw}: kinodyn's Fast DDS profile does not apply"
    configured = ([f'{PROFILE_VARIABLE}={environ[PROFILE_VARIABLE]}']
                  if environ.get(PROFILE_VARIABLE) else [])
    if environ.get(SKIP_VARIABLE) != '1' and _is_file(Path(working_directory)
                                                      / WORKING_DIRECTORY_FILE):
        configured.append(f'{WORKING_DIRECTORY_FILE} in the working directory')
    if configured:
        return (f"Fast DDS is configured by {' and '.join(configured)}: kinodyn's profile "
                'is not applied (a solve_ik answer lost behind a large batch answer is sent '
                "again at that profile's heartbeat period, 3 s by default)")
    try:
        path = profile_path()
    except (LookupError, ValueError) as exc:      # (PackageNotFoundError is a LookupError)
        return f"kinodyn's Fast DDS profile is not installed ({exc}): Fast DDS's defaults"
    if not _is_file(Path(path)):
        return f"kinodyn's Fast DDS profile {path} is missing: Fast DDS's defaults"
    environ[PROFILE_VARIABLE] = path
    return f'Fast DDS profile {path}: a lost answer is sent again at its short heartbeat period'


def _is_file(path: Path) -> bool:
    """Return whether ``path`` is a file; False where it cannot be looked at (EACCES)."""
    try:
        return path.is_file()
    except OSError:
        return False
