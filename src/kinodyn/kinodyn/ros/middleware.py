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
environment variable or in the working directory (the user's choice wins), or another rmw.
"""
import os
from pathlib import Path
from typing import MutableMapping

from ament_index_python.packages import get_package_share_directory

PROFILE_FILE = 'fastdds_profile.xml'
# Fast DDS 2.x reads the first; Fast DDS 3 the second
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
# the files Fast DDS loads from the working directory when no variable names one
WORKING_DIRECTORY_FILES = ('DEFAULT_FASTRTPS_PROFILES.xml', 'DEFAULT_FASTDDS_PROFILES.xml')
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
    named = [f'{name}={environ[name]}' for name in PROFILE_VARIABLES if environ.get(name)]
    present = [name for name in WORKING_DIRECTORY_FILES
               if (Path(working_directory) / name).is_file()]
    if named or present:
        return (f"Fast DDS is configured by {', '.join(named + present)}: kinodyn's profile "
                'is not applied (a solve_ik answer lost behind a large batch answer is sent '
                "again at that profile's heartbeat period, 3 s by default)")
    try:
        path = profile_path()
    except (LookupError, ValueError) as exc:      # (PackageNotFoundError is a LookupError)
        return f"kinodyn's Fast DDS profile is not installed ({exc}): Fast DDS's defaults"
    if not Path(path).is_file():
        return f"kinodyn's Fast DDS profile {path} is missing: Fast DDS's defaults"
    environ[PROFILE_VARIABLES[0]] = path
    return f'Fast DDS profile {path}: a lost answer is sent again at its short heartbeat period'
