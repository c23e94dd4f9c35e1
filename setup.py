"""Python package set-up for catkin (``catkin_python_setup()``); not for ``pip install``."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import find_packages, setup

# Every package under src/ (a new subpackage is installed without editing this list).
setup(**generate_distutils_setup(packages=find_packages("src"), package_dir={"": "src"}))
