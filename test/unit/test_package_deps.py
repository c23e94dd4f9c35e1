"""package.xml declares a rosdep key for every PyPI requirement, or says why there is none.

``requirements.txt`` is what ``make setup`` installs into the venv; ``package.xml`` is what a
ROS user's ``rosdep install`` installs (docs/INSTALL.md). The two must name the same Python
packages: each requirement maps to its rosdep key (rosdistro's ``rosdep/python.yaml``), except
those with no key there, which package.xml must explain in a comment naming them.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: requirement -> its rosdep key (None: python.yaml has none; package.xml's comment says so)
ROSDEP_KEY = {
    "numpy": "python3-numpy",
    "matplotlib": "python3-matplotlib",
    "pygame": "python3-pygame",
    "rosbags": "python3-rosbags-pip",
    "scipy": "python3-scipy",
    "osqp": None,
    # the Monte Carlo sweep's (python.yaml, 2026-08-22 snapshot: python3-tqdm only)
    "tqdm": "python3-tqdm",
    "dask": None,
    "pyarrow": None,
}


def _requirements() -> set:
    names = set()
    for line in (ROOT / "requirements.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            names.add(re.split(r"[<>=!~; \[]", line, maxsplit=1)[0].lower())
    return names


def test_every_requirement_has_its_rosdep_key_or_a_reason() -> None:
    text = (ROOT / "package.xml").read_text(encoding="utf-8")
    deps = {e.text.strip() for e in ET.fromstring(text) if e.tag.endswith("depend") and e.text}
    comments = " ".join(re.findall(r"<!--(.*?)-->", text, flags=re.S)).lower()
    reqs = _requirements()
    missing = sorted(reqs - set(ROSDEP_KEY))
    assert not missing, (f"requirements without their rosdep key in ROSDEP_KEY here (look it up in "
                         f"rosdistro's rosdep/python.yaml): {missing}")
    for name in sorted(reqs):
        key = ROSDEP_KEY[name]
        if key is None:
            assert name in comments and "no rosdep key" in comments, \
                f"{name}: no rosdep key and no reason in package.xml"
        else:
            assert key in deps, f"{name}: package.xml lacks its rosdep key {key}"
