"""Weights & Biases: one run per rllab3 run (offline by default), the sweep's group,
``global_step`` as every chart's x-axis."""

from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import Any

from rllab3 import rundir as rd
from rllab3.tracking.metrics import final_metrics, row_values


class WandbTracker:
    """A W&B run (offline by default): the sweep's group, ``global_step`` as every x-axis."""

    def __init__(self, spec: dict[str, Any], old: dict[str, Any]) -> None:
        cfg = spec["logger"]["wandb"]
        os.environ.setdefault("WANDB_SILENT", "true")
        os.environ.setdefault("WANDB_ERROR_REPORTING", "false")  # no Sentry reports
        import wandb

        if "timeout_s" in cfg:  # each HTTP request's limit (online), read by wandb's setup
            os.environ["WANDB_HTTP_TIMEOUT"] = str(cfg["timeout_s"])
        root = Path(spec["cwd"]) / cfg["dir"] if not Path(cfg["dir"]).is_absolute() else None
        root = root or Path(cfg["dir"])
        try:  # W&B itself would fall back to the system's temp dir without a word
            root.mkdir(parents=True, exist_ok=True)
            rd.probe_writable(root)
        except OSError as err:
            raise OSError(f"logger.wandb.dir: cannot write to {root} ({err.strerror})") from None
        run_id = old.get("run_id") if spec["resumed"] else None
        timeouts: dict[str, float] = {}
        if "timeout_s" in cfg:
            timeouts["init_timeout"] = float(cfg["timeout_s"])
        if "finish_timeout_s" in spec["logger"]:  # W&B's own upload at finish, bounded too
            timeouts["finish_timeout"] = float(spec["logger"]["finish_timeout_s"])
        self.run = wandb.init(
            project=cfg["project"],
            entity=cfg.get("entity"),
            mode=cfg["mode"],
            dir=str(root),
            group=spec["group"],
            name=spec["name"],
            job_type=spec["tags"]["algo"],
            tags=[f"{k}={v}" for k, v in spec["tags"].items()],
            notes=f"rllab3 run directory: {Path(spec['run_dir']).as_uri()}",
            config={
                **spec["config"],
                "rllab3": {"run_dir": spec["run_dir"], "git": spec["git"]},
            },
            id=run_id or uuid.uuid4().hex[:8],
            resume="allow" if run_id else None,
            reinit="create_new",
            settings=wandb.Settings(
                console="off", save_code=False, x_disable_stats=True, **timeouts
            ),
        )
        self.run.define_metric("global_step")
        self.run.define_metric("*", step_metric="global_step")
        # where W&B really writes (its root_dir: the one asked for, unless it fell back)
        settings = self.run.settings
        self.state = {
            "run_id": self.run.id,
            "dir": str(settings.root_dir),
            "requested": os.path.abspath(root),
            "sync_dir": str(settings.sync_dir),
            "mode": cfg["mode"],
        }

    def log_batch(self, batch: dict[str, list[tuple]]) -> None:
        """A send's rows of every series, one ``log`` call per env step (an episode and its
        update share one: half the calls of REINFORCE's rows)."""
        merged: dict[int, dict[str, float]] = {}
        for series, rows in batch.items():
            for row in rows:
                merged.setdefault(int(row[1]), {}).update(row_values(series, row))
        for step in sorted(merged):
            self.run.log({"global_step": step, **merged[step]})

    def finish(self, summary: dict[str, Any], files: list[str], status: str) -> None:
        import wandb

        self.run.summary.update(final_metrics(summary))
        self.run.summary["status"] = status
        video = [f for f in files if f.endswith(rd.VIDEO)]
        if video:
            self.run.log(
                {
                    "global_step": int(summary.get("train_timesteps") or 0),
                    "test/video": wandb.Video(video[0], format="mp4"),
                }
            )
        if files:
            artifact = wandb.Artifact(f"run-{self.run.id}", type="rllab3-run")
            for path in files:
                artifact.add_file(path)
            self.run.log_artifact(artifact)
        self.run.finish(exit_code=0 if status in ("completed", "pruned") else 1)

    def close(self) -> None:
        self.run.finish(exit_code=1)
