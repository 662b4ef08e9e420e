"""The README's quoted outputs are what its commands print today.

Every fenced block that follows a line "`petrel-mj ...` prints:" (or "`python ...`
prints:") is compared, line by line, with the output of that command run now.
"""
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")
_QUOTE = re.compile(r"^`((?:petrel-mj|python) [^`]+)` prints:\s*\n```[a-z]*\n(.*?)\n```", re.S | re.M)
QUOTES = _QUOTE.findall(README)


def test_the_readme_quotes_outputs():
    assert len(QUOTES) >= 3, [q[0] for q in QUOTES]


@pytest.mark.parametrize("command, quoted", QUOTES, ids=[q[0] for q in QUOTES])
def test_a_quoted_output_is_what_the_command_prints(command, quoted):
    argv = shlex.split(command)
    if argv[0] == "petrel-mj":
        argv = [sys.executable, "-m", "petrel_mj.cli"] + argv[1:]
    else:
        argv = [sys.executable] + argv[1:]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=900, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    printed = [line.rstrip() for line in proc.stdout.strip().splitlines()]
    assert printed == [line.rstrip() for line in quoted.strip().splitlines()]
