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


def _section(title: str) -> str:
    start = README.index(f"\n{title}\n")
    end = README.find("\n## ", start + len(title) + 2)
    return README[start:end if end > 0 else None]


def _blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)\n```", text, re.S | re.M)


OCEAN = _section("## The ocean")
OCEAN_RUNS = [line for block in _blocks(OCEAN, "bash") for line in block.splitlines()
              if line.startswith("petrel-mj simulate ")]


def test_the_ocean_section_has_its_examples():
    assert len(OCEAN_RUNS) >= 3, OCEAN_RUNS
    assert len(_blocks(OCEAN, "yaml")) == 1


@pytest.mark.parametrize("command", OCEAN_RUNS)
def test_an_ocean_example_flies_forward(command, tmp_path, capsys):
    """Each `petrel-mj simulate` of the ocean section, run as printed (its output and its
    environment file in tmp_path), flies nose first: u > 0 from 100 s on, while submerged
    (a vehicle floating at the surface drifts), and in a current it moves ahead through
    the water; a glide's controls give a forward trim."""
    import numpy as np

    from petrel_mj import cli, load
    from petrel_mj.analysis import equilibrium as eq

    (tmp_path / "ocean.yaml").write_text(_blocks(OCEAN, "yaml")[0] + "\n", encoding="utf-8")
    argv = shlex.split(command)[1:]
    out = tmp_path / argv[argv.index("--output") + 1]
    argv[argv.index("--output") + 1] = str(out)
    if "--environment" in argv:
        argv[argv.index("--environment") + 1] = str(tmp_path / "ocean.yaml")
    assert cli.main(argv) == 0, capsys.readouterr().err
    with open(out, encoding="utf-8") as handle:
        names = handle.readline().strip().split(",")
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    col = {n: rows[:, i] for i, n in enumerate(names)}
    moving = (col["t"] >= 100.0) & (col["eta"] < -2.0)
    assert moving.sum() > 100, command
    assert np.all(col["u"][moving] > 0), (command, col["u"][moving].min())
    if "--current" in argv:  # ahead of the water that carries it, along its heading
        current = np.array([float(x) for x in argv[argv.index("--current") + 1].split(",")])
        drift = np.column_stack([col["xi"], col["zeta"]]) - np.outer(col["t"], current[[0, 2]])
        heading = np.column_stack([np.cos(col["psi"]), -np.sin(col["psi"])])
        assert np.sum((drift[-1] - drift[0]) * heading[-1]) > 10.0, command
    controls = cli.parse_controls(argv[argv.index("--controls") + 1])
    assert eq.trim(load(), controls).nu[0] > 0, command


def test_the_rollout_example_flies_forward():
    """The README's `petrel_mj.rollout` example, run as printed: every member's steady
    state moves forward (a backward helix would report a diameter of a tail-first turn)."""
    import petrel_mj
    from petrel_mj.analysis.steady import SteadyState

    code = next(b for b in _blocks(_section("## Python"), "python") if "petrel_mj.rollout(" in b)
    scope = {"petrel_mj": petrel_mj}
    exec(code, scope)  # noqa: S102 - the README's own example
    assert len(scope["rows"]) == 2
    for member in scope["rows"]:
        state = SteadyState.from_rows(member, {})
        assert not state.backward and state.nu[0] > 0, state.nu
