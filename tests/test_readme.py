"""Every command in README.md's shell blocks works as written (issue 29).

The commands are read from the README itself, so a renamed option or key fails here. Each
``python -m rllab3 ...`` runs in a temporary working directory (its outputs go below it, as
the README says) with a tiny budget appended: appended overrides win over what the command
says, so the command's own groups, keys and launcher are what is checked, not its budget.
``python -m rllab3.report`` and ``python -m rllab3.evaluate`` then run on those outputs, a
``<placeholder>`` in a path standing for the run it names. A ``make`` target is checked with
``make -n`` (it exists and its variables parse) rather than run. A transcript block
(``$ command`` then its output) is run and its output compared.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

# Off-policy algorithms: a few gradient steps after learning_starts, one model-selection episode.
OFF_POLICY = [
    "algo.total_timesteps=200",
    "algo.learning_starts=150",
    "algo.eval_freq=100",
    "algo.eval_episodes=1",
]
# The cheapest budget each algorithm accepts (conf/algo/<name>.yaml's keys), test episodes too.
TINY = {
    "reinforce": ["algo.episodes=3"],
    "ppo": [
        "algo.total_timesteps=256",
        "algo.n_steps=128",
        "algo.eval_freq=128",
        "algo.eval_episodes=1",
    ],
    "sac": [*OFF_POLICY],
    "td3": [*OFF_POLICY],
    "ddpg": [*OFF_POLICY],
    "dqn": [*OFF_POLICY],
    "a2c": ["algo.total_timesteps=200", "algo.eval_freq=100", "algo.eval_episodes=1"],
}
EVERY_RUN = ["eval.episodes=2", "progress=off"]
PLACEHOLDER = re.compile(r"<[^<>]+>")


@dataclass(frozen=True)
class Command:
    """One command of a README code block: its words, and the output a transcript shows."""

    words: tuple[str, ...]
    expected: tuple[str, ...] | None = None  # a transcript's output lines, else None

    def __str__(self) -> str:
        return shlex.join(self.words)


def _fenced_blocks(text: str) -> list[tuple[str, str]]:
    """``(language, body)`` of every fenced code block."""
    return re.findall(r"^```([\w-]*)\n(.*?)^```", text, flags=re.M | re.S)


def _shell_lines(body: str) -> list[str]:
    """A shell block's commands: continuation lines joined, comments and blank lines dropped."""
    joined = re.sub(r"\\\n\s*", " ", body)
    return [line for line in joined.splitlines() if shlex.split(line, comments=True)]


def readme_commands(text: str) -> list[Command]:
    """Every command of the shell blocks (``bash``, ``sh``, ``shell``) and of the transcript
    blocks (no language, lines starting with ``$ ``), in the README's order."""
    commands = []
    for language, body in _fenced_blocks(text):
        if language in {"bash", "sh", "shell"}:
            lines = _shell_lines(body)
            commands += [Command(tuple(shlex.split(line, comments=True))) for line in lines]
        elif not language and body.startswith("$ "):
            for chunk in re.split(r"^\$ ", body, flags=re.M)[1:]:
                line, *output = chunk.rstrip("\n").split("\n")
                commands.append(Command(tuple(shlex.split(line)), tuple(output)))
    return commands


def kind(command: Command) -> str:
    """What the test does with a command: make, activate, train, report, evaluate; anything
    else is ``unknown`` (a new kind of README command needs a case here)."""
    words = command.words
    if words[0] == "make":
        return "make"
    if words[:2] == ("source", ".venv/bin/activate"):
        return "activate"
    if words[:2] == ("python", "-m") and len(words) > 2:
        return {"rllab3": "train", "rllab3.report": "report", "rllab3.evaluate": "evaluate"}.get(
            words[2], "unknown"
        )
    return "unknown"


def tiny_budget(args: tuple[str, ...]) -> list[str]:
    """The overrides that make ``python -m rllab3 *args`` cheap, for the algorithm it selects."""
    algos = [a.split("=", 1)[1] for a in args if a.startswith("algo=")]
    algo = algos[-1] if algos else "reinforce"
    assert algo in TINY, f"no tiny budget for algo={algo} (add it to TINY in this file)"
    return [*TINY[algo], *EVERY_RUN]


