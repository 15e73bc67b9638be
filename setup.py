"""Package list for setuptools (the rest of the configuration is in pyproject.toml).

Every package under deltatol/ is found at build time, so a new subpackage (deltatol/<x>/ with
an __init__.py) lands in the wheel without editing this file; the bundled robot models live in
the top-level robots/ folder and are installed as the package deltatol.robots.
"""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["deltatol", "deltatol.*"]), "deltatol.robots"],
    package_dir={"deltatol": "deltatol", "deltatol.robots": "robots"},
)
