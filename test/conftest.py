"""Shared helpers: paths and parameter sets of the shipped configuration."""
import os

from dogclutch_ros.core import from_values, load_file
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, 'config')


def case_params(name, **over):
    """Params of config/<name>.yaml with file-unit overrides."""
    vals = load_file(os.path.join(CONFIG, name + '.yaml'))
    vals.update(over)
    return from_values(vals)


@pytest.fixture
def case():
    return case_params
