"""The README's commands, run as a user would type them, so that the front page cannot rot.

Every line of the README's ```sh blocks is a command. Each runs in a scratch folder laid out
like the repository's root (./raftbox, params/) with .venv/bin first on PATH, as after
`. .venv/bin/activate`. params/quick.ini runs as shipped (it is the quick size; raftan
analyze needs a run that jams); other INI files get QUICK_SIZED appended, a raft small
enough for a second of CPU. Commands that take minutes are listed in SKIP with the reason.
A README command that is in neither fails the test, and so does a SKIP entry the README no
longer shows, so the list follows the page.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"

QUICK_SIZED = "--set system.radius=40 --set run.frames=12 --quiet"

SKIP = {
    "make demo": "the set-up itself (apt-get, .venv, the build); its run and analysis are the quick.ini commands",
    "make test": "the whole suite, about 40 minutes, this test included",
    "raftan sweep params/sweep-quick.toml -o sq": "16 raftbox runs, minutes; test_raftan_sweep.py runs tiny sweeps",
}

# Exit statuses a command may end with besides 0, and why (none: the README's compare is of
# one seed on 1 and 2 threads, the same trajectory, so it must pass).
ALSO_ALLOWED: dict[str, tuple[set[int], str]] = {}


def readme_commands(text: str) -> list[str]:
    """Commands of the ```sh blocks: one per line (backslash continuations joined), without
    the trailing comment."""
    commands = []
    for block in re.findall(r"^```sh\n(.*?)^```", text, flags=re.M | re.S):
        for line in block.replace("\\\n", " ").splitlines():
            command = re.sub(r"\s+#.*$", "", line).strip()
            if command and not command.startswith("#"):
                commands.append(command)
    return commands


def quick_sized(command: str) -> str:
    if command.startswith("./raftbox ") and ".ini" in command and "params/quick.ini" not in command:
        return f"{command} {QUICK_SIZED}"
    return command


def outputs_named(command: str) -> list[str]:
    """The files a command says it writes: after -o, --json or a shell redirection."""
    words = shlex.split(command)
    return [words[i + 1] for i, w in enumerate(words[:-1]) if w in ("-o", "--json", ">")]


def test_the_first_two_commands_are_the_set_up():
    assert readme_commands(README.read_text())[:2] == ["make demo", "make test"]


def test_commands_are_parsed_as_typed():
    text = "x\n```sh\nraftan a f.h5   # note\n./raftbox p.ini \\\n  --set a.b=1\n# only a comment\n```\n"
    assert readme_commands(text) == ["raftan a f.h5", "./raftbox p.ini    --set a.b=1"]
    assert outputs_named("raftan analyze q.h5 --json q.json -o figs") == ["q.json", "figs"]


def test_every_skip_is_a_readme_command():
    commands = readme_commands(README.read_text())
    assert [c for c in SKIP if c not in commands] == []


@pytest.mark.skipif(not (ROOT / "raftbox").exists(), reason="./raftbox is not built (make)")
def test_readme_commands_run(tmp_path):
    (tmp_path / "raftbox").symlink_to(ROOT / "raftbox")
    (tmp_path / "params").symlink_to(ROOT / "params")
    env = {**os.environ, "PATH": f"{ROOT / '.venv' / 'bin'}{os.pathsep}{os.environ['PATH']}",
           "MPLBACKEND": "Agg"}
    ran = []
    for command in readme_commands(README.read_text()):
        if command in SKIP:
            continue
        typed = quick_sized(command)
        result = subprocess.run(["bash", "-c", typed], cwd=tmp_path, env=env, capture_output=True,
                                text=True, timeout=300)
        allowed = {0}
        for prefix, (codes, _why) in ALSO_ALLOWED.items():
            if command.startswith(prefix):
                allowed |= codes
        assert result.returncode in allowed, f"{typed}: exit {result.returncode}\n{result.stderr}"
        for path in outputs_named(command):
            assert (tmp_path / path).exists(), f"{typed}: wrote no {path}"
        ran.append(command)
    assert len(ran) >= 8, ran
