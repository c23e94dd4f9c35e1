#!/usr/bin/env python3
"""Canary for tools/run_rostests.sh: a rostest whose one test always fails.

The runner runs it first and requires rostest to report the failure (exit status non-zero):
with ``rostest --text`` a failing test node still exits 0, which once hid failures.
"""
import sys
import unittest

import rostest


class Canary(unittest.TestCase):
    def test_always_fails(self) -> None:
        self.fail("canary: this failure must be reported by rostest")


if __name__ == "__main__":
    rostest.rosrun("trajectory_tracking", "canary_fails", Canary, sys.argv)
