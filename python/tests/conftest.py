"""Shared fixtures: the repository root and the ``thinwall`` command-line tool that the
package is compared against."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    """The ``thinwall`` binary: ``$THINWALL_CLI``, or the test-profile build that cargo
    makes (and reuses) in the workspace's target directory."""
    given = os.environ.get("THINWALL_CLI")
    if given:
        path = pathlib.Path(given)
        assert path.is_file(), f"THINWALL_CLI={given} is not a file"
        return path
    subprocess.run(
        ["cargo", "build", "--quiet", "--profile", "test", "-p", "thinwall"],
        cwd=ROOT,
        check=True,
    )
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    target = pathlib.Path(json.loads(meta.stdout)["target_directory"])
    return target / "debug" / "thinwall"


def run_cli(cli: pathlib.Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Runs the tool; a failure the test did not expect shows its standard error."""
    done = subprocess.run([str(cli), *args], capture_output=True, text=True)
    if check and done.returncode != 0:
        raise AssertionError(f"thinwall {' '.join(args)} failed:\n{done.stderr}")
    return done
