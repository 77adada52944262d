"""The one compiled extension of blink: the C entry of PLDP's general solver (pipeline/mpc/_entry.c).

It is optional: without a C compiler (or Python's headers) the install goes on and pipeline.mpc.dense calls the
kernel through numba's dispatcher instead (the same answers, ~2 us slower a call;
benchmarks/bench_general_qp.py prints which entry it measured). After editing pipeline/mpc/_entry.c, run
`pip install -e .` again (or `python setup.py build_ext --inplace`). Everything else is in pyproject.toml.
"""

import warnings

from setuptools import Extension, setup

try:  # a build requirement (pyproject.toml); absent only in a build without isolation and without numpy
    import numpy
except ImportError:
    numpy = None
    warnings.warn("numpy is not installed: the C entry of PLDP's general solver is not built", stacklevel=1)

setup(ext_modules=[] if numpy is None else [
    Extension("pipeline.mpc._entry", ["pipeline/mpc/_entry.c"], include_dirs=[numpy.get_include()], optional=True)])
