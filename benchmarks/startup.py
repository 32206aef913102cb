"""Start-up: what a process pays before training starts, against plain references.

Wall time (median of ``--repeat`` fresh processes, one after the other) of

* ``python -m rllab3 --help`` against ``python -c "import hydra"`` (the floor of any Hydra app);
* a 1-episode REINFORCE run (``algo.episodes=1 eval.episodes=1``, the whole CLI: composition,
  validation, run directory, training, test, summary) against the floor of any torch trainer:
  ``import torch`` plus one Adam step (torch imports ``torch._dynamo`` at the first step of
  any optimiser, about 1 s here);

and, with ``--compare SRC``, the same two commands with another checkout's ``src/`` (e.g. the
code before a change) in the same run. Then the modules the 1-episode run spends its import time
in (``python -X importtime``, cumulative, the largest first).

    python benchmarks/startup.py [--repeat 5] [--compare /path/to/old/src]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"
sys.path.insert(0, str(HERE))
from sections import write_section  # noqa: E402

TORCH_FLOOR = "import torch; p = torch.zeros(1, requires_grad=True); torch.optim.Adam([p]).step()"
ONE_EPISODE = ["algo.episodes=1", "eval.episodes=1", "progress=off"]


def _env(src: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(src), "MPLBACKEND": "Agg"}


def wall(cmd: list[str], src: Path, repeat: int) -> float:
    """Median wall time of ``cmd`` in fresh processes (each in a fresh working directory)."""
    times = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            subprocess.run(cmd, cwd=tmp, env=_env(src), check=True, capture_output=True)
            times.append(time.perf_counter() - t)
    return statistics.median(times)


def commands(src: Path) -> dict[str, list[str]]:
    py = sys.executable
    return {
        "--help": [py, "-m", "rllab3", "--help"],
        "1-episode run": [py, "-m", "rllab3", *ONE_EPISODE, "hydra.run.dir=run"],
    }


def import_breakdown(src: Path, top: int = 8) -> list[tuple[str, float]]:
    """The top-level imports of a 1-episode run by cumulative seconds (``-X importtime``)."""
    cmd = [sys.executable, "-X", "importtime", "-m", "rllab3", *ONE_EPISODE, "hydra.run.dir=run"]
    with tempfile.TemporaryDirectory() as tmp:
        err = subprocess.run(cmd, cwd=tmp, env=_env(src), capture_output=True, text=True).stderr
    found: dict[str, float] = {}
    for line in err.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \| ( *)(\S+)$", line)
        if m and len(m.group(2)) <= 1:  # imported by a module's top level or lazily by a call
            name = m.group(3)
            found[name] = max(found.get(name, 0.0), int(m.group(1)) / 1e6)
    return sorted(found.items(), key=lambda kv: -kv[1])[:top]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--compare", type=Path, help="another checkout's src/ (e.g. before)")
    args = parser.parse_args(argv)
    py = sys.executable
    floors = {
        "--help": ("import hydra", wall([py, "-c", "import hydra"], SRC, args.repeat)),
        "1-episode run": ("torch + one Adam step", wall([py, "-c", TORCH_FLOOR], SRC, args.repeat)),
    }
    rows = []
    for what, cmd in commands(SRC).items():
        ours = wall(cmd, SRC, args.repeat)
        ref_name, ref = floors[what]
        row = f"| `{what}` | {ours:.2f} s | {ref_name}: {ref:.2f} s | {ours / ref:.2f}x |"
        if args.compare:
            row += f" {wall(cmd, args.compare, args.repeat):.2f} s |"
        rows.append(row)
        print(row, flush=True)
    head = "| command | rllab3 | plain reference | ratio |"
    rule = "|---|---|---|---|"
    if args.compare:
        head, rule = head + f" `{args.compare}` |", rule + "---|"
    imports = "\n".join(
        f"| `{name}` | {seconds:.2f} s |" for name, seconds in import_breakdown(SRC)
    )
    text = (
        "## Start-up\n\n"
        f"`python benchmarks/startup.py --repeat {args.repeat}`: median wall time of fresh "
        "processes, one after another.\n\n"
        f"{head}\n{rule}\n" + "\n".join(rows) + "\n\n"
        "Import time of the 1-episode run by top-level module (cumulative):\n\n"
        "| module | import time |\n|---|---|\n" + imports + "\n"
    )
    print(text)
    write_section("startup", text)


if __name__ == "__main__":
    main()