def resolve(word: str, cwd: Path) -> str:
    """``outputs/runs/<run>``: the newest path that matches, ``<...>`` read as ``*``."""
    if not PLACEHOLDER.search(word):
        return word
    matches = sorted(cwd.glob(PLACEHOLDER.sub("*", word)), key=lambda p: p.stat().st_mtime)
    assert matches, f"{word}: nothing matches in {cwd} (an earlier README command writes it)"
    return str(matches[-1].relative_to(cwd))


def run(words: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        words, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )


def python_command(command: Command, cwd: Path) -> list[str]:
    """The command as the test runs it: this interpreter, placeholders resolved, and for a
    training command a tiny budget appended (a transcript's command runs as written)."""
    args = [resolve(word, cwd) for word in command.words[1:]]
    if kind(command) == "train" and command.expected is None:
        args += tiny_budget(command.words[3:])
    return [sys.executable, *args]


def check(command: Command, cwd: Path) -> str | None:
    """Run one README command; ``None`` if it worked as the README says, else why not."""
    what = kind(command)
    if what == "activate":
        return None if Path(sys.prefix, "bin", "activate").is_file() else "no .venv/bin/activate"
    if what == "make":
        res = run(["make", "-n", *command.words[1:]], ROOT, timeout=60)
    else:
        res = run(python_command(command, cwd), cwd)
    output = (res.stdout + res.stderr).strip()
    if command.expected is not None:
        wanted = "\n".join(command.expected).strip()
        return None if output == wanted else f"printed\n{output}\ninstead of\n{wanted}"
    if res.returncode != 0:
        return f"exit status {res.returncode}:\n{output[-2000:]}"
    if what == "train" and "-m" in command.words[3:] and "sweep finished" not in output:
        return f"no 'sweep finished' line:\n{output[-2000:]}"
    return None


def test_every_readme_command_is_one_the_test_knows_how_to_run():
    commands = readme_commands(README.read_text(encoding="utf-8"))
    kinds = [kind(c) for c in commands]
    unknown = [str(c) for c, k in zip(commands, kinds, strict=True) if k == "unknown"]
    assert not unknown, f"README commands this test cannot run: {unknown}"
    for needed in ("make", "train", "report", "evaluate"):
        assert needed in kinds, f"the README has no {needed} command any more (or it was not found)"


def test_extraction_joins_continuations_and_reads_transcripts():
    text = (
        "```bash\nmake run   # a comment\npython -m rllab3 -m seed=0,1 \\\n    algo.lr=0.1\n```\n"
        "```\n$ python -m rllab3 seed=abc\nrllab3: error: seed: got 'abc'\n```\n"
        "```yaml\nkey: value\n```\n"
    )
    assert readme_commands(text) == [
        Command(("make", "run")),
        Command(("python", "-m", "rllab3", "-m", "seed=0,1", "algo.lr=0.1")),
        Command(("python", "-m", "rllab3", "seed=abc"), ("rllab3: error: seed: got 'abc'",)),
    ]
    assert tiny_budget(("algo=sac", "seed=3"))[0] == "algo.total_timesteps=200"
    assert tiny_budget(("-m", "seed=0,1"))[0] == "algo.episodes=3"


def test_every_make_target_of_the_readme_exists():
    commands = [c for c in readme_commands(README.read_text(encoding="utf-8")) if kind(c) == "make"]
    failures = [f"{c}: {why}" for c in commands if (why := check(c, ROOT))]
    assert not failures, "\n\n".join(failures)


@pytest.mark.slow
def test_every_readme_command_runs_as_written(tmp_path):
    """In the README's order, in one working directory: the report and the evaluation read
    what the training commands before them wrote."""
    commands = readme_commands(README.read_text(encoding="utf-8"))
    failures = [
        f"{c}: {why}" for c in commands if kind(c) != "make" and (why := check(c, tmp_path))
    ]
    assert not failures, "README commands that did not work as written:\n\n" + "\n\n".join(failures)
