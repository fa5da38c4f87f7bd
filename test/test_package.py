"""What a colcon workspace needs of the package metadata (issue 10: colcon test)."""
from distutils.core import run_setup
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_colcon_test_finds_pytest():
    # colcon runs pytest for an ament_python package only when setup.py names it as a test
    # dependency (extras_require['test'] or tests_require); otherwise it falls back to
    # unittest, which collects none of these tests
    cwd = os.getcwd()
    try:
        dist = run_setup(os.path.join(ROOT, 'setup.py'), stop_after='init')
    finally:
        os.chdir(cwd)
    wanted = list((dist.extras_require or {}).get('test', [])) + \
        list(getattr(dist, 'tests_require', None) or [])
    assert 'pytest' in wanted
