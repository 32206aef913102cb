"""``rllab3://``: a Hydra config source holding each SB3 algorithm's constructor defaults.

An sb3-contrib algorithm's ``conf/algo/<name>.yaml`` writes only rllab3's keys and what differs
from its class's defaults; its defaults list starts with ``/sb3_defaults@_here_: <name>``, which
this source answers with the defaults of the algorithm's schema (derived from the constructor:
``rllab3.algorithms.sb3_config.sb3_schema``). So every argument is in the composed config and
``algo.gamma=0.95`` sets it as it does for the SB3 yamls that write their defaults out (no
``+``), ``--help`` shows them, and the run's ``config.yaml`` is what it would be anyway. The
schema, and the library behind it, is built only when one algorithm's defaults are composed.
``conf/config.yaml`` puts this source on Hydra's search path (``hydra.searchpath``).
"""

from __future__ import annotations

from typing import Any

from hydra.core.object_type import ObjectType
from hydra.plugins.config_source import ConfigLoadError, ConfigResult, ConfigSource

GROUP = "sb3_defaults"


def _option(config_path: str) -> str | None:
    group, _, name = config_path.removesuffix(".yaml").rpartition("/")
    return name if group == GROUP else None


def _sb3_names() -> list[str]:
    from rllab3.registry import ALGORITHMS

    return [n for n, a in ALGORITHMS.items() if a.learner.endswith("sb3:SB3Learner")]


def schema_defaults(name: str) -> dict[str, Any]:
    """``algo=<name>``'s keys at their defaults (enums as their values)."""
    from omegaconf import OmegaConf

    from rllab3.registry import ALGORITHMS

    schema = OmegaConf.structured(ALGORITHMS[name].schema)
    return OmegaConf.to_container(schema, enum_to_str=True)  # type: ignore[return-value]


class SB3DefaultsSource(ConfigSource):
    @staticmethod
    def scheme() -> str:
        return "rllab3"

    def load_config(self, config_path: str) -> ConfigResult:
        name = _option(config_path)
        if name not in _sb3_names():
            raise ConfigLoadError(f"{self.scheme()}://: no SB3 algorithm {config_path}")
        from omegaconf import OmegaConf

        return ConfigResult(
            provider=self.provider,
            path=f"{self.scheme()}://{self.path}",
            config=OmegaConf.create(schema_defaults(name)),
            header={"package": None},
        )

    def available(self) -> bool:
        return True

    def is_group(self, config_path: str) -> bool:
        return config_path.rstrip("/") == GROUP

    def is_config(self, config_path: str) -> bool:
        return _option(config_path.rstrip("/")) in _sb3_names()

    def list(self, config_path: str, results_filter: ObjectType | None) -> list[str]:
        # Not listed at the top (``--help`` lists the groups a user chooses from).
        if config_path.rstrip("/") != GROUP or results_filter is ObjectType.GROUP:
            return []
        return sorted(_sb3_names())
