"""Build hook: the cffi API-mode module trainer._nl (see trainer/_build.py).

Everything else about the package lives in pyproject.toml; setup.py exists
only because cffi_modules is a setup() keyword.
"""
from setuptools import setup

setup(cffi_modules=["trainer/_build.py:ffibuilder"])
