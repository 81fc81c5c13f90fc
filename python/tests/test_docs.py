"""The Python snippets of the guide's page run as shown."""

import re
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parents[2] / "docs" / "src" / "python.md"
README = Path(__file__).resolve().parents[2] / "README.md"


def _blocks(path):
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


@pytest.mark.parametrize("path", [PAGE, README], ids=["python.md", "README.md"])
def test_python_blocks_run(path, tmp_path, capsys):
    blocks = _blocks(path)
    assert blocks, f"no python block in {path}"
    for code in blocks:
        exec(compile(code, f"{path.name} block", "exec"), {"__name__": "__doc__"})
    out = capsys.readouterr().out
    if path == PAGE:
        assert "plant.J2 = -1: must be a finite number > 0" in out


def test_the_example_prints_what_the_page_shows(tmp_path):
    """python/examples/spillover.py: the figure is written and the printed verdicts are the
    page's."""
    import subprocess
    import sys

    pytest.importorskip("matplotlib")
    example = PAGE.parents[2] / "python" / "examples" / "spillover.py"
    out = tmp_path / "spillover.png"
    p = subprocess.run([sys.executable, str(example), str(out)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    shown = re.search(r"It prints the verdicts.*?```text\n(.*?)```", PAGE.read_text(), flags=re.S).group(1)
    for line in shown.strip().splitlines():
        assert line in p.stdout.splitlines(), line
