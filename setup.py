"""Package discovery (the rest of the metadata is in pyproject.toml):
every package under drake_softcto/ is found, plus models/, which installs
as drake_softcto.models (``package-dir`` in pyproject.toml)."""

from setuptools import find_packages, setup

setup(packages=find_packages(include=["drake_softcto", "drake_softcto.*"])
      + ["drake_softcto.models"])
