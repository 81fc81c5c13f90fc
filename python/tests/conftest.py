"""Shared fixtures: the `pfclab` command the results are compared with.

The command is ``$PFCLAB_BIN`` if set, else ``target/release/pfclab`` of this repository
(``cargo build --release``), else ``pfclab`` on PATH.
"""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _binary() -> str:
    env = os.environ.get("PFCLAB_BIN")
    if env:
        if not Path(env).is_file():
            raise RuntimeError(f"PFCLAB_BIN={env} is not a file")
        return env
    local = ROOT / "target" / "release" / "pfclab"
    if local.is_file():
        return str(local)
    found = shutil.which("pfclab")
    if found:
        return found
    raise RuntimeError("the tests compare with the pfclab command: build it (cargo build --release) or set PFCLAB_BIN")


class Cli:
    """Runs the command in the repository's root (where ./scenarios/ is)."""

    def __init__(self, exe: str) -> None:
        self.exe = exe

    def run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
        p = subprocess.run([self.exe, *args], cwd=ROOT, capture_output=True, text=True, env=env, timeout=900)
        if check and p.returncode != 0:
            raise AssertionError(f"pfclab {' '.join(args)} failed ({p.returncode}): {p.stderr}")
        return p

    def json(self, *args: str) -> dict:
        return json.loads(self.run(*args).stdout)

    def error(self, *args: str) -> str:
        """The message of a failing command (its `error: ...` line, without the prefix)."""
        p = self.run(*args, check=False)
        assert p.returncode != 0, f"pfclab {' '.join(args)} succeeded"
        lines = [l for l in p.stderr.splitlines() if l.startswith("error: ")]
        assert lines, p.stderr
        return lines[-1][len("error: ") :]


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli(_binary())


@pytest.fixture(autouse=True)
def _in_root(monkeypatch):
    """The module resolves names as the command does (./scenarios/ first): run in the root."""
    monkeypatch.chdir(ROOT)
