"""The README's ```console blocks are real: every ``$ command`` in them runs (from a folder with
the shipped samples, the virtual environment as .venv and mares-analyze on PATH) and prints
exactly the lines quoted under it. ```bash blocks are instructions (installs, long benchmarks)
and are not run here."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def console_commands() -> list[tuple[str, str]]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"^```console\n(.*?)^```", text, flags=re.M | re.S):
        cmd, lines = None, []
        for line in block.splitlines():
            if line.startswith("$ "):
                if cmd is not None:
                    out.append((cmd, "\n".join(lines)))
                cmd, lines = line[2:], []
            else:
                lines.append(line)
        if cmd is not None:
            out.append((cmd, "\n".join(lines)))
    return out


COMMANDS = console_commands()


def test_the_readme_quotes_commands():
    assert len(COMMANDS) >= 8


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    (d / "sample_logs").symlink_to(ROOT / "sample_logs")
    (d / ".venv").symlink_to(Path(sys.executable).parent.parent)
    return d


@pytest.mark.parametrize("cmd,expected", COMMANDS, ids=[c for c, _ in COMMANDS])
def test_readme_command_prints_what_is_quoted(cmd, expected, workdir):
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    r = subprocess.run(["bash", "-c", cmd], cwd=workdir, env=env, capture_output=True, text=True, timeout=300)
    assert (r.stdout + r.stderr).rstrip("\n") == expected.rstrip("\n"), (cmd, r.stdout, r.stderr)
