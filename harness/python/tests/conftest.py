import os
import shutil
import subprocess
import sys

import pytest


@pytest.fixture(scope="session")
def harness_command():
    """The `harness` command the package installs (the CLI in process, through the module)."""
    path = shutil.which("harness", path=os.path.dirname(sys.executable))
    if path is None:
        pytest.fail("the package's `harness` script is not installed beside this Python")
    return path


def run_cli(command, *args):
    done = subprocess.run([command, *args], capture_output=True, text=True, timeout=600)
    return done
