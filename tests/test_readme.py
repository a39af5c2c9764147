"""The README's Python example runs as written."""

import pathlib
import re

import numpy as np

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.DOTALL)
    assert blocks, "the README must keep its Python example"
    monkeypatch.chdir(tmp_path)  # it saves a file
    namespace: dict = {}
    exec(compile(blocks[0], str(README), "exec"), namespace)
    assert namespace["run"]["rewards"].shape == (6, 3600)
    assert len(namespace["runs"]) == 4
    assert namespace["frame"].dtype == np.uint8
