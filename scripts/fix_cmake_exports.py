"""Point the ROS wheels' CMake exports at this venv's Python and numpy include directories.

The ros-jazzy-* wheels were built in a manylinux container; their `*Export.cmake` files name
`/opt/python/cp3XX-cp3XX/include/python3.X` and `.../site-packages/numpy/_core/include` as
INTERFACE_INCLUDE_DIRECTORIES.  Those paths do not exist here, and CMake refuses to configure a
package (nlg_msgs) that links the generated Python typesupport.  This rewrites them, in place and
only inside the venv (sys.prefix), to the running interpreter's directories.  Idempotent.

Run with the venv's python: `.venv/bin/python scripts/fix_cmake_exports.py`.
"""
import pathlib
import re
import sys
import sysconfig

import numpy

PYTHON_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+t?/include/python3\.\d+t?')
NUMPY_INCLUDE = re.compile(
    r'/opt/python/cp3\d+-cp3\d+t?/lib/python3\.\d+t?/site-packages/numpy/_core/include')


def main() -> int:
    prefix = pathlib.Path(sys.prefix)
    if prefix == pathlib.Path(sys.base_prefix):
        print('fix_cmake_exports: refusing to edit a non-venv interpreter prefix', sys.prefix)
        return 2
    python_include = sysconfig.get_paths()['include']
    numpy_include = numpy.get_include()
    changed = 0
    for path in sorted((prefix / 'share').glob('*/cmake/*.cmake')):
        text = path.read_text()
        if '/opt/python/' not in text:
            continue
        fixed = PYTHON_INCLUDE.sub(python_include, NUMPY_INCLUDE.sub(numpy_include, text))
        if fixed != text:
            path.write_text(fixed)
            changed += 1
    print(f'fix_cmake_exports: {changed} file(s) now use {python_include} and {numpy_include}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
