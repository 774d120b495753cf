#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Point the ROS message wheels' CMake exports at this interpreter.

The ros-jazzy-* message wheels are built in a manylinux container, and their installed
``*__rosidl_generator_pyExport.cmake`` files name that container's Python and numpy include
directories (``/opt/python/cp311-cp311/...``). CMake refuses to generate any package that
depends on those messages until the paths exist, so we rewrite them to this interpreter's
include directory and numpy's. Only files below ``sys.prefix`` (the project's .venv) are
touched, and running it twice changes nothing the second time.
"""
import pathlib
import re
import sys
import sysconfig

import numpy

# The wheel builder's prefix, e.g. /opt/python/cp311-cp311
BUILDER_PREFIX = r'/opt/python/cp3\d+-cp3\d+'
PYTHON_INCLUDE = re.compile(BUILDER_PREFIX + r'/include/python3\.\d+')
NUMPY_INCLUDE = re.compile(
    BUILDER_PREFIX + r'/lib/python3\.\d+/site-packages/numpy/(?:_core|core)/include')


def main() -> int:
    prefix = pathlib.Path(sys.prefix)
    if prefix == pathlib.Path(sys.base_prefix):
        print('repair_wheel_cmake: refusing to edit a non-virtualenv Python', file=sys.stderr)
        return 1
    python_include = sysconfig.get_paths()['include']
    numpy_include = numpy.get_include()
    repaired = 0
    for path in sorted((prefix / 'share').glob('*/cmake/*.cmake')):
        text = path.read_text()
        new = NUMPY_INCLUDE.sub(numpy_include, PYTHON_INCLUDE.sub(python_include, text))
        if new != text:
            path.write_text(new)
            repaired += 1
    left = [p for p in (prefix / 'share').glob('*/cmake/*.cmake')
            if re.search(BUILDER_PREFIX, p.read_text())]
    if left:
        print(f'repair_wheel_cmake: unrepaired builder paths remain in {left}', file=sys.stderr)
        return 1
    print(f'repair_wheel_cmake: {repaired} CMake export file(s) repaired in {prefix}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
