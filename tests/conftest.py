"""Shared fixtures: small tasks that run in milliseconds."""

import pytest

import ibsr

# A 6 x 5 grid world with a wall between start and goal (top row first).
MAZE = """
.....G
.####.
......
.###..
S.....
"""


@pytest.fixture
def grid_task():
    return ibsr.Task.gridworld(MAZE)
