"""docs/python.md's worked example runs as written (at a smaller image size):
a layered material made, saved, plotted, and rendered in Mitsuba 3."""

import os
import re
import time

import numpy as np
import pytest

from conftest import ROOT

mi = pytest.importorskip("mitsuba")
pytest.importorskip("matplotlib")


def worked_example():
    text = (ROOT / "docs" / "python.md").read_text()
    section = text[text.index("## Worked example"):]
    m = re.search(r"```python\n(.*?)```", section, re.S)
    assert m, "docs/python.md: no python block after '## Worked example'"
    return m.group(1)


def test_worked_example_runs(tmp_path, monkeypatch):
    code = worked_example()
    small = code.replace('"width": 256, "height": 256', '"width": 24, "height": 24')
    small = small.replace('"sample_count": 64', '"sample_count": 4')
    assert small != code, "the example's film or sampler settings changed: update this test"
    monkeypatch.chdir(tmp_path)
    scope = {}
    try:
        exec(compile(small, "docs/python.md worked example", "exec"), scope)
    finally:
        mi.set_variant("scalar_rgb")
    # mi.util.write_bitmap writes in the background: wait for it a little
    for name in re.findall(r'"([\w.]+\.(?:fbsdf|png))"', code):
        path = tmp_path / name
        for _ in range(100):
            if path.exists() and path.stat().st_size > 0:
                break
            time.sleep(0.05)
        assert path.exists() and path.stat().st_size > 0, name
    image = np.array(scope["image"])
    # the sphere covers the middle of the image: gold under a clear coat
    # reflects more red than blue there
    centre = image[10:14, 10:14].reshape(-1, 3).mean(axis=0)
    assert np.all(np.isfinite(image)) and centre[0] > centre[2] > 0
