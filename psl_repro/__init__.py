"""psl_repro: a reproduction of Billing, Svensson, Lowe & Ziemke (2016).

*Finding Your Way from the Bed to the Kitchen: Reenacting and Recombining
Sensorimotor Episodes Learned from Human Demonstration*, Frontiers in Robotics
and AI 3:9.

The PSL learner itself lives in :mod:`psl_repro.psl` and depends on numpy only.
"""

try:  # written by setuptools-scm when the package is built or installed (pyproject.toml)
    from psl_repro._version import version as __version__
except ImportError:  # a source tree that was never installed
    __version__ = "0+unknown"
