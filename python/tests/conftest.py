"""pytest setup for the binding's tests.

PARALLAX_PYTHON_BUILD names the build folder's python/ directory (it holds the parallax package
and the C++ reference program); without it the tests import an installed parallax and skip the
comparisons that need the reference. scripts/test.sh sets it to build-test/cmake-gcc/python.
"""
import os
import sys

import pytest

BUILD = os.environ.get("PARALLAX_PYTHON_BUILD")
if BUILD:
    sys.path.insert(0, BUILD)


@pytest.fixture(scope="session")
def reference_exe():
    exe = os.path.join(BUILD, "parallax_python_reference") if BUILD else None
    if not exe or not os.path.exists(exe):
        pytest.skip("PARALLAX_PYTHON_BUILD does not hold parallax_python_reference (build it with CMake)")
    return exe
