"""Python package set-up for catkin (``catkin_python_setup()``); not for ``pip install``."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["trajectory_tracking", "trajectory_tracking.cli",
                                           "trajectory_tracking.experiments", "trajectory_tracking.nodes"],
                                 package_dir={"": "src"}))
