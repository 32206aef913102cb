"""Progress for long work: a tqdm bar on a terminal, compact periodic lines elsewhere.

``progress=auto`` (the default) picks the bar when stderr is a terminal and lines otherwise
(CI logs, SLURM files, Hydra multirun jobs stay readable); ``bar``, ``lines`` and ``off`` force
a mode.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from tqdm import tqdm


def _fmt_eta(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):  # NaN / inf
        return "?"
    seconds = int(seconds)
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Counts ``total`` units (episodes or timesteps) and shows stats about them.

    ``update(n, **stats)`` advances by ``n``; ``stats`` (e.g. ``mean_return``, ``loss``) are
    shown next to the speed in env steps/s and the ETA.
    """

    def __init__(
        self,
        total: int,
        unit: str,
        mode: str = "auto",
        desc: str = "",
        line_every: int | None = None,
        start: int = 0,
    ) -> None:
        if mode == "auto":
            mode = "bar" if sys.stderr.isatty() else "lines"
        self.mode, self.total, self.unit, self.desc = mode, total, unit, desc
        self.count = start
        self.start_count = start
        self.line_every = line_every or max(1, total // 20)
        self._next_line = start + self.line_every
        self._t0 = time.perf_counter()
        self._steps = 0
        self._bar = None
        if mode == "bar":
            self._bar = tqdm(
                total=total,
                initial=start,
                unit=unit,
                desc=desc,
                dynamic_ncols=True,
                file=sys.stderr,
                mininterval=0.5,
            )

    def update(self, n: int = 1, env_steps: int = 0, **stats: Any) -> None:
        self.count += n
        self._steps += env_steps
        if self.mode == "off":
            return
        elapsed = max(time.perf_counter() - self._t0, 1e-9)
        sps = self._steps / elapsed
        if self._bar is not None:
            self._bar.update(n)
            if self._bar.n == self.total or self.count >= self._next_line:
                self._next_line = self.count + max(1, self.line_every // 10)
                self._bar.set_postfix({**_shown(stats), "steps/s": f"{sps:,.0f}"}, refresh=False)
        elif self.mode == "lines" and (self.count >= self._next_line or self.count == self.total):
            self._next_line = self.count + self.line_every
            shown = _shown(stats)
            done = self.count - self.start_count
            eta = (self.total - self.count) * elapsed / max(done, 1)
            parts = " | ".join(f"{k} {v}" for k, v in shown.items())
            print(
                f"{self.desc}{self.unit} {self.count}/{self.total} | {parts} | "
                f"{sps:,.0f} steps/s | ETA {_fmt_eta(eta)}",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _shown(stats: dict[str, Any]) -> dict[str, Any]:
    """The stats as displayed (formatted only when a line or the bar's postfix is drawn)."""
    return {k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in stats.items()}
