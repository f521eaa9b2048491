"""The README's Python example runs as written (the README shows this block, so it must work)."""
import os
import re

import numpy as np

README = os.path.join(os.path.dirname(__file__), "..", "..", "README.md")


def test_readme_example_runs():
    text = open(README, encoding="utf-8").read()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    scope = {}
    exec(compile(code, "README.md (Python section)", "exec"), scope)
    assert scope["obs"]["image"].shape == (64, 64, 3) and scope["right"].dtype == np.uint8
    assert scope["depth"].shape == (64, 64) and scope["info"]["steps"] == 1
